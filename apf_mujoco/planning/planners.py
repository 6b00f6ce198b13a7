"""Planners by name, and the plan result.

=========================  ==================================================
``apf``                    traditional APF (Khatib), no escape: the baseline
``improved-apf``           improved fields + wall-following (Sections 3.2-3.3)
``improved-apf-rs``        improved APF + regression search (default, 3.4)
``bidirectional-apf``      both directions, keep the shorter improved-APF path
                           (Section 5.2, as the paper does it)
``bidirectional-apf-rs``   both directions, keep the shorter RS path (ours)
=========================  ==================================================

In a known world the improved planners first check that the goal lies in the
start's connected component of free C-space, and report ``unreachable`` at
once when it does not (the traditional baseline does not look).
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from apf_mujoco.planning import kernel_mode
from apf_mujoco.planning.apf import apf_point_sequence
from apf_mujoco.planning.bidirectional import OneWayPlan, bidirectional
from apf_mujoco.planning.geodesic import prepare_geodesic
from apf_mujoco.planning.inflation import (
    inflated_regression_search,
    inflating,
    preferred_clearance,
    smooth_clearance,
)
from apf_mujoco.planning.narrow_passages import prepare_finer_grids
from apf_mujoco.planning.plan_result import (
    PlannerError,
    PlanResult,
    check_params,
    check_point,
    finite_point,
)
from apf_mujoco.planning.regression_search import erase_loops, regression_search
from apf_mujoco.planning.scenario import Case, Params, Scenario, Tuning
from apf_mujoco.planning.search_arrays import compile_fills
from apf_mujoco.planning.world import WorldView, map_is_known, merge_for

__all__ = [
    "DEFAULT_PLANNER",
    "PLANNERS",
    "PlanResult",
    "PlannerError",
    "check_params",
    "check_planner",
    "check_point",
    "finite_point",
    "plan",
    "plan_case",
    "prepare",
    "rs_clearance",
    "shortcut",
    "warm_up",
]

PLANNERS: tuple[str, ...] = (
    "apf",
    "improved-apf",
    "improved-apf-rs",
    "bidirectional-apf",
    "bidirectional-apf-rs",
)
DEFAULT_PLANNER = "improved-apf-rs"


def check_planner(name: str) -> str:
    if name not in PLANNERS:
        raise PlannerError(f"unknown planner {name!r}; choose one of: {', '.join(PLANNERS)}")
    return name


def _one_way(
    world: WorldView, params: Params, tuning: Tuning, rs: bool, start, goal, deadline: float
) -> OneWayPlan:
    out = apf_point_sequence(
        world, start, goal, params, improved=True, escape=True, tuning=tuning, deadline=deadline
    )
    path = shortcut(out.points, world, params, tuning) if rs else out.points
    return OneWayPlan(out.points, path, out.success, out.reason, out.wall_follows)


def rs_clearance(params: Params, tuning: Tuning) -> float:
    """The clearance RS keeps: ``D0`` (Section 3.4); with rules ``"ours"`` less
    ``tuning.rs_tolerance_fraction`` of it, so that points on the wall followed at
    exactly ``D0`` -- and the chords of its rounded corners -- stay connectable."""
    if tuning.rules == "paper":
        return params.D0
    return params.D0 * (1.0 - tuning.rs_tolerance_fraction)


def shortcut(points: np.ndarray, world: WorldView, params: Params, tuning: Tuning) -> np.ndarray:
    """RS of the APF points (Section 3.4); with rules ``"ours"`` their loops
    erased first (:func:`~apf_mujoco.planning.regression_search.erase_loops`),
    and with ``tuning.inflation`` above ``D0`` RS keeping that clearance where
    the points had it, the result pushed off the walls towards it
    (:mod:`apf_mujoco.planning.inflation`)."""
    P = preferred_clearance(params, tuning)
    keep = 1.0 - tuning.rs_tolerance_fraction
    if tuning.rules == "ours" and tuning.enabled("loop_erasure"):
        points = erase_loops(points, world, P, tuning.loop_erasure_radius, keep)
    if not inflating(params, tuning):
        return regression_search(points, world, rs_clearance(params, tuning))
    path = inflated_regression_search(points, world, params.D0, P, keep)
    return smooth_clearance(path, world, P)


def _plan_one_way(world, s, g, params, tuning, planner) -> tuple[OneWayPlan, str]:
    """The plan of ``planner`` from ``s`` to ``g`` and which direction it kept;
    both directions share one ``tuning.plan_time_budget_s``."""
    deadline = time.perf_counter() + tuning.plan_time_budget_s
    if planner == "apf":
        out = apf_point_sequence(
            world, s, g, params, improved=False, escape=False, tuning=tuning, deadline=deadline
        )
        return OneWayPlan(out.points, out.points, out.success, out.reason, 0), "forward"
    if world.has_geometry and not world.connected(s, g, merge=merge_for(tuning.rules)):
        return OneWayPlan(s[None], s[None], False, "unreachable"), "forward"
    if planner in ("bidirectional-apf", "bidirectional-apf-rs"):
        # Section 5.2 compares the two improved-APF paths ("bidirectional-apf");
        # ours compares the two paths after RS
        rs = planner == "bidirectional-apf-rs"
        return bidirectional(lambda a, b: _one_way(world, params, tuning, rs, a, b, deadline), s, g)
    rs = planner == "improved-apf-rs"
    return _one_way(world, params, tuning, rs, s, g, deadline), "forward"


def plan(
    world: WorldView,
    start: Sequence[float],
    goal: Sequence[float],
    params: Params,
    planner: str = DEFAULT_PLANNER,
    tuning: Tuning | None = None,
) -> PlanResult:
    """Plan a path from ``start`` to ``goal`` in ``world`` with the named planner.

    ``tuning`` (default :class:`~apf_mujoco.planning.scenario.Tuning`) holds
    the constants the paper leaves open.
    """
    check_planner(planner)
    check_params(params)
    if tuning is not None and not isinstance(tuning, Tuning):
        raise PlannerError(f"tuning: expected a Tuning, got {type(tuning).__name__}")
    s = check_point("start", start, world)
    g = check_point("goal", goal, world)
    if not _warmed:
        warm_up(sensed=False)  # compile the kernels before the time budget starts
    tuning = tuning or Tuning()
    prep_ms = prepare(world, params, tuning, planner)
    t0 = time.perf_counter()
    one, which = _plan_one_way(world, s, g, params, tuning, planner)
    ms = (time.perf_counter() - t0) * 1e3
    return PlanResult(
        planner,
        one.success,
        one.reason,
        one.path,
        one.apf_path,
        ms,
        one.wall_follows,
        which,
        prepare_ms=prep_ms,
    )


def prepare(
    world: WorldView, params: Params, tuning: Tuning | None = None, planner: str = DEFAULT_PLANNER
) -> float:
    """Build, once per world view, what every plan on it reuses -- the free
    C-space polygons of the reachability check and, on known maps with rules
    ``ours``, the geodesic grid's clearances and its coarse graph
    (:mod:`apf_mujoco.planning.corridor`), and the finer grids of passages
    narrower than its cell (:mod:`apf_mujoco.planning.narrow_passages`) -- and
    return the milliseconds it took (about 0 when the view was prepared
    already). :func:`plan` calls it before its clock starts and reports the
    time as ``prepare_ms``."""
    tuning = tuning or Tuning()
    t0 = time.perf_counter()
    if planner == "apf":  # the baseline neither checks reachability nor escapes
        return 0.0
    kernel_mode.poll()
    if world.has_geometry:
        world.free_space(0.0, merge=merge_for(tuning.rules))
    if tuning.rules == "ours" and tuning.enabled("geodesic_escape") and map_is_known(world):
        prepare_geodesic(world, params, tuning)
        prepare_finer_grids(world, params, tuning)
    return (time.perf_counter() - t0) * 1e3


_warmed = False
_warmed_sensed = False
_marked: set[str] = set()  # the readiness marks made (kernel_mode.mark_ready)


def warm_up(sensed: bool = True) -> None:
    """Load the compiled kernels (numba) once -- the one-shot planners' and, with
    ``sensed``, the sensed-world ones of the replanner -- so that the first timed
    plan is not charged with it (:func:`plan` calls it, without the sensed ones,
    before its first plan: compiling on a fresh install takes a minute, which
    must not eat a plan's time budget). Cheap after the first run (the machine
    code is cached); a one-shot ``plan`` command loads only what it uses.

    With every kernel loaded, the cache is marked ready
    (:func:`~apf_mujoco.planning.kernel_mode.mark_ready`). A process that runs
    the kernels' Python source (:mod:`~apf_mujoco.planning.kernel_mode`) has
    nothing to load: there it only switches to the compiled kernels once a
    background compile has cached them."""
    global _warmed, _warmed_sensed
    if kernel_mode.choose_kernels(allow_interpreted=False) == "interpreted":
        return  # their Python source: nothing to load (kernel_mode)
    if not _warmed:
        _warmed = True
        from apf_mujoco.planning.scenario import Box, Cylinder

        world = WorldView.from_shapes(
            (6.0, 6.0), 0.2, [Box((3.0, 3.0), (0.4, 2.0)), Cylinder((3.0, 5.0), 0.3)]
        )
        for name in PLANNERS:
            plan(world, (1.0, 3.0), (5.0, 3.0), Params(), name)
        # the corridor's kernels (a big map's geodesic search: this one is small)
        plan(world, (1.0, 3.0), (5.0, 3.0), Params(), tuning=Tuning(geodesic_corridor_cells=1))
        compile_fills()  # (that plan's sets are the pool's, filled: a big map's are lazy)
    if "plans" not in _marked:  # a plan's kernels: the first half of a compile
        _marked.add("plans")
        kernel_mode.mark_ready(sensed=False)
    if sensed and not _warmed_sensed:
        _warmed_sensed = True
        from apf_mujoco.planning.replanning import warm_up_sensed

        warm_up_sensed()
    if _warmed_sensed and "sensed" not in _marked:
        _marked.add("sensed")
        kernel_mode.mark_ready()


kernel_mode.on_switch(warm_up)


def plan_case(
    scenario: Scenario,
    case: Case,
    planner: str = DEFAULT_PLANNER,
    start: Sequence[float] | None = None,
    goal: Sequence[float] | None = None,
    world: WorldView | None = None,
) -> PlanResult:
    """Plan one case of a scenario from its a-priori world view, with the
    scenario's parameters and tuning."""
    world = world or WorldView.for_case(scenario, case)
    return plan(
        world,
        case.start if start is None else start,
        case.goal if goal is None else goal,
        scenario.params,
        planner,
        scenario.tuning,
    )
