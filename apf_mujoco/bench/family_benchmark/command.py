"""The command line of the families benchmark.

::

    python -m apf_mujoco.bench.family_benchmark --out DIR [--families maze rooms]
        [--sizes 20 50] [--seeds 0 1] [--cases 3] [--planners improved-apf-rs]
        [--ompl-time-limit 1] [--workers 2]

writes ``DIR/families.json`` and ``DIR/families.md`` and prints the table.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from apf_mujoco.bench._cli import Parser, int_at_least, parse_args, positive_number
from apf_mujoco.bench.families import FAMILIES
from apf_mujoco.bench.families.command import world_side
from apf_mujoco.bench.family_benchmark.config import OPTIMUM_METHODS, FamilyBenchConfig
from apf_mujoco.bench.family_benchmark.runner import run_family_benchmark
from apf_mujoco.bench.family_benchmark.summary import family_markdown
from apf_mujoco.output import (
    Interrupted,
    OutputError,
    atomic_path,
    remove_temps,
    signals_raise,
    write_json,
)

__all__ = ["build_parser", "main"]


def build_parser(prog: str | None = None) -> argparse.ArgumentParser:
    from apf_mujoco.planning.planners import PLANNERS

    d = FamilyBenchConfig()
    ap = Parser(
        prog=prog or "python -m apf_mujoco.bench.family_benchmark",
        description="Benchmark planners (ours under each rule set, OMPL RRTConnect and RRT*) "
        "on seeded world families against the shortest path.",
    )
    ap.add_argument("--out", required=True, metavar="DIR", help="folder for families.json/.md")
    ap.add_argument(
        "--families", nargs="+", choices=FAMILIES, default=list(d.families), help="world families"
    )
    ap.add_argument(
        "--sizes", nargs="+", type=world_side, default=list(d.sizes), help="world sides, m"
    )
    ap.add_argument(
        "--seeds", nargs="+", type=int_at_least(0), default=list(d.seeds), help="world seeds"
    )
    ap.add_argument("--cases", type=int_at_least(1), default=d.cases, help="cases per world")
    ap.add_argument(
        "--planners", nargs="+", choices=PLANNERS, default=list(d.planners), help="our planners"
    )
    ap.add_argument(
        "--rules",
        nargs="+",
        default=None,
        help="rule sets of our planners (default: every one Tuning has)",
    )
    ap.add_argument("--no-ompl", action="store_true", help="leave the OMPL peers out")
    ap.add_argument(
        "--ompl-time-limit",
        type=positive_number,
        default=d.ompl_time_limit,
        help="s: the cap of RRTConnect, the budget of RRT*",
    )
    ap.add_argument(
        "--optimum",
        choices=OPTIMUM_METHODS,
        default=d.optimum,
        help="how the shortest path is computed (none: no ratios)",
    )
    ap.add_argument(
        "--optimum-time-limit",
        type=positive_number,
        default=d.optimum_time_limit,
        help="s per case",
    )
    ap.add_argument("--workers", type=int_at_least(1), default=2, help="worker processes")
    ap.add_argument("--seed", type=int_at_least(0), default=d.seed, help="seed of the OMPL runs")
    ap.add_argument("--quiet", action="store_true", help="no progress lines")
    return ap


def main(argv: Sequence[str] | None = None, prog: str | None = None) -> int:
    """Command line: run, write ``families.json`` and ``families.md``, print the table."""
    ap = build_parser(prog)
    args = parse_args(ap, argv, prefix=f"error: {ap.prog}")
    if isinstance(args, int):
        return args
    out = Path(args.out)
    try:
        if out.exists() and not out.is_dir():
            raise OutputError(f"{out}: exists and is not a folder")
        cfg = FamilyBenchConfig(
            families=tuple(dict.fromkeys(args.families)),
            sizes=tuple(dict.fromkeys(args.sizes)),
            seeds=tuple(dict.fromkeys(args.seeds)),
            cases=args.cases,
            planners=tuple(dict.fromkeys(args.planners)),
            rules=None if args.rules is None else tuple(args.rules),
            ompl=not args.no_ompl,
            ompl_time_limit=args.ompl_time_limit,
            optimum=args.optimum,
            optimum_time_limit=args.optimum_time_limit,
            workers=args.workers,
            seed=args.seed,
        )
    except ValueError as err:
        print(f"error: {ap.prog}: {err}", file=sys.stderr)
        return 2
    try:
        with signals_raise():
            data = run_family_benchmark(cfg, progress=not args.quiet)
            text = family_markdown(data)
            out.mkdir(parents=True, exist_ok=True)
            write_json(out / "families.json", data)
            with atomic_path(out / "families.md", "Markdown") as tmp:
                tmp.write_text(
                    f"# Planners on world families\n\n{data['meta']['machine']}; "
                    f"{data['meta']['wall_time_s']:.0f} s\n\n{text}",
                    encoding="utf-8",
                )
    except KeyboardInterrupt as err:  # Ctrl-C, or SIGTERM/SIGHUP (Interrupted)
        remove_temps()
        how = f" by {err.name}" if isinstance(err, Interrupted) else ""
        print(f"error: interrupted{how}; no output written", file=sys.stderr)
        return err.status if isinstance(err, Interrupted) else 130
    except (OSError, OutputError) as err:
        print(f"error: {ap.prog}: {err}", file=sys.stderr)
        return 2
    print(text, end="")
    return 0
