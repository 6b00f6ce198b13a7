"""The closest point of one shape: distance, direction and feature kind.

Closed-form workspace distances (not yet C-space: the robot radius is taken
off by the callers, see :mod:`apf_mujoco.planning.geometry`) from a point, or
a segment, to one box or circle, as the compiled kernels use them per
obstacle: the rho of eq. (6) and the direction of the repulsion, eq. (8). The
feature kind of the closest point (a face, a polygon corner, or round) is what
the tangential repulsion tells apart (Figs. 5-6).

A box is a row ``[cx, cy, hx, hy, cos(yaw), sin(yaw)]`` (half sizes), a circle
``[cx, cy, R]``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Feature kinds of the closest point (used by the tangential repulsion, Figs. 5-6).
FACE = 0
VERTEX = 1  # closest point is a polygon corner
ROUND = 2  # circle, or a sensed point at an end of what was seen of its obstacle

#: A sensed point with more of its obstacle's outline within this distance (m) on
#: both sides is on a face; otherwise it is an end of the outline (a corner).
SENSED_FACE_SPAN = 0.4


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
