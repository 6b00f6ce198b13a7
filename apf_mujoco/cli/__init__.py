"""``apf-mujoco``: plan, drive and render the improved APF + RS from the command line.

Exit codes (SCENARIO.md): 0 when every selected case succeeded, 1 when any
failed to reach its goal, 2 for bad input or usage or an output that could not
be written (one clear message on stderr, never a traceback), 128 + the signal
number when stopped by SIGINT (130), SIGTERM (143) or SIGHUP (129) before its
outputs were committed (a signal after that is ignored; see :func:`main`).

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
``--json`` file and the exit status in :mod:`~apf_mujoco.cli.results`, and
``--case`` coordinates, ``--frame map`` and ``--path-out`` in
:mod:`~apf_mujoco.cli.map_frame`.
"""

from __future__ import annotations

import importlib
import sys
import warnings
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from apf_mujoco import __version__
from apf_mujoco.output import Interrupted, interruption_reported, remove_temps, signals_raise

if TYPE_CHECKING:
    import argparse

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

#: The names this package re-exports -> the module defining them. They are loaded
#: on first use: importing the package (the ``apf-mujoco`` entry point) loads
#: neither numpy nor the planner, so that :func:`main` handles the signals (a
#: Ctrl-C while the rest loads) before the slow imports start.
_EXPORTS = {
    "apf_mujoco.cli.import_map": ("add_import_map_command", "cmd_import_map"),
    "apf_mujoco.cli.parsing": (
        "EPILOG", "EXIT_FAILED", "EXIT_OK", "EXIT_USAGE", "JSON_HELP", "PLANNER_HELP",
        "RULES_HELP", "WITHOUT_HELP", "HelpFormatter", "UsageError", "_one_line", "_Parser",
    ),
    "apf_mujoco.cli.plan": ("add_plan_command", "cmd_plan", "plan_results"),
    "apf_mujoco.cli.results": ("PLAN_COLUMNS", "RUN_COLUMNS", "print_table"),
    "apf_mujoco.cli.run": ("CAMERAS", "add_run_command", "cmd_run", "drive_cases"),
    "apf_mujoco.planning.scenario": ("load_scenario",),
}  # fmt: skip
_LAZY = {name: module for module, names in _EXPORTS.items() for name in names}
#: The sub-modules, loaded on first use as well (``apf_mujoco.cli.plan``).
_SUBMODULES = ("checks", "import_map", "map_frame", "parsing", "plan", "results", "run")


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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


