"""APF stepping: the point sequence of the (traditional or improved) APF.

``q_{i+1} = q_i + step * F(q_i) / |F(q_i)|`` (paper Section 2, eq. (12)),
stopped when the goal is within one step, when the robot is stuck
(:mod:`apf_mujoco.planning.local_minimum`) or when the step budget is spent. A step
that would end inside or cross a C-space obstacle is never taken: the loop
stops with ``BLOCKED`` instead, which the improved planner treats like a local
minimum and escapes by wall-following (:mod:`apf_mujoco.planning.wall_following`).

The loop is compiled (numba); one call runs until an event, so a whole plan
costs a handful of Python calls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from apf_mujoco.planning.forces import net_force
from apf_mujoco.planning.geometry import obstacle_features, segment_clearance
from apf_mujoco.planning.local_minimum import (
    BLOCKED,
    LOCAL_MINIMUM,
    MAX_STEPS,
    NO_PROGRESS,
    OSCILLATION,
    REACHED,
    STATUS_NAMES,
    StuckCriteria,
    is_local_minimum,
    is_oscillating,
    lacks_progress,
)
from apf_mujoco.planning.scenario import Params
from apf_mujoco.planning.wall_following import follow_wall_known
from apf_mujoco.planning.world import WorldView


@njit(cache=True)
def goal_clearances(gx, gy, boxes, circles, points, groups, n_groups, bounds):
    """C-space clearance of the goal from every obstacle (for eqs. (19)-(20))."""
    n = boxes.shape[0] + circles.shape[0] + 4 + n_groups
    feats = np.empty((n, 4))
    obstacle_features(gx, gy, boxes, circles, points, groups, n_groups, bounds, feats)
    return feats[:, 0].copy()


@njit(cache=True)
def apf_steps(
    qx,
    qy,
    gx,
    gy,
    boxes,
    circles,
    points,
    groups,
    n_groups,
    bounds,
    params,
    criteria,
    improved,
    out,
):
    """Step the APF from ``q`` towards ``g``, writing points into ``out``.

    ``params`` = ``[k, d, eta, rho0, d_ob, d_gr, D0, step]`` (Table 1),
    ``criteria`` = :meth:`StuckCriteria.as_array`. ``out[0]`` is ``q``; at most
    ``len(out) - 1`` steps are taken. Returns ``(n_points, status, |F|)`` with a
    status of :mod:`apf_mujoco.planning.local_minimum` (``MAX_STEPS`` when ``out`` filled up).
    """
    k = params[0]
    d = params[1]
    eta = params[2]
    rho0 = params[3]
    d_ob = params[4]
    d_gr = params[5]
    step = params[7]
    eps = criteria[0]
    n_obs = boxes.shape[0] + circles.shape[0] + 4 + n_groups
    feats = np.empty((n_obs, 4))
    gclear = goal_clearances(gx, gy, boxes, circles, points, groups, n_groups, bounds)
    sides = np.zeros(n_obs, dtype=np.int64)
    best = np.empty(out.shape[0])
    cap = out.shape[0]
    out[0, 0] = qx
    out[0, 1] = qy
    dist0 = math.sqrt((qx - gx) ** 2 + (qy - gy) ** 2)
    best[0] = dist0
    n = 1
    fnorm = 0.0
    while True:
        dist_g = math.sqrt((qx - gx) ** 2 + (qy - gy) ** 2)
        if dist_g <= step and (
            segment_clearance(qx, qy, gx, gy, boxes, circles, points, bounds) >= 0.0
        ):
            if n >= cap:
                return n, MAX_STEPS, fnorm
            if dist_g > 1e-9:
                out[n, 0] = gx
                out[n, 1] = gy
                n += 1
            else:  # already there up to round-off: snap, do not repeat the point
                out[n - 1, 0] = gx
                out[n - 1, 1] = gy
            return n, REACHED, fnorm
        if n >= cap:
            return n, MAX_STEPS, fnorm
        obstacle_features(qx, qy, boxes, circles, points, groups, n_groups, bounds, feats)
        fx, fy = net_force(
            qx, qy, gx, gy, feats, gclear, sides, k, d, eta, rho0, d_ob, d_gr, improved
        )
        fnorm = math.sqrt(fx * fx + fy * fy)
        if is_local_minimum(fx, fy, eps):
            return n, LOCAL_MINIMUM, fnorm
        nx = qx + step * fx / fnorm
        ny = qy + step * fy / fnorm
        # Hard guarantee: never end inside or cross a C-space obstacle.
        here = feats[0, 0]
        for i in range(1, n_obs):
            here = min(here, feats[i, 0])
        if here <= step * 1.000001 and (
            segment_clearance(qx, qy, nx, ny, boxes, circles, points, bounds) <= 0.0
        ):
            return n, BLOCKED, fnorm
        qx = nx
        qy = ny
        out[n, 0] = qx
        out[n, 1] = qy
        best[n] = min(best[n - 1], math.sqrt((qx - gx) ** 2 + (qy - gy) ** 2))
        n += 1
        if is_oscillating(out, n, criteria[1], criteria[2], step):
            return n, OSCILLATION, fnorm
        if lacks_progress(best, n, criteria[3], criteria[4]):
            return n, NO_PROGRESS, fnorm


# ---------------------------------------------------------------------------
# Python driver: APF stepping with the wall-following escape
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class ApfOutcome:
    """The APF point sequence and how it ended."""

    points: np.ndarray
    success: bool
    reason: str  # "" on success
    wall_follows: int
    steps: int


def params_array(params: Params) -> np.ndarray:
    """Table 1 parameters in the order :func:`apf_steps` expects."""
    return np.array(
        [
            params.k,
            params.d,
            params.eta,
            params.rho0,
            params.d_ob,
            params.d_gr,
            params.D0,
            params.step,
        ],
        dtype=np.float64,
    )


def default_step_budget(world: WorldView, step: float) -> int:
    """A generous but bounded number of steps: 25 world perimeters."""
    return int(25 * 2 * (world.size[0] + world.size[1]) / step)


def _stuck_reason(world: WorldView, q: np.ndarray, goal: np.ndarray, status: int, rho0: float):
    """Name a traditional-APF failure the way the paper does (Fig. 1)."""
    if status in (LOCAL_MINIMUM, OSCILLATION, NO_PROGRESS, BLOCKED):
        goal_clear = world.clearance(goal)
        if goal_clear < rho0 and float(np.hypot(*(q - goal))) <= 2.0 * rho0 + goal_clear:
            return "non_reachable_target"
    return STATUS_NAMES[status]


def apf_point_sequence(
    world: WorldView,
    start: tuple[float, float] | np.ndarray,
    goal: tuple[float, float] | np.ndarray,
    params: Params,
    *,
    improved: bool = True,
    escape: bool = True,
    criteria: StuckCriteria | None = None,
    max_steps: int | None = None,
) -> ApfOutcome:
    """The APF point sequence from ``start`` to ``goal``.

    ``improved=False, escape=False`` is the traditional APF (Khatib), which
    stops at the first local minimum or oscillation. ``improved=True`` uses the
    improved fields; with ``escape=True`` every stop is escaped by
    wall-following (Fig. 7) until the goal is reached, the robot laps a wall
    without a leave point, or the step budget is spent.
    """
    criteria = criteria or StuckCriteria()
    crit = criteria.as_array()
    prm = params_array(params)
    step = params.step
    budget = max_steps if max_steps is not None else default_step_budget(world, step)
    q = np.asarray(start, dtype=np.float64).copy()
    g = np.asarray(goal, dtype=np.float64)
    boxes, circles, points, bounds = world.arrays
    chunks = [q[None]]
    used = 0
    best_stuck = math.inf
    wall_follows = 0
    stops: list[np.ndarray] = []
    leave_points: list[np.ndarray] = []
    last_direction = 0
    while True:
        out = np.empty((max(budget - used, 0) + 1, 2))
        n, status, _ = apf_steps(
            q[0],
            q[1],
            g[0],
            g[1],
            boxes,
            circles,
            points,
            world.groups,
            world.n_groups,
            bounds,
            prm,
            crit,
            improved,
            out,
        )
        chunks.append(out[1:n])
        used += n - 1
        q = out[n - 1].copy()
        if status == REACHED:
            return ApfOutcome(np.vstack(chunks), True, "", wall_follows, used)
        if status == MAX_STEPS or used >= budget:
            return ApfOutcome(np.vstack(chunks), False, "max_steps", wall_follows, used)
        if not escape:
            reason = _stuck_reason(world, q, g, status, params.rho0)
            return ApfOutcome(np.vstack(chunks), False, reason, wall_follows, used)
        dist = float(np.hypot(*(q - g)))
        best_stuck = min(best_stuck, dist)
        clear_here = world.clearance(q)
        offset = params.D0 if clear_here >= params.D0 else max(0.9 * clear_here, 0.02)
        # Back at an earlier stop: keep circulating the same way (Bug-like), and
        # never leave where an earlier leave led back into a minimum.
        again = any(float(np.hypot(*(q - s))) <= 3 * step for s in stops)
        wf = follow_wall_known(
            world,
            q,
            g,
            step=step,
            offset=offset,
            leave_distance=best_stuck - step,
            direction=last_direction if again else 0,
            avoid=np.asarray(leave_points).reshape(-1, 2),
        )
        stops.append(q.copy())
        last_direction = wf.direction
        if wf.left and len(wf.points):
            leave_points.append(wf.points[-1].copy())
        wall_follows += 1
        if len(wf.points) == 0 and not wf.left:
            return ApfOutcome(np.vstack(chunks), False, wf.reason or "blocked", wall_follows, used)
        take = wf.points[: max(budget - used, 0)]
        chunks.append(take)
        used += len(take)
        q = take[-1].copy() if len(take) else q
        if wf.left and float(np.hypot(*(q - g))) <= 1e-9:  # final approach reached it
            return ApfOutcome(np.vstack(chunks), True, "", wall_follows, used)
        if not wf.left:
            reason = wf.reason if used < budget else "max_steps"
            if reason == "wall_lap" and _stuck_reason(world, q, g, LOCAL_MINIMUM, params.rho0) == (
                "non_reachable_target"
            ):
                # the goal sits inside an obstacle's repulsion yet farther than d_ob
                # from it: eqs. (19)-(20) do not switch that repulsion off
                reason = "non_reachable_target"
            return ApfOutcome(np.vstack(chunks), False, reason, wall_follows, used)
        if used >= budget:
            return ApfOutcome(np.vstack(chunks), False, "max_steps", wall_follows, used)
