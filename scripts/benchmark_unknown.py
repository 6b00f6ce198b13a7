"""Unknown and partially known worlds in MuJoCo: every family, both rule sets, side by side.

One run drives, with a local pool of ``--jobs`` workers, the world families
(:mod:`apf_mujoco.bench.families`) at ``--sizes`` (default 12 and 20 m), seeds
``--seeds`` (default 0:3), ``--cases`` cases per world (default 2), knowledge
``unknown`` and ``partial``, each case with a time limit of ``--time-limit``
simulated seconds (default 300, as the issue's new-user trial), under

* rules ``ours`` (the escape on the map seen so far),
* rules ``paper`` (rules (a)-(d) alone), and
* rules ``ours`` with ``--movers`` (default 2) moving cylinders per world
  patrolling across the cases' ways (corridors, doors, gaps between trees).

It prints the ``sweep-summary`` table of each (success, driven length / exact
shortest path, control steps, replanning time per family and knowledge
level) and the targets, over every case (all are solvable by construction):

* reached without contact (target >= 95 %);
* median driven length / shortest known-world path (target <= 1.3);
* median of the per-case median replanning times (target <= 2 ms; 72 rays);
* runs that ended at the time limit with the robot standing still (target 0)::

    python scripts/benchmark_unknown.py [--sizes 12 20] [--seeds 0:3] [--jobs 2]
        [--runs ours paper movers]

It exits 0 when the rules ``ours`` runs (with and without movers) meet the
targets. The JSON lines are kept in ``--out-dir`` (default: a temporary folder).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

from apf_mujoco.bench.family_benchmark import machine
from apf_mujoco.bench.sweep import LocalPool, SweepConfig, parse_seeds, run_sweep, summary_markdown

#: A run that ended at the time limit having stood this long (s) stood still.
STOOD_STILL_S = 5.0


def _seeds(text: str) -> tuple[int, int]:
    try:
        return parse_seeds(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def targets(rows: list[dict]) -> dict[str, float]:
    """The issue's figures over every case of ``rows``."""
    cases = [c for r in rows for c in r["cases"]]
    reached = [c for c in cases if c.get("success") and not c.get("collided")]
    ratios = [c["ratio"] for c in reached if c.get("ratio") is not None]
    replan = [c["replan_ms_median"] for c in cases if c.get("replan_ms_median") is not None]
    standing = [
        c
        for c in cases
        if c.get("reason") == "timeout" and (c.get("stood_still_s") or 0.0) >= STOOD_STILL_S
    ]
    return {
        "cases": len(cases),
        "reached": len(reached),
        "reached_pct": 100.0 * len(reached) / max(len(cases), 1),
        "collided": sum(1 for c in cases if c.get("collided")),
        "ratio_median": statistics.median(ratios) if ratios else float("nan"),
        "replan_ms_median": statistics.median(replan) if replan else float("nan"),
        "timeouts": sum(1 for c in cases if c.get("reason") == "timeout"),
        "timeouts_standing": len(standing),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=float, nargs="+", default=[12.0, 20.0])
    ap.add_argument("--seeds", type=_seeds, default=(0, 3), metavar="A:B")
    ap.add_argument("--cases", type=int, default=2)
    ap.add_argument("--time-limit", type=float, default=300.0)
    ap.add_argument("--movers", type=int, default=2)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument(
        "--runs",
        nargs="+",
        choices=("ours", "paper", "movers"),
        default=["ours", "paper", "movers"],
        help="which of the three runs to drive (default: all)",
    )
    ap.add_argument("--out-dir", type=Path, default=None)
    args = ap.parse_args(argv)
    folder = args.out_dir or Path(tempfile.mkdtemp(prefix="apf-unknown-"))
    folder.mkdir(parents=True, exist_ok=True)
    common = dict(
        sizes=tuple(args.sizes),
        seeds=tuple(args.seeds),
        cases=args.cases,
        knowledge=("unknown", "partial"),
        mode="run",
        time_limit=args.time_limit,
    )
    every = {
        "ours": ("ours", SweepConfig(rules="ours", **common)),
        "paper": ("paper", SweepConfig(rules="paper", **common)),
        "movers": (
            f"ours, {args.movers} movers",
            SweepConfig(rules="ours", movers=args.movers, **common),
        ),
    }
    runs = dict(every[k] for k in every if k in args.runs)
    print(f"# Unknown and partial worlds in MuJoCo ({machine()})\n")
    print(f"Sizes {args.sizes} m, seeds {args.seeds[0]}:{args.seeds[1]}, {args.cases} cases per")
    print(f"world, time limit {args.time_limit:g} s, 72 rays of 3 m; rows: {folder}\n")
    found = {}
    pool = LocalPool(args.jobs)
    try:
        for name, cfg in runs.items():
            t0 = time.perf_counter()
            out = folder / f"{name.replace(', ', '-').replace(' ', '_')}.jsonl"
            report = run_sweep(cfg, out, executor=pool)
            found[name] = targets(report.rows)
            print(f"## {name} ({time.perf_counter() - t0:.0f} s)\n")
            print(summary_markdown(report.rows))
    finally:
        pool.close()
    print("## Targets (every case; all are solvable)\n")
    print(
        "| rules | cases | reached without contact | collided | median driven / shortest "
        "| median replan ms | timeouts | of which standing |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for name, t in found.items():
        print(
            f"| {name} | {t['cases']} | {t['reached']} ({t['reached_pct']:.1f} %) "
            f"| {t['collided']} | {t['ratio_median']:.3f} | {t['replan_ms_median']:.2f} "
            f"| {t['timeouts']} | {t['timeouts_standing']} |"
        )
    print("\nTargets: >= 95 % reached, median ratio <= 1.3, replanning <= 2 ms, none standing.")
    met = all(
        t["reached_pct"] >= 95.0
        and t["ratio_median"] <= 1.3
        and t["replan_ms_median"] <= 2.0
        and t["timeouts_standing"] == 0
        for name, t in found.items()
        if name != "paper"
    )
    return 0 if met else 1


if __name__ == "__main__":
    sys.exit(main())
