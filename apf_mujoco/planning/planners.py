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

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from apf_mujoco.planning.apf import apf_point_sequence
from apf_mujoco.planning.bidirectional import OneWayPlan, bidirectional
from apf_mujoco.planning.geodesic import prepare_geodesic
from apf_mujoco.planning.geometry import polyline_length
from apf_mujoco.planning.regression_search import erase_loops, regression_search
from apf_mujoco.planning.scenario import Case, Params, Scenario, Tuning
from apf_mujoco.planning.world import WorldView, map_is_known, merge_for

PLANNERS: tuple[str, ...] = (
    "apf",
    "improved-apf",
    "improved-apf-rs",
    "bidirectional-apf",
    "bidirectional-apf-rs",
)
DEFAULT_PLANNER = "improved-apf-rs"


class PlannerError(ValueError):
    """Bad planner name or arguments."""


@dataclass(frozen=True)
class PlanResult:
    """What a planner returns.

    ``path`` is the path to drive (the RS path for ``*-rs`` planners, otherwise
    the APF points); ``apf_path`` the improved/traditional APF point sequence it
    came from. ``plan_time_ms`` is the wall time of this call. ``direction`` is
    ``"backward"`` when the bidirectional planner kept the goal->start plan.
    """

    planner: str
    success: bool
    reason: str
    path: np.ndarray
    apf_path: np.ndarray
    plan_time_ms: float
    wall_follows: int = 0
    direction: str = "forward"
    #: Replanning: the robot should not drive on (``reason`` says why: the goal is
    #: ``unreachable``, the wall round it was lapped, the robot ``stalled``).
    ends_episode: bool = False
    #: Replanning, rules "ours" in sensed worlds: the moving obstacles seen now,
    #: (K, 5) rows ``x, y, vx, vy, id`` (:meth:`MovingObstacles.seen_now`), for the
    #: velocity commands' clearance filter; ``None`` where nothing is tracked.
    moving: np.ndarray | None = None
    #: Wall time (ms) this call spent preparing the map (:func:`prepare`), apart
    #: from ``plan_time_ms``: 0 when the view was prepared before.
    prepare_ms: float = 0.0

    @property
    def path_length(self) -> float:
        return polyline_length(self.path)

    @property
    def apf_length(self) -> float:
        return polyline_length(self.apf_path)

    def min_clearance(self, world: WorldView) -> float:
        """Least C-space clearance along the returned path."""
        if len(self.path) < 2:
            return world.clearance(self.path[0]) if len(self.path) else float("nan")
        return float(world.path_clearances(self.path).min())


def finite_point(name: str, p: Sequence[float]) -> np.ndarray:
    """``p`` as a finite (x, y) array, or :class:`PlannerError` naming ``name``."""
    try:
        a = np.asarray(p, dtype=np.float64)
    except (TypeError, ValueError):
        raise PlannerError(f"{name}: expected (x, y) numbers, got {p!r}") from None
    if a.shape != (2,):
        raise PlannerError(f"{name}: expected (x, y), got shape {a.shape}")
    if not np.isfinite(a).all():
        raise PlannerError(f"{name}: not finite: ({a[0]}, {a[1]})")
    return a


def check_point(name: str, p: Sequence[float], world: WorldView) -> np.ndarray:
    """``p`` as a finite (x, y) inside the world and outside every known obstacle."""
    a = finite_point(name, p)
    W, H = world.size
    if world.border and not (0.0 <= a[0] <= W and 0.0 <= a[1] <= H):
        raise PlannerError(
            f"{name} ({a[0]:g}, {a[1]:g}) is outside the world [0, {W:g}] x [0, {H:g}]"
        )
    c = world.clearance(a)
    if c < -1e-9:
        raise PlannerError(
            f"{name} ({a[0]:g}, {a[1]:g}) is inside an obstacle or closer than the robot radius "
            f"to one (C-space clearance {c:.3f} m)"
        )
    return a


def check_params(params: Params) -> Params:
    """Every Table 1 parameter finite and > 0."""
    for f in dataclasses.fields(params):
        v = getattr(params, f.name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            raise PlannerError(f"params.{f.name}: must be a finite number > 0, got {v!r}")
    return params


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
    erased first (:func:`~apf_mujoco.planning.regression_search.erase_loops`)."""
    if tuning.rules == "ours" and tuning.enabled("loop_erasure"):
        keep = 1.0 - tuning.rs_tolerance_fraction
        points = erase_loops(points, world, params.D0, tuning.loop_erasure_radius, keep)
    return regression_search(points, world, rs_clearance(params, tuning))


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
        warm_up()  # compile the kernels before the time budget starts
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
    (:mod:`apf_mujoco.planning.corridor`) -- and return the milliseconds it took
    (about 0 when the view was prepared already). :func:`plan` calls it before
    its clock starts and reports the time as ``prepare_ms``."""
    tuning = tuning or Tuning()
    t0 = time.perf_counter()
    if planner == "apf":  # the baseline neither checks reachability nor escapes
        return 0.0
    if world.has_geometry:
        world.free_space(0.0, merge=merge_for(tuning.rules))
    if tuning.rules == "ours" and tuning.enabled("geodesic_escape") and map_is_known(world):
        prepare_geodesic(world, params, tuning)
    return (time.perf_counter() - t0) * 1e3


_warmed = False


def warm_up() -> None:
    """Load the compiled kernels (numba) once -- the one-shot planners' and the
    sensed-world ones of the replanner -- so that the first timed plan is not
    charged with it (:func:`plan` calls it before its first plan: compiling on
    a fresh install takes a minute, which must not eat a plan's time budget).
    Cheap after the first run (the machine code is cached)."""
    global _warmed
    if _warmed:
        return
    _warmed = True
    from apf_mujoco.planning.replanning import warm_up_sensed
    from apf_mujoco.planning.scenario import Box, Cylinder

    world = WorldView.from_shapes(
        (6.0, 6.0), 0.2, [Box((3.0, 3.0), (0.4, 2.0)), Cylinder((3.0, 5.0), 0.3)]
    )
    for name in PLANNERS:
        plan(world, (1.0, 3.0), (5.0, 3.0), Params(), name)
    # the corridor's kernels (a big map's geodesic search: this one is small)
    plan(world, (1.0, 3.0), (5.0, 3.0), Params(), tuning=Tuning(geodesic_corridor_cells=1))
    warm_up_sensed()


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
