"""Benchmark the planners on the ten paper-like cases against the true optimum.

Prints, per case and planner, the path length, its ratio to the shortest
collision-free path in C-space (extremitypathfinder), and the median plan time
over repeated runs, then the means over the ten cases next to the seed paper's
figures. Times are measured side by side in this one run on this machine:

* ``warm``: median over ``--repeat`` runs on a prepared world view (its
  free-space polygons already built) -- the situation of replanning;
* ``cold``: a fresh world view every run (polygons built inside the timing).

Usage: ``python scripts/benchmark_planning.py [SCENARIO] [--repeat N]``; SCENARIO is
a packaged example's name (default ``paper_like``) or a scenario file.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from apf_mujoco.bench.reproduce import machine_description
from apf_mujoco.bench.shortest_path import shortest_path
from apf_mujoco.planning.planners import PLANNERS, plan, warm_up
from apf_mujoco.planning.scenario import load_scenario
from apf_mujoco.planning.world import WorldView

DEFAULT = "paper_like"  # the packaged example (apf_mujoco/scenarios)
PAPER = {"improved-apf": (32.12, 2.1), "improved-apf-rs": (20.06, 3.6)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default=DEFAULT)
    ap.add_argument("--repeat", type=int, default=50)
    args = ap.parse_args()
    scn = load_scenario(args.scenario)
    warm_up()
    print(f"machine: {machine_description()}")
    print(f"scenario: {scn.name}, {len(scn.cases)} cases, {args.repeat} repeats\n")
    world = WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)
    opt = {c.name: shortest_path(world, c.start, c.goal).length for c in scn.cases}
    stats: dict[str, dict[str, list[float]]] = {
        p: {"L": [], "r": [], "w": [], "c": [], "ok": []} for p in PLANNERS
    }
    head = f"{'case':<6} {'optimum':>8} |" + "".join(f" {p:>22} |" for p in PLANNERS)
    print(head)
    print(f"{'':<6} {'m':>8} |" + f" {'m (ratio) warm/cold ms':>22} |" * len(PLANNERS))
    for case in scn.cases:
        row = f"{case.name:<6} {opt[case.name]:8.2f} |"
        for p in PLANNERS:
            times = []
            for _ in range(args.repeat):
                t = time.perf_counter()
                res = plan(world, case.start, case.goal, scn.params, p, scn.tuning)
                times.append((time.perf_counter() - t) * 1e3)
            cold = []
            for _ in range(max(3, args.repeat // 10)):
                fresh = WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)
                t = time.perf_counter()
                plan(fresh, case.start, case.goal, scn.params, p, scn.tuning)
                cold.append((time.perf_counter() - t) * 1e3)
            L = res.path_length
            ratio = L / opt[case.name] if res.success else float("nan")
            s = stats[p]
            s["ok"].append(res.success)
            s["w"].append(statistics.median(times))
            s["c"].append(statistics.median(cold))
            if res.success:
                s["L"].append(L)
                s["r"].append(ratio)
            tw, tc = statistics.median(times), statistics.median(cold)
            cell = f"{L:6.2f} ({ratio:5.3f}) {tw:4.2f}/{tc:4.2f}"
            row += f" {cell if res.success else 'failed: ' + res.reason[:14]:>22} |"
        print(row)
    print()
    print(
        f"{'planner':<22} {'success':>7} {'mean m':>8} {'mean ratio':>10} {'max ratio':>9} "
        f"{'median warm ms':>14} {'median cold ms':>14} {'paper m / ms':>13}"
    )
    for p in PLANNERS:
        s = stats[p]
        pm = PAPER.get(p)
        ok = sum(s["ok"])
        mean_L = np.mean(s["L"]) if s["L"] else float("nan")
        print(
            f"{p:<22} {ok:>4}/{len(s['ok']):<2} {mean_L:8.2f} "
            f"{np.mean(s['r']) if s['r'] else float('nan'):10.3f} "
            f"{np.max(s['r']) if s['r'] else float('nan'):9.3f} "
            f"{statistics.median(s['w']):14.3f} {statistics.median(s['c']):14.3f} "
            f"{(f'{pm[0]:.2f} / {pm[1]:.1f}' if pm else '-'):>13}"
        )
    print(
        f"\noptimum mean: {np.mean(list(opt.values())):.2f} m "
        "(shortest path in C-space, no clearance margin)"
    )


if __name__ == "__main__":
    main()
