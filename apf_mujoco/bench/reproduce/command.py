"""The command line of the reproduction: ``apf-mujoco reproduce``.

``python -m apf_mujoco.bench.reproduce --out DIR [--fast] [--workers N] [--seed S]
[--scenarios DIR] [--families]``: 0 when done, 2 for bad arguments, an
unwritable ``--out`` or a bad scenario file, 128 + the signal number when
stopped by a signal (the old ``--out`` is then left as it was).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from apf_mujoco.bench._cli import Parser, int_at_least, parse_args
from apf_mujoco.bench.families import FAMILIES
from apf_mujoco.bench.report import summary_table
from apf_mujoco.bench.reproduce.config import MOVING_SCENARIO, STATIC_SCENARIO
from apf_mujoco.bench.reproduce.runner import reproduce
from apf_mujoco.extras import MissingExtraError, require
from apf_mujoco.output import Interrupted, OutputError, remove_temps, signals_raise
from apf_mujoco.planning.scenario import ScenarioError

__all__ = ["build_parser", "main"]


def _folder(text: str) -> Path:
    """An argparse ``type`` (``--scenarios``): an existing folder holding both scenario
    files, made absolute (a relative file name alone would name a packaged scenario)."""
    try:
        folder = Path(os.path.abspath(text)) if text else None
        ok = folder is not None and folder.is_dir()
    except (OSError, ValueError):  # a name too long, a NUL
        ok = False
    if not ok:
        raise argparse.ArgumentTypeError(f"not a folder: {text!r}")
    missing = [
        f"{name}.yaml"
        for name in (STATIC_SCENARIO, MOVING_SCENARIO)
        if not (folder / f"{name}.yaml").is_file()
    ]
    if missing:
        raise argparse.ArgumentTypeError(
            f"{' and '.join(missing)} not found in {text!r} (the folder must hold "
            f"{STATIC_SCENARIO}.yaml and {MOVING_SCENARIO}.yaml)"
        )
    return folder


def build_parser(prog: str | None = None) -> argparse.ArgumentParser:
    """The argument parser of :func:`main` (errors raise instead of exiting)."""
    parser = Parser(
        prog=prog or "apf-mujoco reproduce",
        description=(
            "Regenerate the paper's tables and figures (Figs. 13-15, 17, 22-26) from scratch."
        ),
    )
    parser.add_argument(
        "--out",
        required=True,
        metavar="DIR",
        help="output folder: a new one, or an earlier reproduce output (replaced whole "
        "once the run is complete; any other folder is refused)",
    )
    parser.add_argument("--fast", action="store_true", help="a smoke run, under a minute")
    parser.add_argument(
        "--workers", type=int_at_least(1), default=2, metavar="N", help="worker processes"
    )
    parser.add_argument("--seed", type=int_at_least(0), default=0, metavar="S", help="random seed")
    parser.add_argument(
        "--scenarios",
        type=_folder,
        metavar="DIR",
        help=f"read {STATIC_SCENARIO}.yaml and {MOVING_SCENARIO}.yaml from DIR "
        "(default: the scenarios packaged with apf_mujoco)",
    )
    parser.add_argument(
        "--families",
        action="store_true",
        help="also benchmark the known-map families (" + ", ".join(FAMILIES) + ") with both "
        "rule sets and OMPL side by side: families.md, families.json",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def main(argv: Sequence[str] | None = None, prog: str | None = None) -> int:
    """``python -m apf_mujoco.bench.reproduce --out DIR [--fast] [--workers N] [--seed S]``.

    0 when done, 2 for bad arguments, an unwritable ``--out`` (also a full disk)
    or a bad scenario file, 128 + the signal number when stopped by SIGINT (130),
    SIGTERM (143) or SIGHUP (129); the old ``--out`` is then left as it was.
    """
    args = parse_args(build_parser(prog), argv)
    if isinstance(args, int):
        return args
    try:
        # the optimum and the figures are part of every run: check their extras first
        require("extremitypathfinder", "bench", "reproduce (the exact optimum)")
        require("matplotlib", "plot", "reproduce (the figures)")
    except MissingExtraError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    from apf_mujoco.sim import mujoco_gl_problem

    problem = mujoco_gl_problem()  # the moving cases are driven: MuJoCo's import refuses it
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return 2
    try:
        with signals_raise():
            data = reproduce(
                args.out,
                fast=args.fast,
                workers=args.workers,
                seed=args.seed,
                progress=not args.no_progress,
                scenario_dir=args.scenarios,
                families=args.families,
            )
    except (OutputError, ScenarioError, MissingExtraError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:  # Ctrl-C, or SIGTERM/SIGHUP (Interrupted)
        remove_temps()
        how = f" by {err.name}" if isinstance(err, Interrupted) else ""
        print(f"error: interrupted{how}; {args.out} is left as it was", file=sys.stderr)
        return err.status if isinstance(err, Interrupted) else 130
    print(summary_table(data))
    files = ["results.md", "results.json", *data["figures"]]
    if "families" in data:
        files += ["families.md", "families.json"]
    print(
        f"\nwrote {len(files)} files to {args.out} in {data['meta']['wall_time_s']:.0f} s: "
        + ", ".join(files)
    )
    return 0
