"""Benchmark the planners on seeded random solvable worlds against the true optimum.

For seeds ``0..N-1`` it draws ``random_scenario(seed, n_obstacles=(LO, HI),
solvable=True)`` (20 x 20 m, one case whose goal is connected to its start in
free C-space), plans the case with each planner and computes the shortest
collision-free path (``shortest_path``, via the exact and faster
``bounded_shortest_path``). It prints per planner the success rate, the mean
and median ratio of the planned path (the RS path for ``*-rs`` planners) to
the shortest path over the successful runs, and the median plan time.

Every plan gets a fresh world view, so its time includes building the
free-space polygons it needs (a "cold" plan). Results do not depend on the
number of worker processes (seeds are independent and gathered in order);
plan times do depend on the machine and its load.

Usage: ``python scripts/benchmark_random.py [--n 1000] [--obstacles 5 40]
[--workers 2] [--json OUT.json]``
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import statistics
import sys
import time
from collections import Counter
from collections.abc import Iterable, Sequence
from typing import Any

from apf_mujoco.bench.random_worlds import GenerationError, random_scenario
from apf_mujoco.bench.shortest_path import bounded_shortest_path
from apf_mujoco.output import write_json
from apf_mujoco.planning.planners import plan, warm_up
from apf_mujoco.planning.world import WorldView

PLANNERS: tuple[str, ...] = ("improved-apf-rs", "bidirectional-apf-rs", "apf")


def run_seed(seed: int, obstacles: tuple[int, int]) -> dict[str, Any]:
    """Plan one random world with every planner; the record of that world."""
    try:
        scn = random_scenario(seed, n_obstacles=obstacles, solvable=True)
    except GenerationError as err:
        return {"seed": seed, "error": str(err)}
    case = scn.cases[0]
    rec: dict[str, Any] = {"seed": seed, "obstacles": len(scn.obstacles), "plans": {}}
    for name in PLANNERS:
        world = WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)
        res = plan(world, case.start, case.goal, scn.params, name, scn.tuning)
        rec["plans"][name] = {
            "success": bool(res.success),
            "reason": res.reason,
            "length": res.path_length,
            "time_ms": res.plan_time_ms,
            "wall_follows": res.wall_follows,
        }
    ok = [p["length"] for p in rec["plans"].values() if p["success"]]
    t0 = time.perf_counter()
    world = WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)
    best = bounded_shortest_path(world, case.start, case.goal, upper=min(ok) if ok else None)
    rec["shortest"] = best.length
    rec["shortest_ms"] = (time.perf_counter() - t0) * 1e3
    return rec


def _run(args: tuple[int, tuple[int, int]]) -> dict[str, Any]:
    return run_seed(*args)


def run_all(n: int, obstacles: tuple[int, int], workers: int) -> list[dict[str, Any]]:
    """Records of seeds ``0..n-1``, in seed order."""
    jobs = [(seed, obstacles) for seed in range(n)]
    out: list[dict[str, Any]] = []
    step = max(1, n // 10)
    t0 = time.perf_counter()

    def progress(done: int) -> None:
        if done % step == 0 or done == n:
            print(f"  {done}/{n} worlds, {time.perf_counter() - t0:.0f} s", file=sys.stderr)

    if workers <= 1:
        warm_up()
        for job in jobs:
            out.append(_run(job))
            progress(len(out))
        return out
    ctx = mp.get_context("fork" if sys.platform.startswith("linux") else "spawn")
    with ctx.Pool(workers, initializer=warm_up) as pool:
        for rec in pool.imap(_run, jobs, chunksize=1):
            out.append(rec)
            progress(len(out))
    return out


def _fmt(x: float, spec: str) -> str:
    return "-" if not math.isfinite(x) else format(x, spec)


def summarise(records: Iterable[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per planner: successes, ratios to the optimum, plan times, failure reasons."""
    recs = [r for r in records if "plans" in r]
    summary: dict[str, dict[str, Any]] = {}
    for name in PLANNERS:
        ratios, times, reasons = [], [], Counter()
        wins = 0
        for r in recs:
            p = r["plans"][name]
            times.append(p["time_ms"])
            if p["success"]:
                wins += 1
                if math.isfinite(r["shortest"]) and r["shortest"] > 0.0:
                    ratios.append(p["length"] / r["shortest"])
            else:
                reasons[p["reason"]] += 1
        summary[name] = {
            "worlds": len(recs),
            "successes": wins,
            "success_rate": wins / len(recs) if recs else math.nan,
            "ratio_mean": statistics.fmean(ratios) if ratios else math.nan,
            "ratio_median": statistics.median(ratios) if ratios else math.nan,
            "ratio_max": max(ratios) if ratios else math.nan,
            "time_median_ms": statistics.median(times) if times else math.nan,
            "time_mean_ms": statistics.fmean(times) if times else math.nan,
            "time_max_ms": max(times) if times else math.nan,
            "failures": dict(reasons.most_common()),
        }
    return summary


def print_table(summary: dict[str, dict[str, Any]]) -> None:
    head = (
        f"{'planner':<22}{'success':>15}{'ratio mean':>12}{'ratio median':>14}"
        f"{'ratio max':>11}{'time median':>13}{'time mean':>11}{'time max':>10}"
    )
    print(head)
    print("-" * len(head))
    for name, s in summary.items():
        rate = f"{s['successes']}/{s['worlds']} {_fmt(100 * s['success_rate'], '.1f')}%"
        print(
            f"{name:<22}{rate:>15}{_fmt(s['ratio_mean'], '.3f'):>12}"
            f"{_fmt(s['ratio_median'], '.3f'):>14}{_fmt(s['ratio_max'], '.3f'):>11}"
            f"{_fmt(s['time_median_ms'], '.1f') + ' ms':>13}"
            f"{_fmt(s['time_mean_ms'], '.1f') + ' ms':>11}"
            f"{_fmt(s['time_max_ms'], '.0f') + ' ms':>10}"
        )
    print("\nfailure reasons:")
    for name, s in summary.items():
        text = ", ".join(f"{k} {v}" for k, v in s["failures"].items()) or "none"
        print(f"  {name:<22}{text}")


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000, help="number of worlds (seeds 0..N-1)")
    ap.add_argument(
        "--obstacles",
        type=int,
        nargs=2,
        default=(5, 40),
        metavar=("LO", "HI"),
        help="obstacle count range per world, inclusive (default 5 40)",
    )
    ap.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--json", metavar="OUT.json", help="also write the per-world records")
    args = ap.parse_args(argv)
    lo, hi = args.obstacles
    if args.n < 1 or lo < 0 or hi < lo or args.workers < 1:
        ap.error("need --n >= 1, 0 <= LO <= HI and --workers >= 1")
    t0 = time.perf_counter()
    records = run_all(args.n, (lo, hi), args.workers)
    wall = time.perf_counter() - t0
    errors = [r for r in records if "error" in r]
    summary = summarise(records)
    print(
        f"{args.n} random solvable worlds (seeds 0..{args.n - 1}), {lo}-{hi} obstacles, "
        f"20 x 20 m; {args.workers} worker(s), {wall:.0f} s wall time\n"
    )
    print_table(summary)
    if errors:
        print(f"\n{len(errors)} seed(s) could not be generated: {[r['seed'] for r in errors]}")
    sp = [r["shortest_ms"] for r in records if "shortest_ms" in r]
    if sp:
        print(f"\nshortest path: median {statistics.median(sp):.0f} ms, max {max(sp):.0f} ms")
    if args.json:
        write_json(args.json, {"summary": summary, "records": records})
    return 0


if __name__ == "__main__":
    sys.exit(main())
