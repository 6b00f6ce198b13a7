"""Frames per second of the episode renderer, with and without overlays, in one run.

Renders ``paper_like`` case c2 (its plan, the robot halfway along it, the driven
path so far) at 640x480 with the top-down camera, in four settings: the bare
scene; overlays (plan, driven path, robot and target markers) and the text
panel; the same plus the 72 rangefinder rays; and the tracking camera with
overlays. The settings are interleaved over ``--rounds`` rounds and each one's
median is reported (frames per second of wall-clock time, and CPU time per
frame), so a load that comes and goes on a shared machine biases none of them.

Usage (headless: OSMesa)::

    MUJOCO_GL=osmesa PYOPENGL_PLATFORM=osmesa python scripts/benchmark_render.py

``--frames`` frames per round (default 60), ``--width``/``--height`` (640x480).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

SETTINGS = (
    # label, renderer keywords
    ("bare scene (no overlays, no text)", dict(overlays=False, hud=False)),
    ("overlays + text + legend", dict(overlays=True, hud=True)),
    ("overlays + text + 72 rays", dict(overlays=True, hud=True, show_rays=True)),
    ("tracking camera, overlays + text", dict(overlays=True, hud=True, camera="tracking")),
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=60, help="frames per setting and round")
    ap.add_argument("--rounds", type=int, default=5, help="rounds (settings interleaved)")
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    args = ap.parse_args()

    from apf_mujoco.bench.reproduce import machine_description
    from apf_mujoco.planning.planners import plan_case
    from apf_mujoco.planning.scenario import load_scenario
    from apf_mujoco.sim.render import EpisodeRenderer
    from apf_mujoco.sim.scene import build_scene

    scn = load_scenario("paper_like")
    case = scn.case("c2")
    plan = plan_case(scn, case)
    path = np.asarray(plan.path)
    print(f"machine: {machine_description()}")
    print(f"MUJOCO_GL={os.environ.get('MUJOCO_GL', '(unset)')}, {args.width}x{args.height}")
    print(
        f"paper_like/c2: {len(path)} RS points, {len(plan.apf_path)} APF points; "
        f"{args.rounds} rounds of {args.frames} frames, median\n"
    )
    renderers = []
    for label, kw in SETTINGS:
        scene = build_scene(scn, case)
        scene.place_robot(path[len(path) // 2])
        r = EpisodeRenderer(
            scene, width=args.width, height=args.height, planner="improved-apf-rs", **kw
        )
        r.set_plan(plan.path, plan.apf_path)
        r.driven.extend(np.asarray(p) for p in path[: len(path) // 2])
        r.render()  # warm up: first GL calls, font
        renderers.append((label, r))
    fps: dict[str, list[float]] = {label: [] for label, _ in SETTINGS}
    cpu: dict[str, list[float]] = {label: [] for label, _ in SETTINGS}
    try:
        for _ in range(args.rounds):
            for label, r in renderers:
                t, c = time.perf_counter(), time.process_time()
                for _ in range(args.frames):
                    r.render()
                fps[label].append(args.frames / (time.perf_counter() - t))
                cpu[label].append(1e3 * (time.process_time() - c) / args.frames)
    finally:
        for _, r in renderers:
            r.close()
    # CPU time counts every thread of the process (OSMesa's llvmpipe renders on
    # several): less sensitive than frames/s to other programs on the machine.
    for label, values in fps.items():
        print(
            f"{label:<36} {statistics.median(values):6.1f} frames/s "
            f"(min {min(values):.1f}, max {max(values):.1f}), "
            f"{statistics.median(cpu[label]):5.1f} ms CPU per frame"
        )


if __name__ == "__main__":
    main()
