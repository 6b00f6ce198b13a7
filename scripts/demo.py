"""The main job: a demo scenario planned and driven in MuJoCo, headless.

Writes into ``out/demo/`` (or ``--out``):

* ``plans.png``     -- every case planned (paper Fig. 13 style: APF blue, RS red);
* ``results.json``  -- every case driven in MuJoCo (SCENARIO.md result records);
* ``episode.mp4``   -- one case rendered offscreen (OSMesa) with plan overlays;
* ``episode.png``   -- that case's driven path over the planned one.

``--scenario`` is a packaged example's name (``paper_like``, ``traps``,
``dynamic``, ``unreachable``; default ``paper_like``) or a scenario file, so the
demo runs with nothing beside the repository.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from apf_mujoco import scenarios
from apf_mujoco.cli import main as cli


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--scenario",
        default="paper_like",
        help=f"a packaged example ({', '.join(scenarios.names())}) or a scenario file",
    )
    ap.add_argument("--video-case", default="c2", help="case to render as a video")
    ap.add_argument("--out", default="out/demo")
    args = ap.parse_args()
    out = Path(args.out)
    print(f"== planning every case of {Path(args.scenario).name} ==")
    plan_code = cli(["plan", args.scenario, "--plot", str(out / "plans.png")])
    print("\n== driving every case in MuJoCo ==")
    run_code = cli(["run", args.scenario, "--json", str(out / "results.json")])
    print(f"\n== rendering case {args.video_case} ==")
    video_code = cli(
        [
            "run",
            args.scenario,
            "--case",
            args.video_case,
            "--rays",
            "--video",
            str(out / "episode.mp4"),
            "--plot",
            str(out / "episode.png"),
        ]
    )
    return max(plan_code, run_code, video_code)


if __name__ == "__main__":
    sys.exit(main())
