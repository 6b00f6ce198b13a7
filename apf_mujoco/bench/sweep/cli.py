"""The command line of a sweep: ``apf-mujoco sweep`` and ``apf-mujoco sweep-summary``.

``apf-mujoco sweep --out FILE.jsonl ...`` runs the grid's missing worlds
(:func:`~apf_mujoco.bench.sweep.run.run_sweep`) and prints the summary;
``apf-mujoco sweep-summary FILE.jsonl ... [--plot PATH] [--md PATH]`` summarises
sweep files (shards may be given together). :func:`add_sweep_commands`
registers both on the ``apf-mujoco`` sub-parsers.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Callable, Mapping
from typing import Any

from apf_mujoco.bench._cli import whole_number
from apf_mujoco.bench.families import FAMILIES, MAX_SIZE, MIN_SIZE
from apf_mujoco.bench.sweep.grid import (
    MAX_MOVERS,
    MODES,
    OPTIMUM_METHODS,
    SweepConfig,
    SweepError,
    key_of,
    parse_seeds,
    parse_shard,
)
from apf_mujoco.bench.sweep.plots import plot_summary
from apf_mujoco.bench.sweep.run import run_sweep
from apf_mujoco.bench.sweep.store import read_rows
from apf_mujoco.bench.sweep.summary import summary_markdown
from apf_mujoco.output import (
    PLOT_FORMATS,
    Interrupted,
    WriteError,
    atomic_path,
    check_distinct,
    check_writable,
    output_format,
    remove_temps,
)
from apf_mujoco.planning.mechanisms import MECHANISMS
from apf_mujoco.planning.planners import PLANNERS
from apf_mujoco.planning.scenario import KNOWLEDGE_LEVELS, RULE_SETS

SWEEP_EPILOG = (
    "Seeds are half-open (A:B is A..B-1). Each finished world is appended to --out as "
    "one JSON line; rerunning the same command skips the worlds already there, so an "
    "interrupted sweep resumes. Exit status: 0 when every world of the grid (shard) is "
    "in --out, whatever its cases' outcome; 2 for a bad option or output (one message), "
    "also when --out cannot be written (a full disk: the line cut short is cut off, so "
    "--out keeps its complete lines and the same command resumes once there is room); "
    "128 + the signal number when interrupted (130 for Ctrl-C), the lines written kept."
)


def _seeds_arg(text: str) -> tuple[int, int]:
    try:
        return parse_seeds(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _shard_arg(text: str) -> tuple[int, int]:
    try:
        return parse_shard(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _number_arg(lo: float, hi: float, what: str) -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            v = math.nan
        if not (math.isfinite(v) and lo <= v <= hi) or v <= 0:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return v

    return parse


def _default_jobs() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


def add_sweep_commands(sub: Any, formatter_class: type | None = None) -> None:
    """Register ``sweep`` and ``sweep-summary`` on the ``apf-mujoco`` sub-parsers ``sub``."""
    kw: dict[str, Any] = {} if formatter_class is None else {"formatter_class": formatter_class}
    _add_sweep_parser(sub, kw)
    _add_summary_parser(sub, kw)


def _add_sweep_parser(sub: Any, kw: Mapping[str, Any]) -> None:
    """``apf-mujoco sweep``: the output and mode, the grid, the executor, the settings."""
    sw = sub.add_parser(
        "sweep",
        help="run a resumable grid of world families x seeds x planners (plan or MuJoCo runs)",
        description="Run every world of a grid -- world families x sizes x seeds x planners x "
        "knowledge levels, and scenario files x planners x knowledge levels -- planned "
        "(geometry only) or driven in MuJoCo, locally or on Ray, one JSON line per world "
        "appended to --out.",
        epilog=SWEEP_EPILOG,
        **kw,
    )
    sw.add_argument(
        "--out", required=True, metavar="FILE.jsonl", help="JSON-lines file to append to"
    )
    sw.add_argument(
        "--mode",
        choices=MODES,
        default="plan",
        help="plan: the planner on the static map (like 'apf-mujoco plan'); run: each case "
        "driven in MuJoCo (like 'apf-mujoco run')",
    )
    _add_grid_options(sw)
    _add_executor_options(sw)
    _add_setting_options(sw)
    sw.add_argument("--no-progress", action="store_true", help="no progress bar")
    sw.set_defaults(func=cmd_sweep)


def _add_grid_options(sw: argparse.ArgumentParser) -> None:
    """The grid: families, sizes, seeds, planners, knowledge levels, cases, the shard."""
    sw.add_argument(
        "--families",
        nargs="+",
        choices=FAMILIES,
        metavar="FAMILY",
        help=f"world families, of {', '.join(FAMILIES)} (default: all; none with --scenarios)",
    )
    sw.add_argument(
        "--scenarios",
        nargs="+",
        metavar="FILE",
        help="scenario files (e.g. from import-map), each a family file:<name> of one world, "
        "every case of it run; x planners x knowledge levels, not x sizes x seeds",
    )
    sw.add_argument(
        "--sizes",
        nargs="+",
        type=_number_arg(MIN_SIZE, MAX_SIZE, f"a world side in {MIN_SIZE:g}..{MAX_SIZE:g} m"),
        metavar="M",
        help="world sides in m (square worlds) (default: 20)",
    )
    sw.add_argument(
        "--seeds",
        type=_seeds_arg,
        default="0:3",
        metavar="A:B",
        help="world seeds A..B-1 (half-open, as Python's range; one seed: A)",
    )
    sw.add_argument(
        "--planners",
        nargs="+",
        choices=PLANNERS,
        metavar="PLANNER",
        help=f"planners, of {', '.join(PLANNERS)} (default: improved-apf-rs)",
    )
    sw.add_argument(
        "--knowledge",
        nargs="+",
        choices=KNOWLEDGE_LEVELS,
        metavar="LEVEL",
        help=f"knowledge levels of the cases, of {', '.join(KNOWLEDGE_LEVELS)}; partial and "
        "unknown need --mode run (default: known)",
    )
    sw.add_argument("--cases", type=whole_number(1, 1000), default=3, help="cases per world")
    sw.add_argument(
        "--shard",
        type=_shard_arg,
        default="0/1",
        metavar="i/N",
        help="run only shard i of N (0 <= i < N): the worlds whose key hashes to i mod N; "
        "the N shards are disjoint and together the whole grid, whatever the options' order",
    )


def _add_executor_options(sw: argparse.ArgumentParser) -> None:
    """Where the worlds run: local worker processes or Ray."""
    sw.add_argument(
        "--jobs",
        type=whole_number(1, 4096),
        default=_default_jobs(),
        metavar="N",
        help="local worker processes (1: in this process); with --ray local, Ray's CPUs",
    )
    sw.add_argument(
        "--ray",
        metavar="ADDRESS",
        help="send the worlds to Ray instead of a local pool: 'auto' (the running cluster), "
        "a cluster address (ray://HOST:10001, HOST:6379), or 'local' (a private instance); "
        "needs the cluster extra",
    )


def _add_setting_options(sw: argparse.ArgumentParser) -> None:
    """The settings every world is run with: optimum, time limit, rules, mechanisms, movers."""
    sw.add_argument(
        "--optimum",
        choices=OPTIMUM_METHODS,
        default="visibility",
        help="shortest path for length / optimal: the family benchmark's visibility graph, or none",
    )
    sw.add_argument(
        "--optimum-time-limit",
        type=_number_arg(0.0, 1e6, "seconds > 0"),
        default=30.0,
        metavar="S",
        help="seconds per case for the optimum; past it the case's optimum_status is timeout",
    )
    sw.add_argument(
        "--time-limit",
        type=_number_arg(0.0, 1e6, "seconds > 0"),
        metavar="S",
        help="run mode: simulated seconds per case (default: the cases' own, 120)",
    )
    sw.add_argument("--rules", choices=RULE_SETS, help="rule set (default: the Tuning default)")
    sw.add_argument(
        "--without",
        nargs="+",
        choices=list(MECHANISMS),
        metavar="MECHANISM",
        help=f"switch mechanisms off: {', '.join(MECHANISMS)}",
    )
    sw.add_argument(
        "--movers",
        type=whole_number(0, MAX_MOVERS),
        default=0,
        metavar="N",
        help="moving cylinders per world, each crossing a case's shortest way from wall to "
        "wall (a corridor, a door); they need --mode run",
    )


def _add_summary_parser(sub: Any, kw: Mapping[str, Any]) -> None:
    """``apf-mujoco sweep-summary``: the files, and where to write the Markdown and figure."""
    su = sub.add_parser(
        "sweep-summary",
        help="summarise sweep JSON-lines files as Markdown tables (and a figure)",
        description="Summarise the rows of sweep files (shards may be given together) per "
        "mode, family, size, planner and knowledge level, as Markdown on stdout.",
        epilog="Exit status: 0 when done, 2 for a bad file or option (one message): a "
        "file that is not a regular file, a line that is no sweep row (naming the file, the "
        "line and the field), rows of one mode with different settings, --plot without rows, "
        "an output that cannot be written.",
        **kw,
    )
    su.add_argument("files", nargs="+", metavar="FILE.jsonl", help="sweep output(s)")
    su.add_argument("--md", metavar="PATH", help="also write the Markdown to PATH (.md)")
    su.add_argument(
        "--plot",
        metavar="PATH",
        help=f"draw success and length / optimal per family ({', '.join(PLOT_FORMATS)}; "
        "needs the plot extra)",
    )
    su.set_defaults(func=cmd_sweep_summary)


def config_from_args(args: argparse.Namespace) -> SweepConfig:
    """The :class:`SweepConfig` of parsed ``sweep`` arguments."""
    return SweepConfig(
        families=tuple(args.families or (() if getattr(args, "scenarios", None) else FAMILIES)),
        sizes=tuple(args.sizes or (20.0,)),
        seeds=tuple(args.seeds),
        planners=tuple(args.planners or ("improved-apf-rs",)),
        knowledge=tuple(args.knowledge or ("known",)),
        mode=args.mode,
        cases=args.cases,
        optimum=args.optimum,
        optimum_time_limit=args.optimum_time_limit,
        time_limit=args.time_limit,
        rules=args.rules,
        without=tuple(args.without or ()),
        shard=tuple(args.shard),
        movers=args.movers,
        scenarios=tuple(getattr(args, "scenarios", None) or ()),
    )


def _error(err: SweepError) -> int:
    print(f"error: {' '.join(str(err).split())}", file=sys.stderr)
    return 2


def cmd_sweep(args: argparse.Namespace) -> int:
    """``apf-mujoco sweep``: run the grid's missing worlds, print the summary.

    Exit status (:data:`SWEEP_EPILOG`): 0 when every world is in ``--out``; 2
    for a bad option or output, and for an output that cannot be written (a
    full disk: one line naming the file and the reason; the file keeps its
    complete lines, so the same command resumes); 128 + the signal number when
    interrupted.
    """
    from tqdm import tqdm

    bar = None
    state = {"written": 0}
    try:
        config = config_from_args(args)
        if args.ray is not None:
            from apf_mujoco.extras import require

            require("ray", "cluster", "--ray")
            if not args.ray.strip():
                raise SweepError("--ray", "empty address; give auto, local or HOST:PORT")
        n_keys = len(config.worlds())
        bar = tqdm(
            total=n_keys,
            desc="sweep",
            unit="world",
            disable=True if args.no_progress else None,
            leave=False,
            file=sys.stderr,
        )

        def progress(done: int, todo: int, row: Mapping[str, Any]) -> None:
            state["written"] = done
            if done == 1:
                bar.update(n_keys - todo)
            bar.set_postfix_str(key_of(row).label(), refresh=False)
            bar.update()

        report = run_sweep(config, args.out, jobs=args.jobs, ray=args.ray, progress=progress)
    except SweepError as err:
        return _error(err)
    except WriteError as err:  # a full disk: the line cut short was cut off again
        print(
            f"error: {' '.join(str(err).split())}; {args.out} keeps its complete lines "
            f"({state['written']} new world(s)); make room and run the same command again "
            "to resume",
            file=sys.stderr,
        )
        return 2
    except KeyboardInterrupt as err:  # Ctrl-C, or SIGTERM/SIGHUP (Interrupted)
        remove_temps()
        how = f" by {err.name}" if isinstance(err, Interrupted) else ""
        print(
            f"error: interrupted{how}; {args.out} keeps its complete lines "
            f"({state['written']} new world(s)); run the same command again to resume",
            file=sys.stderr,
        )
        return err.status if isinstance(err, Interrupted) else 130
    finally:
        if bar is not None:
            bar.close()
    notes = []
    if report.dropped_tail:
        notes.append(
            f"Dropped the incomplete last line ({report.dropped_tail} bytes) of {args.out} "
            "left by an interrupted write."
        )
    print(summary_markdown(report.rows, notes), end="")
    i, n = config.shard
    shard = f" (shard {i}/{n})" if n > 1 else ""
    rate = f", {report.worlds_per_s:.2f} worlds/s" if report.done else ""
    print(
        f"\nsweep{shard}: {report.total} worlds; {report.skipped} already in {args.out}, "
        f"{report.done} run in {report.wall_time_s:.1f} s ({report.executor}{rate})"
    )
    return 0


def cmd_sweep_summary(args: argparse.Namespace) -> int:
    """``apf-mujoco sweep-summary``: Markdown tables (and a figure) of sweep files.

    Exit status: 0 when done; 2 (one line) for a bad file (not a regular file,
    a line that is no sweep row, rows of one mode with different settings), a
    bad option, ``--plot`` without any row to draw, or an output that cannot be
    written.
    """
    try:
        outputs = [(f"--{flag}", getattr(args, flag)) for flag in ("md", "plot")]
        outputs = [(what, p) for what, p in outputs if p is not None]
        for what, p in outputs:
            if what == "--md":
                output_format(p, {".md": "markdown"}, "--md")
            else:
                output_format(p, PLOT_FORMATS, "--plot")
                from apf_mujoco.extras import require

                require("matplotlib", "plot", "--plot")
            check_writable(p, what)
        check_distinct(outputs, [("sweep file", f) for f in args.files])
        rows, notes = read_rows(args.files, "sweep-summary")
        if args.plot and not rows:
            raise SweepError("--plot", f"no sweep rows to draw in {', '.join(args.files)}")
    except SweepError as err:
        return _error(err)
    text = summary_markdown(rows, notes)
    print(text, end="")
    if args.plot:
        try:
            plot_summary(rows, args.plot)
        except SweepError as err:
            return _error(err)
        print(f"plot written to {args.plot}")
    if args.md:
        with atomic_path(args.md, "--md") as tmp:
            tmp.write_text(text, encoding="utf-8")
        print(f"summary written to {args.md}")
    return 0
