"""The ``apf-mujoco`` command line's shared pieces: the usage error and exit codes,
the parser that raises instead of exiting, its help formatter and texts, and the
arguments the ``plan`` and ``run`` commands share."""

from __future__ import annotations

import argparse
import math
import re
import sys
from collections.abc import Sequence

from apf_mujoco.output import PLOT_FORMATS
from apf_mujoco.planning.frames import FRAMES
from apf_mujoco.planning.mechanisms import MECHANISMS
from apf_mujoco.planning.planners import DEFAULT_PLANNER
from apf_mujoco.planning.scenario import RULE_SETS

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


class UsageError(Exception):
    """Bad command-line input; its message is printed as is."""


def _one_line(e: BaseException) -> str:
    """The message of ``e`` on one line (stderr gets exactly one line)."""
    return " ".join(part.strip() for part in str(e).splitlines() if part.strip())


#: Options whose value may start with '-' (``--case -2,-0.5,2,0.5``).
DASH_VALUE_OPTIONS = ("--case",)
#: A value that starts with '-' and reads as a number: ``-2,...``, ``-.5,...``.
_DASH_NUMBER = re.compile(r"-\.?[0-9]")


def join_dash_values(args: Sequence[str]) -> list[str]:
    """``args`` with ``--case VALUE`` made ``--case=VALUE`` where VALUE starts with '-'
    and a number (argparse would take ``-2,-0.5,2,0.5`` for an option); nothing
    after ``--`` is touched."""
    out: list[str] = []
    i = 0
    while i < len(args):
        a = args[i]
        if a == "--":
            out += args[i:]
            break
        if a in DASH_VALUE_OPTIONS and i + 1 < len(args) and _DASH_NUMBER.match(args[i + 1]):
            out.append(f"{a}={args[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one clear line, exit 2, no traceback
        raise UsageError(f"{self.prog}: {message}")

    def parse_known_args(self, args=None, namespace=None):  # type: ignore[override]
        """As argparse's, but ``--case -2,-0.5,2,0.5`` is read as a value
        (:func:`join_dash_values`)."""
        args = sys.argv[1:] if args is None else args
        return super().parse_known_args(join_dash_values(list(args)), namespace)


def parse_case_pair(text: str) -> tuple[float, float, float, float]:
    """An argparse ``type``: ``X0,Y0,X1,Y1``, four finite numbers (a start/goal pair)."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 4 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(
            f"expected X0,Y0,X1,Y1 (four finite numbers, metres), got {text!r}"
        )
    return values  # type: ignore[return-value]  # four, checked above


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """argparse's defaults formatter, quiet for options without a default (None) and flags."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.default is None or action.default is False:
            return action.help
        return super()._get_help_string(action)

    def _split_lines(self, text: str, width: int) -> list[str]:
        import textwrap

        # never break planner names like improved-apf-rs at their hyphens
        text = " ".join(text.split())
        return textwrap.wrap(text, width, break_on_hyphens=False)


def _speed_factor(text: str) -> float:
    """An argparse ``type``: a finite number >= 0 (``--viewer-speed``)."""
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and v >= 0.0):
        raise argparse.ArgumentTypeError(
            f"expected a finite number >= 0 (1: real time, 0: as fast as possible), got {text!r}"
        )
    return v


def _scenario_help() -> str:
    from apf_mujoco import scenarios

    names = ", ".join(scenarios.names())
    packaged = f"the name of a packaged scenario ({names})" if names else "a packaged scenario name"
    return f"scenario file (YAML or JSON, see SCENARIO.md) or {packaged}"


def _formats(formats) -> str:
    return ", ".join(formats)


PLANNER_HELP = (
    "planner: apf (traditional APF), improved-apf (improved fields and wall-following), "
    "improved-apf-rs (plus regression search), bidirectional-apf (both directions, the "
    "shorter improved-APF path kept, as in the paper's Section 5.2), bidirectional-apf-rs "
    "(both directions, the shorter RS path kept)"
)
WITHOUT_HELP = (
    "switch a mechanism of the method off (ablation), repeatable; one of: "
    + ", ".join(MECHANISMS)
    + " (see docs/method_notes.md)"
)
RULES_HELP = (
    "rule set (default: the scenario's tuning.rules, ours unless it says otherwise): "
    "'ours' escapes along the way to the goal on a known map and erases loops before RS; "
    "'paper' is the paper's method alone (Fig. 7's shorter side, RS at exactly D0)"
)
EPILOG = (
    "Exit status: 0 when every case reached its goal, 1 when any did not, "
    "2 for bad input or usage or an output that could not be written (one message "
    "on stderr), 128 + the signal number when stopped by a signal (130 for Ctrl-C, "
    "143 for SIGTERM); outputs are written all or none."
)
JSON_HELP = "write the results as a JSON list to PATH (a .json file)"
FRAME_HELP = (
    "frame of --case coordinates and of every point reported (JSON start, goal and paths; "
    "--path-out): 'world' (the world's lower-left corner at 0, 0) or 'map' (shifted by the "
    "scenario's world.origin, e.g. an imported ROS map's map frame); plots stay in the world frame"
)
PATH_OUT_HELP = (
    "write each case's path (the JSON's path) to PATH: .yaml/.yml a ROS nav_msgs/Path "
    "(header.frame_id the --frame, a pose with its yaw along the path per point), .csv "
    "rows x,y,yaw; '{case}' in PATH is replaced by the case name, otherwise several "
    "cases get '_<case>' before the extension"
)


def add_case_command(
    sub,
    name: str,
    *,
    summary: str,
    description: str,
    planners: Sequence[str],
    planner_help: str,
    plot_help: str,
) -> argparse.ArgumentParser:
    """The sub-command ``name`` (``plan`` or ``run``) with the arguments both share: the
    scenario, ``--case``, ``--frame``, ``--planner`` (one of ``planners``),
    ``--without``, ``--rules``, ``--json``, ``--plot`` (``plot_help`` says what
    is drawn) and ``--path-out``."""
    parser = sub.add_parser(
        name, help=summary, description=description, epilog=EPILOG, formatter_class=HelpFormatter
    )
    parser.add_argument("scenario", help=_scenario_help())
    parser.add_argument(
        "--case",
        action="append",
        metavar="NAME|X0,Y0,X1,Y1",
        help=f"case to {name}, repeatable (default: every case of the scenario): a case's "
        "name, or start and goal coordinates in the --frame, added as a case query-<i>",
    )
    parser.add_argument("--frame", choices=FRAMES, default="world", help=FRAME_HELP)
    parser.add_argument("--planner", choices=planners, default=DEFAULT_PLANNER, help=planner_help)
    parser.add_argument(
        "--without", action="append", metavar="MECHANISM", choices=MECHANISMS, help=WITHOUT_HELP
    )
    parser.add_argument("--rules", choices=RULE_SETS, help=RULES_HELP)
    parser.add_argument("--json", metavar="PATH", help=JSON_HELP)
    parser.add_argument(
        "--plot",
        metavar="PATH",
        help=f"{plot_help} to PATH; its extension picks the format "
        f"({_formats(PLOT_FORMATS)}; needs the plot extra)",
    )
    parser.add_argument("--path-out", metavar="PATH", help=PATH_OUT_HELP)
    return parser
