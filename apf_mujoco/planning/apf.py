"""APF stepping: the point sequence of the traditional or the improved APF.

The robot follows the net force -- eq. (12) for the traditional APF (paper
Section 3.1), eq. (20) for the improved one (Section 3.2.2) -- in steps of
fixed length ``step`` (Table 1's step size; steps 1-5 of Section 3.4):
``q_{i+1} = q_i + step * F(q_i) / |F(q_i)|``, stopped when the goal is within
one step, when the robot is stuck (:mod:`apf_mujoco.planning.local_minimum`) or
when the step budget is spent. A step that would end inside or cross a C-space
obstacle is never taken: the loop stops with ``BLOCKED`` instead, which the
improved planner treats like a local minimum. The improved planner escapes
every stop by wall-following (Section 3.3, Fig. 7:
:mod:`apf_mujoco.planning.wall_following`), remembering its stops and leave
points in an :class:`~apf_mujoco.planning.escape.EscapeState`.

The loop is compiled (numba); one call runs until an event, so a whole plan
costs a handful of Python calls.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numba import njit

from apf_mujoco.planning import kernel_mode
from apf_mujoco.planning.escape import EscapeState, follow_escape
from apf_mujoco.planning.forces import net_force_rows
from apf_mujoco.planning.geodesic import geodesic_escape
from apf_mujoco.planning.geometry import (
    BOUNDARY_TOL,
    near_features,
    obstacle_features,
    segment_clearance,
)
from apf_mujoco.planning.local_minimum import (
    STUCK,
    StepStatus,
    is_local_minimum,
    is_oscillating,
    lacks_progress,
    stuck_criteria,
)
from apf_mujoco.planning.mechanisms import field_mask
from apf_mujoco.planning.scenario import Params, Tuning
from apf_mujoco.planning.wall_following import WallFollowResult, follow_wall_known
from apf_mujoco.planning.world import WorldView, map_is_known

__all__ = [
    "ApfOutcome",
    "apf_point_sequence",
    "apf_steps",
    "default_step_budget",
    "field_params",
    "stuck_reason",
]

# The statuses as plain integers: compile-time constants of the kernels below.
_REACHED = int(StepStatus.REACHED)
_LOCAL_MINIMUM = int(StepStatus.LOCAL_MINIMUM)
_OSCILLATION = int(StepStatus.OSCILLATION)
_NO_PROGRESS = int(StepStatus.NO_PROGRESS)
_BLOCKED = int(StepStatus.BLOCKED)
_MAX_STEPS = int(StepStatus.MAX_STEPS)


#: Most APF points stepped into one buffer (see :func:`apf_point_sequence`).
CHUNK_STEPS = 50_000

#: Most steps of one APF point sequence (32 MB of points), whatever the world
#: and the step: a 20 m world at Table 1's step needs 20 000.
MAX_BUDGET_STEPS = 2_000_000


@njit(cache=True)
def goal_clearances(gx, gy, w):
    """C-space clearance of the goal from every obstacle (for eqs. (19)-(20))."""
    feats = np.empty((w.n_obstacles, 4))
    obstacle_features(gx, gy, w, feats)
    return feats[:, 0].copy()


@njit(cache=True)
def _finish_at_goal(qx, qy, gx, gy, w, step, n, out):
    """The goal within one step and in the clear: ``(n, status)`` with the goal
    appended, or ``(-1, -1)`` when the goal is not reachable from here yet."""
    dist_g = math.sqrt((qx - gx) ** 2 + (qy - gy) ** 2)
    if dist_g > step or segment_clearance(qx, qy, gx, gy, w) < -BOUNDARY_TOL:
        return -1, -1
    if n >= out.shape[0]:
        return n, _MAX_STEPS
    if dist_g > 1e-9:
        out[n, 0] = gx
        out[n, 1] = gy
        return n + 1, _REACHED
    out[n - 1, 0] = gx  # already there up to round-off: snap, do not repeat the point
    out[n - 1, 1] = gy
    return n, _REACHED


@njit(cache=True)
def _would_collide(qx, qy, nx, ny, feats, w, step):
    """Whether the step ``q -> n`` enters or crosses a C-space obstacle (checked
    exactly only when an obstacle is within one step).

    From the C-space boundary itself -- a start exactly ``robot.radius`` from a
    wall, which SCENARIO.md allows -- a step that leaves the boundary without
    dipping below it is no collision."""
    here = feats[0, 0]
    for i in range(1, feats.shape[0]):
        here = min(here, feats[i, 0])
    if here > step * 1.000001:
        return False
    c = segment_clearance(qx, qy, nx, ny, w)
    if c > 0.0:
        return False
    on_boundary = here <= BOUNDARY_TOL and c >= -BOUNDARY_TOL
    return not (on_boundary and segment_clearance(nx, ny, nx, ny, w) > here)


@njit(cache=True)
def _forget_sides(sides, sided, n_sided, idx, m):
    """Clear the tangent side of every obstacle in ``sided[:n_sided]`` that has
    no row ``idx[:m]`` (both ascending): it is beyond ``rho0`` now."""
    r = 0
    for a in range(n_sided):
        i = sided[a]
        while r < m and idx[r] < i:
            r += 1
        if r == m or idx[r] != i:
            sides[i] = 0


@njit(cache=True)
def _sided(sides, sided, idx, m):
    """Store the obstacles of the rows ``idx[:m]`` with a tangent side in ``sided``."""
    n = 0
    for r in range(m):
        if sides[idx[r]] != 0:
            sided[n] = idx[r]
            n += 1
    return n


@njit(cache=True)
def apf_steps(qx, qy, gx, gy, w, params, criteria, field, out):
    """Step the APF from ``q`` towards ``g`` in world ``w``, writing points into ``out``.

    ``params`` = :func:`field_params`, ``criteria`` =
    :func:`~apf_mujoco.planning.local_minimum.stuck_criteria`, ``field`` =
    :func:`~apf_mujoco.planning.mechanisms.field_mask`. ``out[0]`` is
    ``q``; at most ``len(out) - 1`` steps are taken. Returns ``(n_points,
    status)``, the status a :class:`StepStatus` (``MAX_STEPS`` when ``out``
    filled up).
    """
    k, d, eta, rho0, d_ob, d_gr, step = (
        params[0],
        params[1],
        params[2],
        params[3],
        params[4],
        params[5],
        params[6],
    )
    # Only the obstacles within ``reach`` of q are looked at (the spatial index
    # of :mod:`apf_mujoco.planning.geometry`): beyond rho0 an obstacle adds no
    # force, and beyond one step it cannot be hit (``_would_collide``).
    reach = max(rho0, step * 1.000001)
    feats = np.empty((w.n_obstacles, 4))
    idx = np.empty(w.n_obstacles, dtype=np.int64)
    gclear = goal_clearances(gx, gy, w)
    sides = np.zeros(w.n_obstacles, dtype=np.int64)
    sided = np.empty(w.n_obstacles, dtype=np.int64)  # the obstacles with sides != 0
    n_sided = 0
    best = np.empty(out.shape[0])
    out[0, 0] = qx
    out[0, 1] = qy
    best[0] = math.sqrt((qx - gx) ** 2 + (qy - gy) ** 2)
    n = 1
    while True:
        done, status = _finish_at_goal(qx, qy, gx, gy, w, step, n, out)
        if done >= 0:
            return done, status
        if n >= out.shape[0]:
            return n, _MAX_STEPS
        m = near_features(qx, qy, w, reach, idx, feats)
        _forget_sides(sides, sided, n_sided, idx, m)  # (net_force clears them beyond rho0)
        fx, fy = net_force_rows(
            qx, qy, gx, gy, idx, feats, m, gclear, sides, k, d, eta, rho0, d_ob, d_gr, field
        )
        n_sided = _sided(sides, sided, idx, m)
        fnorm = math.sqrt(fx * fx + fy * fy)
        if is_local_minimum(fx, fy, criteria[0]) or not fnorm > 0.0:
            return n, _LOCAL_MINIMUM  # (a zero force has no direction even untested)
        nx = qx + step * fx / fnorm
        ny = qy + step * fy / fnorm
        if _would_collide(qx, qy, nx, ny, feats[:m], w, step):  # never inside an obstacle
            return n, _BLOCKED
        qx = nx
        qy = ny
        out[n, 0] = qx
        out[n, 1] = qy
        best[n] = min(best[n - 1], math.sqrt((qx - gx) ** 2 + (qy - gy) ** 2))
        n += 1
        if is_oscillating(out, n, criteria[1], criteria[2], step):
            return n, _OSCILLATION
        if lacks_progress(best, n, criteria[3], criteria[4]):
            return n, _NO_PROGRESS


# ---------------------------------------------------------------------------
# Python driver: APF stepping with the wall-following escape
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class ApfOutcome:
    """The APF point sequence, how it ended, and how many wall-follows it took."""

    points: np.ndarray
    success: bool
    reason: str  # "" on success
    wall_follows: int


def field_params(params: Params) -> np.ndarray:
    """Table 1's field parameters and step in the order :func:`apf_steps` reads them:
    ``[k, d, eta, rho0, d_ob, d_gr, step]``."""
    return np.array(
        [params.k, params.d, params.eta, params.rho0, params.d_ob, params.d_gr, params.step],
        dtype=np.float64,
    )


def default_step_budget(
    world: WorldView, step: float, tuning: Tuning | None = None, perimeters: float | None = None
) -> int:
    """A generous but bounded number of steps: ``perimeters`` world perimeters
    (default ``tuning.budget_perimeters``), at most :data:`MAX_BUDGET_STEPS`."""
    if perimeters is None:
        perimeters = (tuning or Tuning()).budget_perimeters
    return min(int(perimeters * 2 * (world.size[0] + world.size[1]) / step), MAX_BUDGET_STEPS)


def stuck_reason(
    world: WorldView, q: np.ndarray, goal: np.ndarray, status: StepStatus, rho0: float
) -> str:
    """Name an APF failure the way the paper does (Fig. 1): a stop near a goal
    that lies within an obstacle's repulsion is the non-reachable target."""
    if status in STUCK:
        goal_clear = world.clearance(goal)
        if goal_clear < rho0 and float(np.hypot(*(q - goal))) <= 2.0 * rho0 + goal_clear:
            return "non_reachable_target"
    return status.reason


