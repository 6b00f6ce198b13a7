"""Distance and clearance queries against the planner's view of the world.

The robot is a disc of radius ``r``; we plan for its centre in configuration
space (C-space), where every obstacle is grown by ``r``. All distances returned
here are **C-space clearances**: the workspace distance from the robot centre
to the obstacle minus ``r`` (negative inside an obstacle). Paper quantities
``rho`` (eq. (6)), ``rho0``, ``d_ob`` and ``D0`` are measured this way, so a
clearance of ``D0`` means the robot's rim keeps ``D0`` from the obstacle.

The world view is packed into one :class:`KernelWorld` (a named tuple of flat
arrays and scalars) so that the per-step hot path (closest obstacle point for
every obstacle, eqs. (6)-(10)) runs as compiled loops (numba) without Python
overhead:

``boxes``   (nb, 6) ``[cx, cy, hx, hy, cos(yaw), sin(yaw)]`` (half sizes)
``circles`` (nc, 3) ``[cx, cy, R]``
``points``  (np, 2) sensed obstacle points (rangefinder hits), with
``groups``  (np,) an obstacle id per point (hits of one contiguous run of rays)
``width``, ``height``, ``border``  the world rectangle, and whether its border
            is a wall the planner knows
``radius``  the robot radius (obstacles are grown by it: C-space)

Obstacle indices used throughout the planner: boxes ``0..nb-1``, circles
``nb..nb+nc-1``, the four border walls (west, east, south, north) next, then
one per point group; ``n_obstacles`` of them in all.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

# Feature kinds of the closest point (used by the tangential repulsion, Figs. 5-6).
FACE = 0
VERTEX = 1  # closest point is a polygon corner
ROUND = 2  # circle, or a sensed point at an end of what was seen of its obstacle

#: A sensed point with more of its obstacle's outline within this distance (m) on
#: both sides is on a face; otherwise it is an end of the outline (a corner).
SENSED_FACE_SPAN = 0.4


#: A C-space clearance within this (m) of 0 is on the boundary: round-off of a
#: start or goal placed exactly ``robot.radius`` from an obstacle or the border,
#: which SCENARIO.md allows.
BOUNDARY_TOL = 1e-9


@njit(cache=True, inline="always")
def _box_feature(qx, qy, b):
    """Workspace distance, outward unit normal and feature kind for one box."""
    dx0 = qx - b[0]
    dy0 = qy - b[1]
    c = b[4]
    s = b[5]
    lx = c * dx0 + s * dy0
    ly = -s * dx0 + c * dy0
    sx = 1.0 if lx >= 0.0 else -1.0
    sy = 1.0 if ly >= 0.0 else -1.0
    ex = abs(lx) - b[2]
    ey = abs(ly) - b[3]
    if ex > 0.0 and ey > 0.0:
        dist = math.sqrt(ex * ex + ey * ey)
        nlx = sx * ex / dist
        nly = sy * ey / dist
        kind = VERTEX
    elif ex >= ey:
        dist = ex
        nlx = sx
        nly = 0.0
        kind = FACE
    else:
        dist = ey
        nlx = 0.0
        nly = sy
        kind = FACE
    return dist, c * nlx - s * nly, s * nlx + c * nly, kind


@njit(cache=True, inline="always")
def _circle_feature(qx, qy, cx, cy, R):
    dx = qx - cx
    dy = qy - cy
    h = math.sqrt(dx * dx + dy * dy)
    if h < 1e-12:
        return -R, 1.0, 0.0
    return h - R, dx / h, dy / h


class KernelWorld(NamedTuple):
    """What the compiled kernels know of the world (see the module docstring)."""

    boxes: np.ndarray
    circles: np.ndarray
    points: np.ndarray
    groups: np.ndarray
    n_groups: int
    width: float
    height: float
    border: bool
    radius: float
    n_obstacles: int


def kernel_world(
    boxes: np.ndarray,
    circles: np.ndarray,
    points: np.ndarray,
    groups: np.ndarray,
    size: tuple[float, float],
    border: bool,
    radius: float,
) -> KernelWorld:
    """Pack the arrays of a world view; ``n_obstacles`` counts boxes, circles,
    the four border walls and the point groups."""
    n_groups = int(groups.max()) + 1 if len(groups) else 0
    return KernelWorld(
        boxes,
        circles,
        points,
        groups,
        n_groups,
        float(size[0]),
        float(size[1]),
        bool(border),
        float(radius),
        boxes.shape[0] + circles.shape[0] + 4 + n_groups,
    )


@njit(cache=True)
def obstacle_features(qx, qy, w, out):
    """Fill ``out`` (n_obstacles, 4) with ``[clearance, nx, ny, kind]`` per obstacle.

    ``clearance`` is the C-space distance rho of eq. (6) from ``q`` to that
    obstacle, ``(nx, ny)`` the unit vector from its closest point towards ``q``
    (the direction of the repulsive force, eq. (8)). Border walls and point
    groups that do not exist get clearance ``inf``.
    """
    boxes = w.boxes
    circles = w.circles
    points = w.points
    groups = w.groups
    n_groups = w.n_groups
    r = w.radius
    nb = boxes.shape[0]
    nc = circles.shape[0]
    k = 0
    for i in range(nb):
        d, nx, ny, kind = _box_feature(qx, qy, boxes[i])
        out[k, 0] = d - r
        out[k, 1] = nx
        out[k, 2] = ny
        out[k, 3] = kind
        k += 1
    for i in range(nc):
        d, nx, ny = _circle_feature(qx, qy, circles[i, 0], circles[i, 1], circles[i, 2])
        out[k, 0] = d - r
        out[k, 1] = nx
        out[k, 2] = ny
        out[k, 3] = ROUND
        k += 1
    W = w.width
    H = w.height
    walls_on = w.border
    # west, east, south, north
    wd = (qx, W - qx, qy, H - qy)
    wn = ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0))
    for j in range(4):
        out[k, 0] = (wd[j] - r) if walls_on else np.inf
        out[k, 1] = wn[j][0]
        out[k, 2] = wn[j][1]
        out[k, 3] = FACE
        k += 1
    for g in range(n_groups):
        out[k + g, 0] = np.inf
        out[k + g, 1] = 1.0
        out[k + g, 2] = 0.0
        out[k + g, 3] = ROUND
    nearest = np.full(n_groups, -1, dtype=np.int64)
    for p in range(points.shape[0]):
        dx = qx - points[p, 0]
        dy = qy - points[p, 1]
        h = math.sqrt(dx * dx + dy * dy)
        g = k + groups[p]
        if h - r < out[g, 0]:
            out[g, 0] = h - r
            nearest[groups[p]] = p
            if h > 1e-12:
                out[g, 1] = dx / h
                out[g, 2] = dy / h
    if points.shape[0] > 0:
        _mark_sensed_faces(points, groups, n_groups, nearest, k, out)


@njit(cache=True)
def _mark_sensed_faces(points, groups, n_groups, nearest, k, out):
    """A sensed point is a face when the outline seen around it continues on both
    sides along the tangent; otherwise it is an end of what was seen (a corner).
    ``nearest[g]`` is the point of group ``g`` nearest the robot, ``out[k + g]``
    its feature row."""
    before = np.zeros(n_groups, dtype=np.bool_)
    after = np.zeros(n_groups, dtype=np.bool_)
    for p in range(points.shape[0]):
        gi = groups[p]
        c = nearest[gi]
        ex = points[p, 0] - points[c, 0]
        ey = points[p, 1] - points[c, 1]
        if p == c or ex * ex + ey * ey > SENSED_FACE_SPAN * SENSED_FACE_SPAN:
            continue
        t = -out[k + gi, 2] * ex + out[k + gi, 1] * ey
        if t > 0.0:
            after[gi] = True
        elif t < 0.0:
            before[gi] = True
    for gi in range(n_groups):
        if before[gi] and after[gi]:
            out[k + gi, 3] = FACE


@njit(cache=True)
def clearance(qx, qy, w):
    """C-space clearance of point ``q``: min over all obstacles (negative inside)."""
    boxes = w.boxes
    circles = w.circles
    points = w.points
    r = w.radius
    best = np.inf
    for i in range(boxes.shape[0]):
        d, _, _, _ = _box_feature(qx, qy, boxes[i])
        best = min(best, d)
    for i in range(circles.shape[0]):
        d, _, _ = _circle_feature(qx, qy, circles[i, 0], circles[i, 1], circles[i, 2])
        best = min(best, d)
    for p in range(points.shape[0]):
        dx = qx - points[p, 0]
        dy = qy - points[p, 1]
        best = min(best, math.sqrt(dx * dx + dy * dy))
    if w.border:
        best = min(best, qx, w.width - qx, qy, w.height - qy)
    return best - r


@njit(cache=True, inline="always")
def _point_segment_distance(px, py, ax, ay, bx, by):
    vx = bx - ax
    vy = by - ay
    L2 = vx * vx + vy * vy
    t = 0.0
    if L2 > 0.0:
        t = ((px - ax) * vx + (py - ay) * vy) / L2
        t = min(1.0, max(0.0, t))
    dx = px - (ax + t * vx)
    dy = py - (ay + t * vy)
    return math.sqrt(dx * dx + dy * dy)


@njit(cache=True, inline="always")
def _segment_box_distance(ax, ay, bx, by, b):
    """Workspace distance between segment AB and a box (0 if they intersect)."""
    c = b[4]
    s = b[5]
    hx = b[2]
    hy = b[3]
    # segment in the box frame
    a_x = c * (ax - b[0]) + s * (ay - b[1])
    a_y = -s * (ax - b[0]) + c * (ay - b[1])
    b_x = c * (bx - b[0]) + s * (by - b[1])
    b_y = -s * (bx - b[0]) + c * (by - b[1])
    # Liang-Barsky clip: does the segment touch the rectangle?
    t0 = 0.0
    t1 = 1.0
    dx = b_x - a_x
    dy = b_y - a_y
    hit = True
    for p, q in ((-dx, a_x + hx), (dx, hx - a_x), (-dy, a_y + hy), (dy, hy - a_y)):
        if p == 0.0:
            if q < 0.0:
                hit = False
                break
        else:
            t = q / p
            if p < 0.0:
                if t > t1:
                    hit = False
                    break
                t0 = max(t0, t)
            else:
                if t < t0:
                    hit = False
                    break
                t1 = min(t1, t)
    if hit:
        return 0.0
    best = np.inf
    for px, py in ((a_x, a_y), (b_x, b_y)):
        ex = max(abs(px) - hx, 0.0)
        ey = max(abs(py) - hy, 0.0)
        best = min(best, math.sqrt(ex * ex + ey * ey))
    for cx, cy in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)):
        best = min(best, _point_segment_distance(cx, cy, a_x, a_y, b_x, b_y))
    return best


@njit(cache=True)
def segment_clearance(ax, ay, bx, by, w):
    """C-space clearance of the segment AB: the least clearance of any of its points.

    This is the feasibility test of regression search (Section 3.4): a shortcut
    is feasible when this is >= D0. A value <= 0 means the segment enters or
    crosses a C-space obstacle.
    """
    boxes = w.boxes
    circles = w.circles
    points = w.points
    r = w.radius
    best = np.inf
    for i in range(boxes.shape[0]):
        best = min(best, _segment_box_distance(ax, ay, bx, by, boxes[i]))
    for i in range(circles.shape[0]):
        d = _point_segment_distance(circles[i, 0], circles[i, 1], ax, ay, bx, by) - circles[i, 2]
        best = min(best, d)
    for p in range(points.shape[0]):
        best = min(best, _point_segment_distance(points[p, 0], points[p, 1], ax, ay, bx, by))
    if w.border:
        # the free region of the border is convex: the minimum is at an endpoint
        W = w.width
        H = w.height
        best = min(best, ax, W - ax, ay, H - ay, bx, W - bx, by, H - by)
    return best - r


@njit(cache=True)
def path_clearances(path, w):
    """Clearance of every segment of a polyline ``path`` (n, 2) -> (n-1,)."""
    n = path.shape[0]
    out = np.empty(max(n - 1, 0))
    for i in range(n - 1):
        out[i] = segment_clearance(path[i, 0], path[i, 1], path[i + 1, 0], path[i + 1, 1], w)
    return out


@njit(cache=True)
def point_clearances(pts, w):
    """Clearance of each point of ``pts`` (n, 2) -> (n,)."""
    out = np.empty(pts.shape[0])
    for i in range(pts.shape[0]):
        out[i] = clearance(pts[i, 0], pts[i, 1], w)
    return out


def polyline_length(path: np.ndarray) -> float:
    """Euclidean length of a polyline given as an (n, 2) array."""
    p = np.asarray(path, dtype=float)
    if len(p) < 2:
        return 0.0
    return float(np.hypot(*np.diff(p, axis=0).T).sum())
