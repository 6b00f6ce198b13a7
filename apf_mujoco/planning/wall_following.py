"""Wall-following escape from local minima (paper Section 3.3, Figs. 7-8).

In a **known** world the robot, once stuck, follows the boundary of the
blocking obstacle on its *shorter side* (Fig. 7). What "shorter" measures
depends on the rule set (:attr:`Tuning.rules <apf_mujoco.planning.scenario.Tuning.rules>`,
:func:`choose_side`):

* ``"paper"`` -- the paper's definition (Section 3.3: "the robot compares the
  distance from the robot location to the two sides of obstacles. If b < a ...";
  Fig. 12(a): "the distance from the robot to the right side as shorter than the
  left side"). The two sides of the wall as seen along robot->goal are its
  extreme points across that line, farthest to the left and to the right
  (:func:`obstacle_sides`; the world's border is no obstacle, and a side that
  reaches it is no way round); ``a`` and ``b`` are the straight-line distances
  from the robot to them, and the robot follows the wall towards the nearer
  one (:func:`nearer_side_direction`).
* ``"ours"`` (the default) -- our own measure, not the paper's: the side with
  the shorter way *along the wall* round to where the straight line
  robot->goal leaves it (:func:`exit_arc_direction`). With these rules the
  one-shot planners escape on a known map along the geodesic
  (:mod:`apf_mujoco.planning.geodesic`) and follow a wall only where its grid
  does not connect the stop to the goal (or with ``geodesic_escape`` switched
  off); the replanner in known worlds follows walls on this side.

The two agree on a wall the line robot->goal crosses square to it (Fig. 7(a)),
and differ where the nearer side is not the one with the shorter way round to
the exit point: a wall whose near end carries an arm reaching back over the
robot, a diamond passed diagonally (``docs/method_notes.md`` §3.1 has the
measured difference). Either way the robot follows the wall at a constant
clearance (``offset``, by default ``D0``) and leaves as soon as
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

from apf_mujoco.planning.geometry import (
    BOUNDARY_TOL,
    nearest_feature,
    segment_clearance,
    segment_clearance_below,
)
from apf_mujoco.planning.perception import Scan, visible_sides
from apf_mujoco.planning.scenario import RULE_SETS, Tuning
from apf_mujoco.planning.world import SIGN_CAP, WorldView, merge_for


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
    """Arc position where the line robot->goal leaves this wall, or the wall
    point nearest the goal when the line does not cross it (the rules ``"ours"``,
    :func:`exit_arc_direction`)."""
    inter = ring.intersection(LineString([q, goal]))
    pts = [] if inter.is_empty else list(shapely.get_coordinates(inter))
    if not pts:
        return float(ring.project(Point(goal)))
    g = np.asarray(goal)
    far = min(pts, key=lambda p: float(np.hypot(*(np.asarray(p) - g))))
    return float(ring.project(Point(far)))


def exit_arc_direction(ring: LineString, q: Sequence[float], goal: Sequence[float]) -> int:
    """+1 or -1: the direction along ``ring`` with the shorter way round the wall
    to the exit point, where the line robot->goal leaves it (the wall point
    nearest the goal when the line does not cross it).

    This is **ours** (the rules ``"ours"``), not the paper's definition of the
    shorter side (that is :func:`nearer_side_direction`): it measures the way
    along the wall, where the paper compares the robot's distances to the
    obstacle's two sides. Ties (a symmetric obstacle dead ahead) go to +1 so the
    choice is deterministic.
    """
    L = ring.length
    s0 = float(ring.project(Point(q)))
    s_exit = _exit_arc_position(ring, q, goal)
    forward = (s_exit - s0) % L
    backward = L - forward
    return 1 if forward <= backward + 1e-9 else -1


#: Metres: offsets across the line robot->goal, and distances, closer than this tie.
SIDE_TOL = 1e-9

#: Metres: a ring vertex this close to a line of the world's border lies on it.
BORDER_TOL = 1e-7


@dataclass(frozen=True)
class ObstacleSides:
    """The two sides of the obstacle a wall ring bounds, as seen from the robot
    along robot->goal (:func:`obstacle_sides`): its extreme points across that line.

    ``left`` / ``right``: the points farthest to the left / right of the
    directed line robot->goal (largest / smallest signed perpendicular offset,
    left positive); ``s_left`` / ``s_right``: their arc positions on the ring.
    ``left_closed`` / ``right_closed``: that side reaches the world's border, so
    there is no way round the obstacle on it. ``span``: ``None`` when the
    obstacle is the whole ring (a hole of the free space), else the arc
    ``(start, length)`` of the ring that bounds it, in the ring's direction
    (the rest of the ring runs along the world's border).
    """

    left: np.ndarray
    right: np.ndarray
    s_left: float
    s_right: float
    left_closed: bool = False
    right_closed: bool = False
    span: tuple[float, float] | None = None


def border_box(world: WorldView, offset: float) -> tuple[float, float, float, float] | None:
    """Where the world's border runs in the free space shrunk by ``offset``
    (:meth:`WorldView.free_space`): ``(xmin, ymin, xmax, ymax)``, or ``None``
    for a world without a border."""
    if not world.border:
        return None
    g = world.robot_radius + round(float(offset), 9)
    W, H = world.size
    return (g, g, W - g, H - g)


def _border_segments(xy: np.ndarray, border) -> np.ndarray:
    """Per segment of the polyline ``xy``: whether it runs along a line of ``border``."""
    x0, y0, x1, y1 = border
    code = (
        (np.abs(xy[:, 0] - x0) <= BORDER_TOL) * 1
        | (np.abs(xy[:, 1] - y0) <= BORDER_TOL) * 2
        | (np.abs(xy[:, 0] - x1) <= BORDER_TOL) * 4
        | (np.abs(xy[:, 1] - y1) <= BORDER_TOL) * 8
    )
    return (code[:-1] & code[1:]) != 0


def _obstacle_segments(ring: LineString, xy: np.ndarray, cum: np.ndarray, q, border):
    """The segments of ``ring`` (indices, in its order) that bound the obstacle
    at ``q``, and their arc ``(start, length)`` -- ``None`` for the whole ring:
    the stretch off the world's border that ``q`` is at (:func:`obstacle_sides`)."""
    n_seg = len(xy) - 1
    every = np.arange(n_seg)
    if border is None:
        return every, None
    on_border = _border_segments(xy, border)
    s0 = float(ring.project(Point(q)))
    k0 = int(np.clip(np.searchsorted(cum, s0, side="right") - 1, 0, n_seg - 1))
    if not on_border.any() or on_border[k0]:
        return every, None
    ahead = int(np.flatnonzero(np.roll(on_border, -k0))[0])  # the next border segment on
    behind = int(np.flatnonzero(np.roll(on_border[::-1], k0 + 1))[0])  # and back
    ks = (k0 - behind + 1 + np.arange(behind - 1 + ahead)) % n_seg
    return ks, (float(cum[ks[0]]), float(np.sum(cum[ks + 1] - cum[ks])))


def obstacle_sides(
    ring: LineString,
    q: Sequence[float],
    goal: Sequence[float],
    border: tuple[float, float, float, float] | None = None,
) -> ObstacleSides | None:
    """The two sides of the obstacle ``ring`` bounds, as seen from ``q`` looking
    at ``goal`` (Fig. 7), or ``None`` when there are none: ``goal`` at ``q`` (no
    direction), or every point of the obstacle on the line (no width).

    A side is an extreme of the obstacle across the line robot->goal: its points
    of the largest signed offset (left of the line) and of the smallest (right).
    When the line crosses the obstacle these are its farthest points to the left
    and to the right of the line; an obstacle wholly on one side of the line
    still has two sides, its point nearest the line and its point farthest from
    it. An extreme may be a whole face parallel to the line (vertices within
    :data:`SIDE_TOL` of the extreme offset, and the segments between them): the
    side is then its point nearest the robot.

    The world's border (``border``, :func:`border_box`) is no obstacle. A ring
    that runs partly along it (obstacles touching the border merge with it into
    the free space's outer ring) bounds, near the robot, the stretch of it off
    the border that the robot is at: the sides are taken on that stretch, and a
    side at one of its ends, where the stretch meets the border, is *closed*.
    A robot at the border itself sees the whole ring.
    """
    xy = np.asarray(ring.coords, dtype=float)
    qv = np.asarray(q, dtype=float)
    d = np.asarray(goal, dtype=float) - qv
    n = float(np.hypot(d[0], d[1]))
    if n <= SIDE_TOL or len(xy) < 2:
        return None
    u = d / n
    seg = np.diff(xy, axis=0)
    seg_len = np.hypot(seg[:, 0], seg[:, 1])
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    L = float(cum[-1])
    if L <= SIDE_TOL:
        return None
    ks, span = _obstacle_segments(ring, xy, cum, q, border)
    # the stretch as a polyline: the start of each segment, then the end of the last
    pts = np.vstack([xy[ks], xy[ks[-1] + 1][None]])
    arc = np.concatenate([cum[ks], [cum[ks[-1]] + seg_len[ks[-1]]]]) % L
    if span is None:
        pts, arc = pts[:-1], arc[:-1]  # a whole ring: its last point is its first
        ends = np.zeros(len(pts), dtype=bool)
    else:
        ends = np.zeros(len(pts), dtype=bool)
        ends[[0, -1]] = True
    offset = u[0] * (pts[:, 1] - qv[1]) - u[1] * (pts[:, 0] - qv[0])  # > 0: left of the line
    if float(offset.max() - offset.min()) <= SIDE_TOL:
        return None
    n_pts = len(pts)
    # segments between consecutive points (a whole ring closes back to its first)
    nxt = (np.arange(n_pts) + 1) % n_pts if span is None else np.arange(1, n_pts)
    cur = np.arange(len(nxt))
    sv = pts[nxt] - pts[cur]
    sl = np.hypot(sv[:, 0], sv[:, 1])

    def extreme(tied: np.ndarray) -> tuple[np.ndarray, float, bool]:
        """The point of the tied points and segments nearest ``q``, its arc
        position, and whether the tied set reaches an end of the stretch."""
        iv = np.flatnonzero(tied)
        cand, where = [pts[iv]], [arc[iv]]
        kk = np.flatnonzero(tied[cur] & tied[nxt] & (sl > 0.0))
        if len(kk):
            t = np.clip(np.einsum("ij,ij->i", qv - pts[cur[kk]], sv[kk]) / sl[kk] ** 2, 0.0, 1.0)
            cand.append(pts[cur[kk]] + t[:, None] * sv[kk])
            where.append((arc[cur[kk]] + t * sl[kk]) % L)
        p, w = np.vstack(cand), np.concatenate(where)
        i = int(np.argmin(np.hypot(p[:, 0] - qv[0], p[:, 1] - qv[1])))
        return p[i], float(w[i]), bool(ends[iv].any())

    left, s_left, left_closed = extreme(offset >= offset.max() - SIDE_TOL)
    right, s_right, right_closed = extreme(offset <= offset.min() + SIDE_TOL)
    return ObstacleSides(left, right, s_left, s_right, left_closed, right_closed, span)


def nearer_side_direction(
    ring: LineString,
    q: Sequence[float],
    goal: Sequence[float],
    border: tuple[float, float, float, float] | None = None,
) -> int:
    """+1 or -1: the paper's shorter side (Section 3.3, Fig. 7; the rules ``"paper"``).

    "The robot compares the distance from the robot location to the two sides
    of obstacles. If b < a, then the robot moves along A-B-C-D": ``a`` and ``b``
    are the straight-line distances from ``q`` to the two sides of
    :func:`obstacle_sides`, and the robot follows the wall towards the nearer
    side -- the direction along ``ring`` that reaches that side before the other
    one (along the obstacle's stretch of a ring that runs partly along the
    border). A side closed by the border is no way round: the robot goes to the
    other side (both closed: the nearer, as when both are open).

    Deterministic in every case: equal distances (within :data:`SIDE_TOL`), a
    goal at ``q`` and an obstacle of no width go to +1; a robot whose own place
    on the ring is the nearer side passes it, the way that leaves the other side
    last.
    """
    sides = obstacle_sides(ring, q, goal, border)
    if sides is None:
        return 1
    qv = np.asarray(q, dtype=float)
    a = float(np.hypot(*(sides.left - qv)))
    b = float(np.hypot(*(sides.right - qv)))
    if sides.left_closed != sides.right_closed:
        go_left = sides.right_closed
    elif abs(a - b) <= SIDE_TOL:
        return 1
    else:
        go_left = a < b
    s_near, s_far = (sides.s_left, sides.s_right) if go_left else (sides.s_right, sides.s_left)
    L = ring.length
    s0 = float(ring.project(Point(q)))
    near, far = (s_near - s0) % L, (s_far - s0) % L  # the way to each in direction +1
    if min(near, L - near) <= SIDE_TOL:
        # the robot is at the nearer side: pass it, the way away from the other side
        if sides.span is None:
            return 1 if far >= L - far else -1
        return 1 if (s_far - sides.span[0]) % L < (s0 - sides.span[0]) % L else -1
    if sides.span is None:
        return 1 if near <= far else -1
    start = sides.span[0]
    return 1 if (s_near - start) % L >= (s0 - start) % L else -1


def choose_side(
    ring: LineString,
    q: Sequence[float],
    goal: Sequence[float],
    shorter: bool = True,
    rules: str = "ours",
    border: tuple[float, float, float, float] | None = None,
) -> int:
    """+1 or -1: the direction along ``ring`` to the wall's shorter side (Fig. 7),
    as the rule set ``rules`` measures it (``shorter=False``: the longer side,
    for ablation, the mechanism ``shorter_side``).

    ``"paper"``: towards the side nearer the robot (:func:`nearer_side_direction`,
    the paper's definition; ``border``: where the world's border runs at the
    ring's clearance, :func:`border_box`); ``"ours"``: the shorter way along the
    wall to where the line robot->goal leaves it (:func:`exit_arc_direction`,
    ours; it ignores ``border``).
    """
    if rules == "paper":
        side = nearer_side_direction(ring, q, goal, border)
    elif rules == "ours":
        side = exit_arc_direction(ring, q, goal)
    else:
        raise ValueError(f"rules must be one of {', '.join(RULE_SETS)}, got {rules!r}")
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
    :func:`follow_wall_known` would follow from ``q`` -- as a direction for it,
    measured as ``tuning.rules`` measures it (:func:`choose_side`; the longer
    side with ``shorter_side`` switched off in ``tuning.without``)."""
    tuning = tuning or Tuning()
    rings = _rings(world.free_space(offset, merge=merge_for(tuning.rules)))
    if not rings:
        return 1
    ring = blocking_ring(rings, q, goal, reach=_ring_reach(offset, step))
    border = border_box(world, offset)
    return choose_side(ring, q, goal, tuning.enabled("shorter_side"), tuning.rules, border)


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
    bad = np.flatnonzero(world.path_clearances(walk, cap=SIGN_CAP) <= 0.0)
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
        on = tuning.enabled("shorter_side")
        direction = choose_side(ring, q, goal, on, tuning.rules, border_box(world, offset))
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
    return segment_clearance_below(qx, qy, ex, ey, w, keep) >= keep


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
    "BORDER_TOL",
    "SIDE_TOL",
    "ContourEnd",
    "ObstacleSides",
    "SideChoice",
    "WallFollowResult",
    "border_box",
    "choose_side",
    "choose_side_sensed",
    "exit_arc_direction",
    "follow_contour",
    "follow_wall_known",
    "follow_wall_sensed",
    "nearer_side_direction",
    "obstacle_sides",
    "shorter_side",
]