class _PointSequence:
    """The growing APF point sequence of one plan, within its step budget."""

    def __init__(self, start: np.ndarray, budget: int) -> None:
        self.chunks = [start[None]]
        self.q = start
        self.used = 0
        self.budget = budget

    @property
    def left(self) -> int:
        return max(self.budget - self.used, 0)

    def add(self, points: np.ndarray) -> None:
        take = points[: self.left]
        if len(take):
            self.chunks.append(take)
            self.used += len(take)
            self.q = take[-1].copy()

    def outcome(self, success: bool, reason: str, wall_follows: int) -> ApfOutcome:
        return ApfOutcome(np.vstack(self.chunks), success, reason, wall_follows)


def apf_point_sequence(
    world: WorldView,
    start: tuple[float, float] | np.ndarray,
    goal: tuple[float, float] | np.ndarray,
    params: Params,
    *,
    improved: bool = True,
    escape: bool = True,
    tuning: Tuning | None = None,
    max_steps: int | None = None,
    deadline: float | None = None,
) -> ApfOutcome:
    """The APF point sequence from ``start`` to ``goal``.

    The points are stepped in buffers of at most :data:`CHUNK_STEPS` (so memory
    does not grow with a huge budget; the stuck tests restart at each buffer),
    and the plan fails with ``time_budget`` once ``tuning.plan_time_budget_s``
    is spent, or at ``deadline`` (a ``time.perf_counter()`` value) when given
    (checked between buffers and wall-follows).

    ``improved=False, escape=False`` is the traditional APF (Khatib), which
    stops at the first local minimum or oscillation. ``improved=True`` uses the
    improved fields; with ``escape=True`` every stop is escaped by
    wall-following (Fig. 7) until the goal is reached, the robot laps a wall
    without a leave point, or the step budget is spent.
    """
    tuning = tuning or Tuning()
    if deadline is None:
        deadline = time.perf_counter() + tuning.plan_time_budget_s
    crit = stuck_criteria(tuning)
    prm = field_params(params)
    field = field_mask(improved, tuning.without)
    budget = max_steps if max_steps is not None else default_step_budget(world, params.step, tuning)
    g = np.asarray(goal, dtype=np.float64)
    seq = _PointSequence(np.asarray(start, dtype=np.float64).copy(), budget)
    memory = EscapeState(params, tuning)
    wall_follows = 0
    run = [seq.q[None]]  # the points of the APF run since the last escape
    while True:
        if time.perf_counter() > deadline:
            return seq.outcome(False, "time_budget", wall_follows)
        kernel_mode.poll()  # a fresh install: compiled from here once they are
        out = np.empty((min(seq.left, CHUNK_STEPS) + 1, 2))
        q = seq.q
        n, code = apf_steps(q[0], q[1], g[0], g[1], world.kernel, prm, crit, field, out)
        status = StepStatus(code)
        seq.add(out[1:n])
        run.append(out[1:n])
        if status == StepStatus.REACHED:
            return seq.outcome(True, "", wall_follows)
        if seq.left == 0:
            return seq.outcome(False, "max_steps", wall_follows)
        if status == StepStatus.MAX_STEPS:
            continue  # the buffer filled before the budget: step on from here
        if not escape:
            return seq.outcome(False, stuck_reason(world, seq.q, g, status, params.rho0), 0)
        wf = _escape(world, seq.q, g, params, tuning, memory, np.vstack(run))
        run = []
        wall_follows += 1
        if len(wf.points) == 0 and not wf.left:
            return seq.outcome(False, wf.reason or "blocked", wall_follows)
        seq.add(wf.points)
        run.append(seq.q[None])
        if wf.left and float(np.hypot(*(seq.q - g))) <= 1e-9:  # the final approach reached it
            return seq.outcome(True, "", wall_follows)
        if not wf.left:
            return seq.outcome(False, _lap_reason(world, seq, g, wf, params), wall_follows)
        if seq.left == 0:
            return seq.outcome(False, "max_steps", wall_follows)


