"""Throughput of ``apf-mujoco sweep``: a local process pool against Ray, side by side.

Both executors get the same number of CPUs (``--jobs``, default 2) on this
machine and run the same grids in one run, in turns (``--repeats`` times each,
the order alternating; the means are reported):

* plan mode: every family at ``--plan-size`` m (default 20), seeds
  ``--plan-seeds`` (default 0:20: 100 worlds), 3 cases per world,
  ``improved-apf-rs``;
* run mode (briefly): every family at 12 m, seeds ``--run-seeds`` (default
  0:6: 30 worlds), one case per world driven in MuJoCo.

Each executor is started (timed apart: spawning the pool's workers, starting
a private Ray instance) and warmed up on untimed worlds first, so the figures
are the steady throughput in worlds per second; the rows of every run are
compared (timings aside) and must be equal (exit 1 otherwise)::

    python scripts/benchmark_sweep.py [--jobs 2] [--plan-seeds 0:20] [--run-seeds 0:6]

Needs the ``cluster`` extra (``ray``).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

from apf_mujoco.bench.family_benchmark import machine
from apf_mujoco.bench.sweep import (
    LocalPool,
    RayCluster,
    SweepConfig,
    comparable,
    key_of,
    parse_seeds,
    run_sweep,
)
from apf_mujoco.extras import require


def _seeds(text: str) -> tuple[int, int]:
    try:
        return parse_seeds(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _warm(executor, jobs: int, folder: Path) -> None:
    """Untimed worlds of every family in both modes (seeds no grid uses), so that every
    kernel is compiled and cached and every worker has loaded it."""
    for mode in ("plan", "run"):
        warm = SweepConfig(sizes=(12.0,), seeds=(1000, 1000 + jobs), cases=1, mode=mode)
        out = folder / f"warm-{mode}-{time.monotonic_ns()}.jsonl"
        run_sweep(warm, out, executor=executor)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2, help="CPUs of each executor (default: 2)")
    ap.add_argument("--plan-size", type=float, default=20.0, help="plan-mode world side, m")
    ap.add_argument("--plan-seeds", type=_seeds, default=(0, 20), help="plan-mode seeds A:B")
    ap.add_argument("--run-seeds", type=_seeds, default=(0, 6), help="run-mode seeds A:B")
    ap.add_argument(
        "--repeats", type=int, default=2, help="runs per executor and mode, in turn (default: 2)"
    )
    args = ap.parse_args(argv)
    require("ray", "cluster", "benchmark_sweep.py")
    grids = {
        "plan": SweepConfig(sizes=(args.plan_size,), seeds=args.plan_seeds, cases=3),
        "run": SweepConfig(sizes=(12.0,), seeds=args.run_seeds, cases=1, mode="run"),
    }
    print(f"{machine()}; load average {os.getloadavg()[0]:.2f} at the start", flush=True)
    from apf_mujoco.planning.planners import warm_up

    warm_up()  # compile once here: the workers then load the kernels from the cache
    rows: list[tuple[str, int, str, float, float, float, str]] = []
    with tempfile.TemporaryDirectory(prefix="sweep-bench-") as tmp:
        folder = Path(tmp)
        _warm(None, args.jobs, folder)  # and the optimum's kernel
        started = {}
        executors = {}
        for name, make in (
            ("local pool", lambda: LocalPool(args.jobs)),
            ("Ray (local)", lambda: RayCluster("local", args.jobs)),
        ):
            t0 = time.perf_counter()
            ex = make()
            _warm(ex, args.jobs, folder)
            started[name] = time.perf_counter() - t0
            executors[name] = ex
            print(f"{name}: started and warmed up in {started[name]:.1f} s", flush=True)
        try:
            for mode, cfg in grids.items():
                results: dict[str, list] = {name: [] for name in executors}
                walls: dict[str, list[float]] = {name: [] for name in executors}
                for rep in range(args.repeats):
                    order = list(executors) if rep % 2 == 0 else list(executors)[::-1]
                    for name in order:
                        out = folder / f"{mode}-{name.split()[0]}-{rep}.jsonl"
                        report = run_sweep(cfg, out, executor=executors[name])
                        results[name].append({key_of(r): comparable(r) for r in report.rows})
                        walls[name].append(report.wall_time_s)
                        print(
                            f"{mode} #{rep + 1}: {name}: {report.done} worlds in "
                            f"{report.wall_time_s:.1f} s = {report.worlds_per_s:.2f} worlds/s",
                            flush=True,
                        )
                every = [r for runs in results.values() for r in runs]
                same = "yes" if all(r == every[0] for r in every) else "NO"
                n = len(cfg.worlds())
                for name in executors:
                    wall = sum(walls[name]) / len(walls[name])
                    rows.append((mode, n, name, started[name], wall, n / wall, same))
        finally:
            for ex in executors.values():
                ex.close()
    print()
    print(f"mean of {args.repeats} run(s) each:")
    print("| mode | worlds | executor | start-up s | wall s | worlds / s | same rows |")
    print("|---|---:|---|---:|---:|---:|---|")
    for mode, n, name, start, wall, rate, same in rows:
        print(f"| {mode} | {n} | {name} | {start:.1f} | {wall:.1f} | {rate:.2f} | {same} |")
    print(f"\n{args.jobs} CPUs each; load average {os.getloadavg()[0]:.2f} at the end")
    return 0 if all(r[-1] == "yes" for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
