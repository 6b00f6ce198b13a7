"""``apf-mujoco``: plan, drive and render the improved APF + RS from the command line.

Exit codes (SCENARIO.md): 0 when every selected case succeeded, 1 when any
failed to reach its goal, 2 for bad input or usage or an output that could not
be written (one clear message on stderr, never a traceback), 128 + the signal
number when stopped by SIGINT (130), SIGTERM (143) or SIGHUP (129).

Every check of the command line -- output formats (by extension), video size
and frame rate, missing extras, the planner against every selected case,
output paths that cannot be written or that would replace an input or another
output (case names put into ``--video`` paths made safe first) -- runs before
any work starts (before MuJoCo is loaded, before anything is planned).

Outputs are all or nothing: every file is written to a temporary file beside
it and all are renamed into place only once the last one is complete; an
error, a full disk or a signal removes them and leaves the old files as they
were.

This package holds :func:`main` and the parser of every command; each command
lives in a module of its own (:mod:`~apf_mujoco.cli.plan`,
:mod:`~apf_mujoco.cli.run`, :mod:`~apf_mujoco.cli.import_map`; ``sweep`` and
``sweep-summary`` come from :func:`apf_mujoco.bench.sweep.add_sweep_commands`),
the shared parser pieces in :mod:`~apf_mujoco.cli.parsing`, the checks made
before any work in :mod:`~apf_mujoco.cli.checks`, the results table, the
``--json`` file and the exit status in :mod:`~apf_mujoco.cli.results`.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from apf_mujoco import __version__
from apf_mujoco.cli.import_map import add_import_map_command, cmd_import_map
from apf_mujoco.cli.parsing import (
    EPILOG,
    EXIT_FAILED,
    EXIT_OK,
    EXIT_USAGE,
    JSON_HELP,
    PLANNER_HELP,
    RULES_HELP,
    WITHOUT_HELP,
    HelpFormatter,
    UsageError,
    _one_line,
    _Parser,
)
from apf_mujoco.cli.plan import add_plan_command, cmd_plan, plan_results
from apf_mujoco.cli.results import PLAN_COLUMNS, RUN_COLUMNS, print_table
from apf_mujoco.cli.run import CAMERAS, add_run_command, cmd_run, drive_cases
from apf_mujoco.extras import MissingExtraError
from apf_mujoco.output import Interrupted, OutputError, remove_temps, signals_raise
from apf_mujoco.planning.planners import PlannerError
from apf_mujoco.planning.scenario import ScenarioError, load_scenario

__all__ = [
    "CAMERAS",
    "DELEGATED",
    "EPILOG",
    "EXIT_FAILED",
    "EXIT_OK",
    "EXIT_USAGE",
    "JSON_HELP",
    "PLANNER_HELP",
    "PLAN_COLUMNS",
    "RULES_HELP",
    "RUN_COLUMNS",
    "WITHOUT_HELP",
    "HelpFormatter",
    "UsageError",
    "build_parser",
    "cmd_import_map",
    "cmd_plan",
    "cmd_run",
    "drive_cases",
    "load_scenario",
    "main",
    "plan_results",
    "print_table",
]

#: Sub-commands handled by another module's ``main(argv)``.
DELEGATED = {
    "reproduce": (
        "apf_mujoco.bench.reproduce",
        "regenerate the paper's experiments, peers and the optimum into a results folder",
    ),
    "generate": (
        "apf_mujoco.bench.random_worlds",
        "write a seeded random world as a scenario file",
    ),
}


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="apf-mujoco",
        description=__doc__.splitlines()[0].replace("``", ""),
        epilog=EPILOG,
        formatter_class=HelpFormatter,
    )
    p.add_argument(
        "--version",
        action="version",
        version=f"apf-mujoco {__version__}",
        help="print 'apf-mujoco VERSION' and exit",
    )
    sub = p.add_subparsers(
        dest="command",
        required=True,
        parser_class=_Parser,
        title="commands",
        metavar="COMMAND",
        help="'apf-mujoco COMMAND --help' lists the options of COMMAND",
    )
    add_plan_command(sub)
    add_run_command(sub)
    add_import_map_command(sub)
    from apf_mujoco.bench.sweep import add_sweep_commands

    add_sweep_commands(sub, HelpFormatter)  # sweep, sweep-summary
    # commands with parsers of their own (their --help lists their options)
    for name, (_, text) in DELEGATED.items():
        sub.add_parser(name, help=text, add_help=False)
    return p


def _render_error() -> type[Exception]:
    """RenderError when the MuJoCo layer was loaded (no mujoco import otherwise)."""
    mod = sys.modules.get("apf_mujoco.sim.render")
    return mod.RenderError if mod is not None else UsageError


def main(argv: Sequence[str] | None = None) -> int:
    try:
        with signals_raise():
            return _main(argv)
    except Interrupted as e:
        print(f"error: interrupted by {e.name}; no output written", file=sys.stderr)
        return e.status
    except KeyboardInterrupt:
        remove_temps()
        print("error: interrupted; no output written", file=sys.stderr)
        return 130


def _main(argv: Sequence[str] | None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in DELEGATED:
        import importlib

        try:
            module = importlib.import_module(DELEGATED[argv[0]][0])
            return module.main(argv[1:], prog=f"apf-mujoco {argv[0]}")
        except MissingExtraError as e:
            print(f"error: {_one_line(e)}", file=sys.stderr)
            return EXIT_USAGE
    try:
        try:
            args = build_parser().parse_args(argv)
        except SystemExit as e:  # --help, --version
            return e.code if isinstance(e.code, int) else EXIT_OK
        return args.func(args)
    except (
        UsageError,
        ScenarioError,
        PlannerError,
        OutputError,
        MissingExtraError,
        _render_error(),
    ) as e:
        print(f"error: {_one_line(e)}", file=sys.stderr)
        return EXIT_USAGE