def _escape(
    world: WorldView,
    q: np.ndarray,
    goal: np.ndarray,
    params: Params,
    tuning: Tuning,
    memory: EscapeState,
    track: np.ndarray,
) -> WallFollowResult:
    """The escape from the stop ``q``: on a known map with rules ``"ours"`` along
    the geodesic (:mod:`apf_mujoco.planning.geodesic`; ``track``: the APF run
    that ended at ``q``), else -- and where the geodesic grid does not connect
    ``q`` to the goal -- by wall-following (Fig. 7)."""
    if tuning.rules == "ours" and tuning.enabled("geodesic_escape") and map_is_known(world):
        esc = memory.begin(q, float(np.hypot(*(q - goal))), world.clearance(q))
        way = geodesic_escape(world, q, goal, params, tuning, memory.avoid, track)
        if way is not None:
            memory.chose(esc, 0, "geodesic")
            if float(np.hypot(*(way.points[-1] - goal))) > 1e-9:
                memory.left_at(way.points[-1])
            return WallFollowResult(way.points, way.left, 0)
    return _escape_by_wall(world, q, goal, params, tuning, memory)


def _escape_by_wall(
    world: WorldView,
    q: np.ndarray,
    goal: np.ndarray,
    params: Params,
    tuning: Tuning,
    memory: EscapeState,
) -> WallFollowResult:
    """Wall-following from the stop ``q`` (Fig. 7), remembered in ``memory``."""
    esc = memory.begin(q, float(np.hypot(*(q - goal))), world.clearance(q))

    def follow(offset: float) -> WallFollowResult:
        return follow_wall_known(
            world,
            q,
            goal,
            step=params.step,
            offset=offset,
            leave_below=esc.leave_below,
            tuning=tuning,
            direction=esc.direction,
            avoid=memory.avoid,
        )

    wf = follow_escape(esc, follow)
    memory.chose(esc, wf.direction, "shorter")
    if wf.left and len(wf.points):
        memory.left_at(wf.points[-1])
    return wf


def _lap_reason(
    world: WorldView, seq: _PointSequence, g: np.ndarray, wf: WallFollowResult, params: Params
) -> str:
    """Why a wall-follow that did not leave ended the plan."""
    if seq.left == 0:
        return "max_steps"
    if wf.reason == "wall_lap" and (
        stuck_reason(world, seq.q, g, StepStatus.LOCAL_MINIMUM, params.rho0)
        == "non_reachable_target"
    ):
        # the goal sits inside an obstacle's repulsion yet farther than d_ob
        # from it: eqs. (19)-(20) do not switch that repulsion off
        return "non_reachable_target"
    return wf.reason
