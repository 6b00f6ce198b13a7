"""Wall-following escape from local minima (paper Section 3.3, Figs. 7-8).

In a **known** world the robot, once stuck, follows the boundary of the
blocking obstacle on its *shorter side*: the side with the shorter way round to
where the straight line robot->goal leaves that obstacle. It follows the wall
at a constant clearance (``offset``, by default ``D0``) and leaves as soon as
leaving is *safe* (the straight line towards the goal is free for
``tuning.leave_lookahead``) and *makes progress* (the robot is closer to the
goal than at every earlier stuck point: ``leave_below``, kept by
:class:`~apf_mujoco.planning.escape.EscapeState`). Obstacles closer together
than ``2 * offset`` -- in particular touching ones such as a U made of three
boxes -- are one wall here, because the wall is a boundary ring of the free
space shrunk by ``offset``.

A full lap without a leave point (reason ``wall_lap``) means the goal cannot be
reached by going round this obstacle: the caller reports failure.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
import shapely
from numba import njit
from shapely.geometry import LineString, MultiPolygon, Point

from apf_mujoco.planning.geometry import BOUNDARY_TOL, nearest_feature, segment_clearance
from apf_mujoco.planning.perception import Scan, visible_sides
from apf_mujoco.planning.scenario import Tuning
from apf_mujoco.planning.world import WorldView, merge_for


@dataclass(frozen=True)
class WallFollowResult:
    """Points walked along the wall (first is on the wall), and whether the robot left it."""

    points: np.ndarray
    left: bool
    direction: int  # +1 / -1 along the ring, 0 when no wall was found
    reason: str = ""


def _rings(free) -> list[LineString]:
    parts = free.geoms if isinstance(free, MultiPolygon) else [free]
    rings: list[LineString] = []
    for part in parts:
        if part.is_empty:
            continue
        rings.append(LineString(part.exterior.coords))
        rings.extend(LineString(r.coords) for r in part.interiors)
    return rings


def _points_along(ring: LineString, s: np.ndarray) -> np.ndarray:
    """Points at arc lengths ``s`` along ``ring`` (vectorised linear interpolation)."""
    xy = np.asarray(ring.coords)
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    return np.column_stack([np.interp(s, cum, xy[:, 0]), np.interp(s, cum, xy[:, 1])])


def _exit_arc_position(ring: LineString, q: Sequence[float], goal: Sequence[float]) -> float:
    """Arc position where the line robot->goal leaves this wall (Fig. 7), or the
    wall point nearest the goal when the line does not cross it."""
    inter = ring.intersection(LineString([q, goal]))
    pts = [] if inter.is_empty else list(shapely.get_coordinates(inter))
    if not pts:
        return float(ring.project(Point(goal)))
    g = np.asarray(goal)
    far = min(pts, key=lambda p: float(np.hypot(*(np.asarray(p) - g))))
    return float(ring.project(Point(far)))


def choose_side(
    ring: LineString, q: Sequence[float], goal: Sequence[float], shorter: bool = True
) -> int:
    """+1 or -1: the direction along ``ring`` with the shorter way to the exit
    point (Fig. 7; ``shorter=False``: the longer way, for ablation).

    Ties (a symmetric obstacle dead ahead) go to +1 so the choice is deterministic.
    """
    L = ring.length
    s0 = float(ring.project(Point(q)))
    s_exit = _exit_arc_position(ring, q, goal)
    forward = (s_exit - s0) % L
    backward = L - forward
    side = 1 if forward <= backward + 1e-9 else -1
    return side if shorter else -side


def blocking_ring(
    rings: list[LineString], q: Sequence[float], goal: Sequence[float], reach: float
) -> LineString:
    """The wall that blocks the robot: of the walls within ``reach`` of ``q``, the
    one the line to the goal meets first; the nearest wall when it meets none."""
    pq = Point(q)
    near = [r for r in rings if r.distance(pq) <= reach] or [min(rings, key=pq.distance)]
    if len(near) == 1:
        return near[0]
    line = LineString([q, goal])
    best, best_s = None, math.inf
    for r in near:
        hit = r.intersection(line)
        if hit.is_empty:
            continue
        s_hit = min(float(line.project(Point(c))) for c in shapely.get_coordinates(hit))
        if s_hit < best_s:
            best, best_s = r, s_hit
    return best if best is not None else min(near, key=pq.distance)


def shorter_side(
    world: WorldView,
    q: Sequence[float],
    goal: Sequence[float],
    offset: float,
    step: float,
    tuning: Tuning | None = None,
) -> int:
    """Fig. 7's side of the blocking wall at clearance ``offset`` -- the wall
    :func:`follow_wall_known` would follow from ``q`` -- as a direction for it
    (the longer side with ``shorter_side`` switched off in ``tuning.without``)."""
    merge = merge_for((tuning or Tuning()).rules)
    rings = _rings(world.free_space(offset, merge=merge))
    if not rings:
        return 1
    ring = blocking_ring(rings, q, goal, reach=_ring_reach(offset, step))
    return choose_side(ring, q, goal, (tuning or Tuning()).enabled("shorter_side"))


def _ring_reach(offset: float, step: float) -> float:
    """How far from the robot a wall ring may be to count as the blocking wall."""
    return offset + 2 * step


def follow_wall_known(
    world: WorldView,
    q: Sequence[float],
    goal: Sequence[float],
    *,
    step: float,
    offset: float,
    leave_below: float,
    tuning: Tuning | None = None,
    direction: int = 0,
    avoid: np.ndarray | None = None,
) -> WallFollowResult:
    """Follow the blocking wall from ``q`` until a safe, progressing leave point.

    ``leave_below``: the robot may leave only closer than this to the goal.
    ``direction``: 0 chooses the shorter side; +1/-1 force a side (used to keep
    going the same way after a second stop at the same wall). ``avoid``: earlier
    leave points; the robot never leaves again within ``tuning.avoid_radius`` of
    one (after such a leave the APF fell back into a minimum), which rules out
    cycles between the same stops. A lap without a way out is retried
    ``tuning.narrower_walls`` times at half the clearance: a wall closer in
    reaches into passages narrower than ``2 * offset``.
    """
    tuning = tuning or Tuning()
    for _ in range(tuning.narrower_walls):
        wf = _follow_ring(world, q, goal, step, offset, leave_below, tuning, direction, avoid)
        if wf.left or wf.reason != "wall_lap" or offset < 0.04:
            return wf
        offset /= 2
    return _follow_ring(world, q, goal, step, offset, leave_below, tuning, direction, avoid)


def _ring_walk(
    world: WorldView, ring: LineString, q: Sequence[float], step: float, direction: int
) -> tuple[np.ndarray, bool]:
    """Points every ``step`` once round ``ring`` from the point nearest ``q`` in
    ``direction``, preceded by ``q``; cut after the first segment that enters an
    obstacle. Returns the points and whether the walk is whole."""
    L = ring.length
    s0 = float(ring.project(Point(q)))
    n = max(2, math.ceil(L / step))
    s = (s0 + direction * step * np.arange(0, n + 1)) % L
    pts = _points_along(ring, s)
    # entering the wall from q must itself be safe
    walk = np.vstack([np.asarray(q, dtype=float)[None], pts])
    bad = np.flatnonzero(world.path_clearances(walk) <= 0.0)
    if len(bad) == 0:
        return walk, True
    return walk[: int(bad[0]) + 1], False


def _follow_ring(world, q, goal, step, offset, leave_below, tuning, direction, avoid):
    """One walk along the ring at clearance ``offset`` (see :func:`follow_wall_known`)."""
    rings = _rings(world.free_space(offset, merge=merge_for(tuning.rules)))
    if not rings:
        return WallFollowResult(np.zeros((0, 2)), False, 0, "no_free_space")
    ring = blocking_ring(rings, q, goal, reach=_ring_reach(offset, step))
    if direction == 0:
        direction = choose_side(ring, q, goal, tuning.enabled("shorter_side"))
    walk, whole = _ring_walk(world, ring, q, step, direction)
    if len(walk) < 2:
        return WallFollowResult(np.zeros((0, 2)), False, direction, "blocked")
    g = np.asarray(goal, dtype=float)
    delta = g - walk
    dist = np.hypot(delta[:, 0], delta[:, 1])
    ok = dist < leave_below
    if avoid is not None and len(avoid):
        near = np.hypot(*(walk[:, None, :] - np.asarray(avoid)[None, :, :]).transpose(2, 0, 1))
        ok &= near.min(axis=1) > tuning.avoid_radius
    # Final approach: the goal itself within look-ahead and in plain sight. A goal
    # closer to an obstacle than ``offset`` is never on the wall's ring, and the
    # progress rule alone could then lap the wall for ever.
    lookahead = tuning.leave_lookahead
    final = dist <= lookahead
    candidates = np.flatnonzero(ok | final)
    for i in candidates[candidates >= 1]:
        if final[i] and world.segment_clearance(walk[i], g) >= -BOUNDARY_TOL:
            k = max(1, math.ceil(dist[i] / step))
            approach = walk[i] + delta[i] * (np.arange(1, k + 1) / k)[:, None]
            return WallFollowResult(np.vstack([walk[1 : i + 1], approach]), True, direction)
        if not ok[i]:
            continue
        if dist[i] <= 1e-12:
            return WallFollowResult(walk[1 : i + 1], True, direction)
        end = walk[i] + delta[i] * (min(lookahead, float(dist[i])) / dist[i])
        if world.segment_clearance(walk[i], end) >= tuning.leave_clearance_fraction * offset:
            return WallFollowResult(walk[1 : i + 1], True, direction)
    return WallFollowResult(walk[1:], False, direction, "wall_lap" if whole else "blocked")


# ---------------------------------------------------------------------------
# Sensed worlds: contour following and the four side rules (Section 3.3)
# ---------------------------------------------------------------------------


class ContourEnd(IntEnum):
    """How one contour-following plan (:func:`follow_contour`) ended."""

    #: Ran out of steps (``tuning.contour_max_steps``).
    MAX_STEPS = 0
    #: Left the wall: safe, and closer to the goal than ``leave_below``.
    LEFT = 1
    #: Came back to where it started without a way to leave.
    WALL_LAP = 2
    #: No step along the wall keeps the clearance.
    BLOCKED = 3

    @property
    def reason(self) -> str:
        """The failure reason of a plan ("" when the robot left the wall)."""
        return "" if self is ContourEnd.LEFT else self.name.lower()


# The ends as plain integers: compile-time constants of the kernels below.
_CONTOUR_MAX_STEPS = int(ContourEnd.MAX_STEPS)
_CONTOUR_LEFT = int(ContourEnd.LEFT)
_CONTOUR_LAP = int(ContourEnd.WALL_LAP)
_CONTOUR_BLOCKED = int(ContourEnd.BLOCKED)


@njit(cache=True)
def _nearest(qx, qy, w, feats):
    """``(clearance, nx, ny)`` of the nearest obstacle (``feats``: working memory
    of (n_obstacles, 4)); only the obstacles near ``q`` are looked at."""
    return nearest_feature(qx, qy, w, feats)


@njit(cache=True)
def _contour_step(qx, qy, nx, ny, tx, ty, e, step, keep, w):
    """The next contour point: along the tangent, steered back to the wall
    clearance by ``e``, turned away from the wall while the step would come
    closer than ``keep``. Returns ``(px, py, found)``."""
    for k in range(9):
        a = k * np.pi / 16.0
        ca = np.cos(a)
        sa = np.sin(a)
        vx = ca * (tx - 0.8 * e * nx) + sa * nx
        vy = ca * (ty - 0.8 * e * ny) + sa * ny
        vn = np.sqrt(vx * vx + vy * vy)
        px = qx + step * vx / vn
        py = qy + step * vy / vn
        if segment_clearance(qx, qy, px, py, w) > keep:
            return px, py, True
    return qx, qy, False


@njit(cache=True)
def _may_leave(qx, qy, gx, gy, leave_below, lookahead, keep, avoid, avoid_radius, w):
    """Closer to the goal than ``leave_below``, away from every earlier leave
    point, and the line towards the goal free for ``lookahead`` at ``keep``."""
    dgx = gx - qx
    dgy = gy - qy
    dist = np.sqrt(dgx * dgx + dgy * dgy)
    if dist >= leave_below:
        return False
    for i in range(avoid.shape[0]):
        if np.hypot(qx - avoid[i, 0], qy - avoid[i, 1]) <= avoid_radius:
            return False
    if dist <= 1e-12:
        return True
    look = min(lookahead, dist)
    ex = qx + dgx * look / dist
    ey = qy + dgy * look / dist
    return segment_clearance(qx, qy, ex, ey, w) >= keep


@njit(cache=True)
def follow_contour(qx, qy, gx, gy, direction, offset, leave_below, step, w, knobs, avoid, out):
    """Follow the nearest obstacle's outline at clearance ``offset`` (compiled).

    ``direction`` +1 moves along ``rot90(n)``, where ``n`` points from the
    nearest wall point to the robot (the wall on the robot's left); -1 the
    other way. A proportional term steers the clearance back to ``offset``.
    ``knobs`` = :func:`contour_knobs`; ``avoid`` (k, 2) earlier leave points.
    Writes points into ``out`` (``out[0] = q``) and returns ``(n, end)``, the
    end a :class:`ContourEnd`.
    """
    lookahead = knobs[0]
    leave_keep = knobs[1] * offset
    step_keep = knobs[2] * offset
    lap_travel = knobs[3] * step
    lap_radius = knobs[4] * step
    avoid_radius = knobs[5]
    feats = np.empty((w.n_obstacles, 4))
    out[0, 0] = qx
    out[0, 1] = qy
    sx, sy = qx, qy
    travelled = 0.0
    for n in range(1, out.shape[0]):
        c, nx, ny = _nearest(qx, qy, w, feats)
        e = min(1.0, max(-1.0, (c - offset) / offset))
        qx, qy, found = _contour_step(
            qx, qy, nx, ny, -ny * direction, nx * direction, e, step, step_keep, w
        )
        if not found:
            return n, _CONTOUR_BLOCKED
        out[n, 0] = qx
        out[n, 1] = qy
        travelled += step
        if _may_leave(qx, qy, gx, gy, leave_below, lookahead, leave_keep, avoid, avoid_radius, w):
            return n + 1, _CONTOUR_LEFT
        if travelled > lap_travel and np.hypot(qx - sx, qy - sy) < lap_radius:
            return n + 1, _CONTOUR_LAP
    return out.shape[0], _CONTOUR_MAX_STEPS


def contour_knobs(tuning: Tuning) -> np.ndarray:
    """The tuning of :func:`follow_contour` in the order it reads it."""
    return np.array(
        [
            tuning.leave_lookahead,
            tuning.leave_clearance_fraction,
            tuning.contour_clearance_fraction,
            tuning.lap_min_steps,
            tuning.lap_radius_steps,
            tuning.avoid_radius,
        ],
        dtype=np.float64,
    )


def follow_wall_sensed(
    world: WorldView,
    q: Sequence[float],
    goal: Sequence[float],
    *,
    direction: int,
    step: float,
    offset: float,
    leave_below: float,
    tuning: Tuning | None = None,
    avoid: np.ndarray | None = None,
) -> WallFollowResult:
    """Contour-follow the nearest sensed (or known) obstacle in ``direction``,
    for at most ``tuning.contour_max_steps`` steps."""
    tuning = tuning or Tuning()
    out = np.empty((tuning.contour_max_steps + 1, 2))
    n, status = follow_contour(
        float(q[0]),
        float(q[1]),
        float(goal[0]),
        float(goal[1]),
        int(direction),
        offset,
        leave_below,
        step,
        world.kernel,
        contour_knobs(tuning),
        np.zeros((0, 2)) if avoid is None else np.ascontiguousarray(avoid, dtype=np.float64),
        out,
    )
    end = ContourEnd(status)
    return WallFollowResult(out[1:n].copy(), end is ContourEnd.LEFT, direction, end.reason)


def wall_tangent(world: WorldView, q: Sequence[float], direction: int = 1) -> np.ndarray:
    """Unit direction of contour following at ``q`` for ``direction``."""
    feats = np.empty((world.kernel.n_obstacles, 4))
    _, nx, ny = _nearest(float(q[0]), float(q[1]), world.kernel, feats)
    return np.array([-ny * direction, nx * direction])


@dataclass(frozen=True)
class SideChoice:
    """Which way to follow the wall, and the rule of Section 3.3 that decided it."""

    direction: int
    rule: str  # "a", "b", "c" or "d"


def choose_side_sensed(
    world: WorldView,
    scan: Scan,
    q: Sequence[float],
    goal: Sequence[float],
    tendency: np.ndarray,
    rng: np.random.Generator,
    tuning: Tuning | None = None,
) -> SideChoice:
    """The improved wall-following rules for partially known / unknown worlds.

    (a) one side of the blocking obstacle is in sensing range: go to that side;
    (b) both sides are: go to the closer one (nearer to the robot);
    (c) neither: keep the moving tendency of the last five steps;
    (d) neither, and the tendency is perpendicular to the obstacle (within
        ``tuning.perpendicular_deg`` of its normal) or zero (the robot has not
        moved yet): pick a side at random (``rng``).

    ``tendency`` is the robot's moving tendency
    (:class:`~apf_mujoco.planning.tendency.MovingTendency`). Switching off
    ``visible_sides`` skips (a)-(b), ``moving_tendency`` skips (c).
    """
    tuning = tuning or Tuning()
    qv = np.asarray(q, dtype=float)
    t_plus = wall_tangent(world, qv, +1)
    heading_to_goal = np.asarray(goal, dtype=float) - qv
    sides = visible_sides(scan, heading_to_goal) if tuning.enabled("visible_sides") else None
    if sides is not None:
        vis = [s for s in sides if s.visible]
        if len(vis) == 1:
            h, rule = vis[0].point - qv, "a"
        elif len(vis) == 2:
            d = [float(np.hypot(*(s.point - qv))) for s in vis]
            h, rule = (vis[0] if d[0] <= d[1] else vis[1]).point - qv, "b"
        else:
            h, rule = None, ""
        if h is not None:
            return SideChoice(1 if float(t_plus @ h) >= 0 else -1, rule)
    tend = np.asarray(tendency, dtype=float)
    norm = float(np.hypot(*tend))
    perpendicular = math.sin(math.radians(tuning.perpendicular_deg))
    along = abs(float(t_plus @ tend)) / norm if norm > 1e-9 else 0.0
    if tuning.enabled("moving_tendency") and along > perpendicular:
        return SideChoice(1 if float(t_plus @ tend) > 0 else -1, "c")
    return SideChoice(1 if rng.random() < 0.5 else -1, "d")


__all__ = [
    "ContourEnd",
    "SideChoice",
    "WallFollowResult",
    "choose_side",
    "choose_side_sensed",
    "follow_contour",
    "follow_wall_known",
    "follow_wall_sensed",
    "shorter_side",
]