#: The commands :func:`build_parser` parses, by the module that adds their
#: parser (``sweep`` and ``sweep-summary`` come together).
_COMMAND_GROUPS = {
    "plan": ("plan",),
    "run": ("run",),
    "import-map": ("import-map",),
    "sweep": ("sweep", "sweep-summary"),
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of every command (those of :data:`DELEGATED` parse their own).

    With ``command`` one of them (the first argument: ``main`` passes it), the
    parser of that command alone: the others are neither built nor imported
    (the ``sweep`` parsers' modules and ``run``'s replanner list took some
    80 ms of a one-case ``plan``'s start). Every other parse is the same: the
    first argument picks the command, so no other one could be chosen."""
    from apf_mujoco.cli.parsing import EPILOG, HelpFormatter, _Parser

    group = next((g for g, names in _COMMAND_GROUPS.items() if command in names), None)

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
    if group in (None, "plan"):
        from apf_mujoco.cli.plan import add_plan_command

        add_plan_command(sub)
    if group in (None, "run"):
        from apf_mujoco.cli.run import add_run_command

        add_run_command(sub)
    if group in (None, "import-map"):
        from apf_mujoco.cli.import_map import add_import_map_command

        add_import_map_command(sub)
    if group in (None, "sweep"):
        from apf_mujoco.bench.sweep import add_sweep_commands

        add_sweep_commands(sub, HelpFormatter)  # sweep, sweep-summary
    if group is not None:
        return p
    # commands with parsers of their own (their --help lists their options)
    for name, (_, text) in DELEGATED.items():
        sub.add_parser(name, help=text, add_help=False)
    return p


def _render_error() -> type[Exception]:
    """RenderError when the MuJoCo layer was loaded (no mujoco import otherwise)."""
    from apf_mujoco.cli.parsing import UsageError

    mod = sys.modules.get("apf_mujoco.sim.render")
    return mod.RenderError if mod is not None else UsageError


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line ``argv`` (default: this program's arguments); the exit status.

    Signals (SIGINT, SIGTERM, SIGHUP; :func:`~apf_mujoco.output.signals_raise`)
    are handled from the start, before anything slow is imported. One that
    arrives before the command's outputs are committed interrupts it, whatever
    runs then (start-up imports, compiled planning code, a library): exit
    128 + the signal number, one line on stderr, no output written and the old
    files kept. One that arrives after the commit is ignored: the outputs are
    complete and the command ends with its own status (0, or 1 for a failed
    case). Called as the program (``argv`` None), the signals stay ignored from
    then until the process has exited, so none can kill it with the default
    action once its outcome is decided. An operating-system error that no
    command handles (a full disk while numba saves a compiled kernel) is one
    line and exit 1.
    """
    try:
        with signals_raise(until_exit=argv is None), warnings.catch_warnings():
            warnings.showwarning = _one_line_warning
            status = _main(argv)
            interruption_reported(status)  # sweep, reproduce: their own message
            return status
    except Interrupted as e:
        print(f"error: interrupted by {e.name}; no output written", file=sys.stderr)
        return e.status
    except KeyboardInterrupt:
        remove_temps()
        print("error: interrupted; no output written", file=sys.stderr)
        return 130
    except OSError as e:  # the machine, not the input: a full disk, a cache not writable
        remove_temps()
        print(f"error: {_os_error(e)}; no output written", file=sys.stderr)
        return 1
    except Warning as e:  # a warning made an error (python -W error, PYTHONWARNINGS=error)
        remove_temps()
        print(f"error: {_warning_as_error(e)}; no output written", file=sys.stderr)
        return 2


def _one_line_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: Any = None,
    line: str | None = None,
) -> None:
    """A warning as one line on stderr, ``warning: FILE:LINE: Category: message``
    (Python's own format quotes the source line below it)."""
    text = " ".join(str(message).split())
    print(f"warning: {filename}:{lineno}: {category.__name__}: {text}", file=sys.stderr)


def _warning_as_error(e: Warning) -> str:
    """One line for a warning raised as an error (``-W error``): where, if it says
    (``filename``, ``lineno``, as :class:`~apf_mujoco.maps.movingai.MapTextWarning`
    does), its category and message."""
    filename, lineno = getattr(e, "filename", None), getattr(e, "lineno", None)
    where = f"{filename}:{lineno}: " if filename else ""
    text = " ".join(str(e).split())
    return f"{where}{type(e).__name__}: {text} (a warning, made an error by -W or PYTHONWARNINGS)"


def _os_error(e: OSError) -> str:
    """One line for an operating-system error that reached the top: what failed,
    on which file, and (a full disk or quota) where the compiled kernels go."""
    import errno

    what = e.strerror or type(e).__name__
    where = f" ({e.filename})" if e.filename else ""
    hint = ""
    if e.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):
        hint = " -- make room (the compiled kernels are cached under NUMBA_CACHE_DIR)"
    return f"{what}{where}{hint}"


def _main(argv: Sequence[str] | None) -> int:
    from apf_mujoco.cli.parsing import EXIT_OK, EXIT_USAGE, UsageError, _one_line
    from apf_mujoco.extras import MissingExtraError

    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in DELEGATED:
        try:
            module = importlib.import_module(DELEGATED[argv[0]][0])
            return module.main(argv[1:], prog=f"apf-mujoco {argv[0]}")
        except MissingExtraError as e:
            print(f"error: {_one_line(e)}", file=sys.stderr)
            return EXIT_USAGE
    from apf_mujoco.output import OutputError
    from apf_mujoco.planning.kernel_mode import KernelModeError
    from apf_mujoco.planning.planners import PlannerError
    from apf_mujoco.planning.scenario import ScenarioError

    try:
        try:
            args = build_parser(argv[0] if argv else None).parse_args(argv)
        except SystemExit as e:  # --help, --version
            return e.code if isinstance(e.code, int) else EXIT_OK
        return args.func(args)
    except (
        UsageError,
        ScenarioError,
        PlannerError,
        OutputError,
        MissingExtraError,
        KernelModeError,
        _render_error(),
    ) as e:
        print(f"error: {_one_line(e)}", file=sys.stderr)
        return EXIT_USAGE
