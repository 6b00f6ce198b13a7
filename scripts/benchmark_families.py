"""Benchmark planners on the seeded world families, OMPL side by side, against the optimum.

A thin command line over :mod:`apf_mujoco.bench.family_benchmark` (see there for
what is planned, checked and summarised). The default run -- every family at
20 m, seeds 0 and 1, 3 cases per world, ``improved-apf-rs`` under each rule set,
RRTConnect and RRT* with a 1 s limit, 2 workers -- takes a few minutes::

    python scripts/benchmark_families.py --out out/families
    python scripts/benchmark_families.py --out out/families-big --families maze grid \\
        --sizes 50 100 --seeds 0 --cases 2 --ompl-time-limit 5

It writes ``families.json`` (one record per world, per case and planner, and the
summary) and ``families.md`` (the summary table) into the folder and prints the
table.
"""

from __future__ import annotations

import sys

from apf_mujoco.bench.family_benchmark import main

if __name__ == "__main__":
    sys.exit(main(prog="python scripts/benchmark_families.py"))
