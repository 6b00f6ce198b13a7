"""Benchmark the planners on a scenario's static cases against the true optimum.

Prints a table per planner with one row per case: the path length, its ratio
to the shortest collision-free path in C-space (extremitypathfinder), and
three plan times, all measured side by side in this one run on this machine
(after the generic numba warm-up, :func:`~apf_mujoco.planning.planners.warm_up`):

* ``warm``: median over ``--repeat`` plans on a prepared world view (its
  free-space polygons already built) -- the situation of replanning;
* ``cold``: median over ``--cold-repeat`` plans, each on a fresh world view
  (its polygons built inside the timing), interleaved with the warm ones so
  that both see the same load;
* ``first``: the first plan of that planner on that case in this process, on
  a fresh world view (a one-shot ``plan`` call). The first pass plans every
  case with every planner once, ``improved-apf-rs`` first, before any repeat,
  so its column is the very first plan of each case.

Then one summary line per planner, each statistic named: success count; the
mean over the successful cases of the length and of the ratio, and the max
over them of the ratio; the median, the mean and the max over the cases of
the per-case medians (warm, cold) and of the first plans; and the check of
the target "<= 2 ms per case" for ``improved-apf-rs``, warm and cold (the
per-case medians) and for the first plan.

Usage: ``python scripts/benchmark_planning.py [SCENARIO] [--repeat N]
[--cold-repeat N]``; SCENARIO is a packaged example's name (default
``paper_like``) or a scenario file.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Callable, Sequence

import numpy as np

from apf_mujoco.bench.reproduce import machine_description
from apf_mujoco.bench.shortest_path import shortest_path
from apf_mujoco.planning.planners import PLANNERS, PlanResult, plan, warm_up
from apf_mujoco.planning.scenario import Case, Scenario, load_scenario
from apf_mujoco.planning.world import WorldView

DEFAULT = "paper_like"  # the packaged example (apf_mujoco/scenarios)
PAPER = {"improved-apf": (32.12, 2.1), "improved-apf-rs": (20.06, 3.6)}
HEADLINE = "improved-apf-rs"
TARGET_MS = 2.0  # per-case median plan time of HEADLINE


def _timed(run: Callable[[], PlanResult]) -> tuple[PlanResult, float]:
    t = time.perf_counter()
    res = run()
    return res, (time.perf_counter() - t) * 1e3


def _fresh(scn: Scenario) -> WorldView:
    return WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)


def _plan(scn: Scenario, world: WorldView, case: Case, planner: str) -> PlanResult:
    return plan(world, case.start, case.goal, scn.params, planner, scn.tuning)


def _load() -> str:
    """The 1-minute load average (other processes compete for the cores)."""
    return f"{os.getloadavg()[0]:.2f}" if hasattr(os, "getloadavg") else "unknown"


def _fmt(xs: Sequence[float], nd: int = 3) -> str:
    return f"{statistics.median(xs):.{nd}f} / {np.mean(xs):.{nd}f} / {max(xs):.{nd}f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default=DEFAULT)
    ap.add_argument("--repeat", type=int, default=50, help="warm plans per case and planner")
    ap.add_argument("--cold-repeat", type=int, default=20, help="cold plans per case and planner")
    args = ap.parse_args()
    scn = load_scenario(args.scenario)
    warm_up()
    print(f"machine: {machine_description()}; load average {_load()}")
    print(
        f"scenario: {scn.name}, {len(scn.cases)} cases; per case and planner: the first plan, "
        f"{args.cold_repeat} cold, {args.repeat} warm\n"
    )
    opt, rows = _measure(scn, args.repeat, args.cold_repeat)
    _print_cases(rows, opt)
    _print_summary(rows, opt)
    print(f"load average at the end: {_load()}")


def _measure(scn, repeat: int, cold_repeat: int) -> tuple[dict[str, float], dict[str, list[dict]]]:
    """Per case: the optimum; per planner and case: the first, cold and warm plan times."""
    order = [HEADLINE, *(p for p in PLANNERS if p != HEADLINE)]
    first: dict[tuple[str, str], float] = {}
    for case in scn.cases:  # the first pass: nothing of these cases planned before
        for p in order:
            _, first[case.name, p] = _timed(lambda c=case, p=p: _plan(scn, _fresh(scn), c, p))

    world = _fresh(scn)
    opt = {c.name: shortest_path(world, c.start, c.goal).length for c in scn.cases}
    rows: dict[str, list[dict]] = {p: [] for p in PLANNERS}
    for case in scn.cases:
        for p in PLANNERS:
            res = _plan(scn, world, case, p)  # prepares the shared view (polygons built)
            cold, warm = [], []
            for i in range(max(repeat, cold_repeat)):  # interleaved: same load
                if i < cold_repeat:
                    fresh = _fresh(scn)  # made outside the timing; its polygons inside
                    cold.append(_timed(lambda c=case, p=p, w=fresh: _plan(scn, w, c, p))[1])
                if i < repeat:
                    warm.append(_timed(lambda c=case, p=p: _plan(scn, world, c, p))[1])
            rows[p].append(
                {
                    "case": case.name,
                    "res": res,
                    "ratio": res.path_length / opt[case.name] if res.success else float("nan"),
                    "warm": statistics.median(warm),
                    "cold": statistics.median(cold),
                    "first": first[case.name, p],
                }
            )
    return opt, rows


def _print_cases(rows: dict[str, list[dict]], opt: dict[str, float]) -> None:
    for p in PLANNERS:
        print(f"{p}: per case (ms: warm median, cold median, first plan)")
        print(
            f"  {'case':<6} {'optimum m':>9} {'m':>7} {'ratio':>6} "
            f"{'warm ms':>8} {'cold ms':>8} {'first ms':>8}"
        )
        for r in rows[p]:
            res = r["res"]
            got = f"{res.path_length:7.2f} {r['ratio']:6.3f}" if res.success else "      -      -"
            print(
                f"  {r['case']:<6} {opt[r['case']]:9.2f} {got} "
                f"{r['warm']:8.3f} {r['cold']:8.3f} {r['first']:8.3f}"
                + ("" if res.success else f"  failed: {res.reason}")
            )
        print()


def _print_summary(rows: dict[str, list[dict]], opt: dict[str, float]) -> None:
    print("summary (ratio = length / optimum; times in ms)")
    print("  success; mean over successful cases of length m and of ratio; max over them of ratio")
    print("  warm and cold: median / mean / max over cases of the per-case medians")
    print("  first: median / mean / max over cases of the first plan")
    for p in PLANNERS:
        rs = rows[p]
        ok = [r for r in rs if r["res"].success]
        mean_len = np.mean([r["res"].path_length for r in ok]) if ok else float("nan")
        ratios = [r["ratio"] for r in ok]
        pm = PAPER.get(p)
        print(
            f"  {p:<21} {len(ok):>2}/{len(rs):<2} mean {mean_len:6.2f} m, mean ratio "
            f"{np.mean(ratios) if ok else float('nan'):.3f}, max ratio "
            f"{max(ratios) if ok else float('nan'):.3f}"
            + (f" (paper, its map, C++: mean {pm[0]:.2f} m, mean {pm[1]:.1f} ms)" if pm else "")
        )
        print(
            f"  {'':<27} warm {_fmt([r['warm'] for r in rs])}; "
            f"cold {_fmt([r['cold'] for r in rs])}; first {_fmt([r['first'] for r in rs])}"
        )
    print(
        f"\nmean over cases of the optimum: {np.mean(list(opt.values())):.2f} m "
        "(shortest path in C-space, no clearance margin)"
    )
    print(f"target: {HEADLINE} plans each case in <= {TARGET_MS:g} ms")
    for key in ("warm", "cold", "first"):
        over = [r["case"] for r in rows[HEADLINE] if r[key] > TARGET_MS]
        worst = max(r[key] for r in rows[HEADLINE])
        what = "first plan (one plan)" if key == "first" else f"{key} (per-case median)"
        verdict = "met" if not over else f"NOT met ({', '.join(over)})"
        print(f"  {what:<23}: max over cases {worst:.3f} ms -> {verdict}")


if __name__ == "__main__":
    main()
