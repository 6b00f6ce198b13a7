"""Benchmark the MuJoCo layer: real-time factor, replanning time, rendering rate.

Three figures, measured side by side in this one run on this machine:

1. real-time factor (simulated s per wall s, headless, no rendering) of the
   ten paper-like cases driven with ``improved-apf-rs`` (target >= 100x);
2. replanning time per control step (median and worst, ms) of every
   dynamic / partial / unknown case, 72 rays (target median <= 2 ms);
3. rendering rate (frames/s) at 640x480 of the paper-like world, bare and
   with the plan overlays and rangefinder rays (target >= 30 frames/s).

Usage: ``python scripts/benchmark_sim.py [--skip-render]``. The scenarios are the
packaged examples (``paper_like``, ``dynamic``, ``traps``), found by name.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from apf_mujoco.planning.planners import plan_case
from apf_mujoco.planning.scenario import load_scenario
from apf_mujoco.sim.episode import run_episode
from apf_mujoco.sim.scene import build_scene


def real_time_factor() -> None:
    scn = load_scenario("paper_like")
    print("1. real-time factor, paper-like cases, improved-apf-rs, headless")
    print(f"{'case':<6} {'ok':<4} {'sim s':>6} {'wall s':>7} {'RTF':>6}")
    sims, walls = [], []
    run_episode(scn, scn.cases[-1])  # warm-up: JIT compilation is not what we measure
    for case in scn.cases:
        t = time.perf_counter()
        res = run_episode(scn, case)
        wall = time.perf_counter() - t
        sims.append(res.sim_time_s)
        walls.append(wall)
        ok = "yes" if res.success else "NO"
        print(
            f"{case.name:<6} {ok:<4} {res.sim_time_s:6.1f} {wall:7.3f} {res.sim_time_s / wall:6.0f}"
        )
    print(
        f"total: {sum(sims):.1f} sim s in {sum(walls):.2f} wall s = {sum(sims) / sum(walls):.0f}x "
        "(scene build and planning included)\n"
    )


def replanning() -> None:
    print("2. replanning per control step (ms), improved-apf-rs vs improved-apf, 72 rays")
    print(
        f"{'case':<22} {'knowledge':<9} {'planner':<16} {'ok':<4} {'steps':>6} "
        f"{'median':>7} {'p95':>7} {'worst':>7}"
    )
    medians = []
    for file, names in (("dynamic", None), ("traps", ["u-trap-unknown"])):
        scn = load_scenario(file)
        for case in scn.cases:
            if names and case.name not in names:
                continue
            for planner in ("improved-apf-rs", "improved-apf"):
                res = run_episode(scn, case, planner)
                t = np.asarray(res.replan_times_ms)
                medians.append(float(np.median(t)))
                print(
                    f"{scn.name + '/' + case.name:<22} {case.knowledge:<9} {planner:<16} "
                    f"{'yes' if res.success else 'NO':<4} {res.n_control_steps:>6} "
                    f"{np.median(t):7.3f} {np.percentile(t, 95):7.3f} {t.max():7.2f}"
                )
    print(f"median of the medians: {np.median(medians):.3f} ms\n")


def rendering(frames: int = 150) -> None:
    from apf_mujoco.sim.render import EpisodeRenderer

    scn = load_scenario("paper_like")
    case = scn.case("c2")
    scene = build_scene(scn, case)
    plan = plan_case(scn, case)
    print("3. rendering 640x480, top-down camera, OSMesa")
    for label, overlay, rays in (
        ("bare scene", False, False),
        ("plan overlays", True, False),
        ("overlays + 72 rays", True, True),
    ):
        with EpisodeRenderer(scene, width=640, height=480, show_rays=rays) as r:
            if overlay:
                r.set_plan(plan.path, plan.apf_path)
            r.render()
            t = time.perf_counter()
            for _ in range(frames):
                r.render()
            fps = frames / (time.perf_counter() - t)
        print(f"{label:<20} {fps:6.1f} frames/s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip-render", action="store_true")
    args = ap.parse_args()
    from apf_mujoco.bench.reproduce import machine_description

    print(f"machine: {machine_description()}\n")
    real_time_factor()
    replanning()
    if not args.skip_render:
        rendering()


if __name__ == "__main__":
    main()
