"""Benchmark planners on the seeded world families, OMPL side by side, against the optimum.

For every family x size x seed (:func:`~apf_mujoco.bench.families.family_scenario`)
each case is planned

* with our planners (:func:`~apf_mujoco.planning.planners.plan_case`; default
  ``improved-apf-rs``), under every rule set of
  :attr:`~apf_mujoco.planning.scenario.Tuning.rules` when the installed
  :class:`~apf_mujoco.planning.scenario.Tuning` has that field (labels
  ``improved-apf-rs/ours``, ``improved-apf-rs/paper``), else under its one
  rule set (label ``improved-apf-rs``);
* with OMPL's RRTConnect and RRT*, each followed by ``simplifyMax``
  (:func:`~apf_mujoco.bench.peers.plan_ompl`; labels ``RRTConnect+simplify``,
  ``RRTstar+simplify``), keeping the RS margin ``D0`` as ``reproduce`` does --
  or, where start and goal are connected only through passages narrower than
  that, the largest of ``D0/2``, ``D0/4``, ``0`` that connects them (recorded
  as ``ompl_clearance_m``). RRTConnect runs until its first solution (capped
  by ``ompl_time_limit``), RRT* for the whole ``ompl_time_limit``. Without the
  OMPL bindings the peers are reported as unavailable.

Every path found is checked independently of the planners' own kernels
(:func:`path_clearance`: shapely distances from the path to each box and
disc, minus the robot radius, and to the border); a path that comes closer
than ``-1e-6`` (a collision), or that does not run from the start to the goal,
counts as a failure (``reason`` ``collision`` / ``bad_path``).

The optimum is the shortest collision-free path of the robot centre on the
free-space polygon of the world view (:meth:`WorldView.free_space`, arcs as
inscribed polygons, so its length is a lower bound of the true optimum within
0.1 %, as in :mod:`apf_mujoco.bench.shortest_path`). ``optimum="visibility"``
(default) computes it with :func:`visibility_shortest_path` (A* over the
tangent visibility graph, built lazily; given the shortest path any planner
found as an upper bound). ``"exact"`` uses
:func:`~apf_mujoco.bench.shortest_path.bounded_shortest_path`
(``extremitypathfinder``): the same lengths where it finishes, but it builds
the visibility graph of every polygon vertex, which we measured at 30-250 s
per 20 m world (after a 20 s compilation) and hours for a 20 m forest, so it
is for small worlds only. ``"none"`` skips the optimum. An optimum not found
within ``optimum_time_limit`` is skipped (``optimum_status`` ``timeout``), and
so are the ratios it would give -- never replaced by an estimate.

Output (:func:`run_family_benchmark`): one record per (family, size, seed,
case, planner), one per world, and a summary per (family, size, planner):
successes / solvable cases, mean and max length / optimal over the successes
that have an optimum, median and max plan time. :func:`family_markdown` is
that summary as a Markdown table. Command line::

    python -m apf_mujoco.bench.family_benchmark --out DIR [--families maze rooms]
        [--sizes 20 50] [--seeds 0 1] [--cases 3] [--planners improved-apf-rs]
        [--ompl-time-limit 1] [--workers 2]

writes ``DIR/families.json`` and ``DIR/families.md``. Worlds are independent
jobs run by a :class:`~concurrent.futures.ProcessPoolExecutor` (``workers=1``:
in this process) and gathered in order, so the results do not depend on
``workers`` -- except what is measured on a clock (plan times, RRT*, and
optima near their time limit).

The package's modules: :mod:`.config` (what a run runs), :mod:`.world_job` (one
world, every case and planner), :mod:`.runner` (the worlds, in a process pool),
:mod:`.summary` (the table) and :mod:`.command` (the command line); the path
check is :mod:`apf_mujoco.bench.path_check`, the optimum
:mod:`apf_mujoco.bench.shortest_path`.
"""

from __future__ import annotations

# Names not in __all__ are imported as themselves (``X as X``): importable here as
# before the split; ``_seed`` and ``_ompl_clearance`` too, by their old private
# names, for apf_mujoco.bench.map_speed.
from apf_mujoco.bench.families import FAMILIES as FAMILIES
from apf_mujoco.bench.families import MAX_SIZE as MAX_SIZE
from apf_mujoco.bench.families import MIN_SIZE as MIN_SIZE
from apf_mujoco.bench.families import family_scenario as family_scenario
from apf_mujoco.bench.family_benchmark.command import build_parser, main
from apf_mujoco.bench.family_benchmark.config import (
    OMPL_LABELS,
    OPTIMUM_METHODS,
    FamilyBenchConfig,
    rule_sets,
)
from apf_mujoco.bench.family_benchmark.runner import machine as machine
from apf_mujoco.bench.family_benchmark.runner import run_family_benchmark
from apf_mujoco.bench.family_benchmark.summary import family_markdown, summarize
from apf_mujoco.bench.measurement import job_seed as _seed  # noqa: F401
from apf_mujoco.bench.path_check import COLLISION_TOLERANCE, path_clearance
from apf_mujoco.bench.path_check import END_TOLERANCE as END_TOLERANCE
from apf_mujoco.bench.path_check import judge_path as judge_path
from apf_mujoco.bench.peers import connecting_clearance as _ompl_clearance  # noqa: F401
from apf_mujoco.bench.shortest_path import ShortestPath as ShortestPath
from apf_mujoco.bench.shortest_path import visibility_shortest_path

__all__ = [
    "COLLISION_TOLERANCE",
    "OMPL_LABELS",
    "OPTIMUM_METHODS",
    "FamilyBenchConfig",
    "build_parser",
    "family_markdown",
    "main",
    "path_clearance",
    "rule_sets",
    "run_family_benchmark",
    "summarize",
    "visibility_shortest_path",
]
