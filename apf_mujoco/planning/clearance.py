"""C-space clearance of a point, a segment, a path: the least over all obstacles.

A clearance is the workspace distance to the nearest obstacle (shapes,
sensed points, the border where it is a wall) minus the robot radius
(negative inside an obstacle; see :mod:`apf_mujoco.planning.geometry`).
:func:`segment_clearance` is the feasibility test of regression search
(Section 3.4). With the spatial index (:mod:`apf_mujoco.planning.spatial_index`)
a query visits the cells within a radius ``rho`` of the point (for a segment:
the cells of a corridor round it), and grows ``rho`` until the least distance
found (or the border's, which bounds it) is below it: an item not visited is
farther than ``rho``, so the minimum is exact -- to the bit that of the loop
over every item, the fallback for worlds without index. One code serves
both queries, with ``seg`` false for a point: it is inlined into
:func:`clearance` and :func:`segment_clearance`, so each compiles to its own
loops.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from apf_mujoco.planning.packed_world import (
    _PMARGIN,
    _PNX,
    _S_STAMP,
    _SMARGIN,
    _SNX,
    _count,
    _grid_of,
    _next_epoch,
    _query_slack,
    _queryable,
)
from apf_mujoco.planning.shape_features import (
    _box_feature,
    _circle_feature,
    _point_segment_distance,
    _segment_box_distance,
)
from apf_mujoco.planning.spatial_index import _cell


@njit(cache=True, inline="always")
def _item_distance(which, it, seg, ax, ay, bx, by, boxes, circles, points):
    """Workspace distance from the point A (``seg`` false) or the segment AB to
    item ``it`` of grid ``which`` (0: shapes, boxes first; 1: sensed points)."""
    nb = boxes.shape[0]
    if seg:
        if which == 1:
            return _point_segment_distance(points[it, 0], points[it, 1], ax, ay, bx, by)
        if it < nb:
            return _segment_box_distance(ax, ay, bx, by, boxes[it])
        k = it - nb
        return _point_segment_distance(circles[k, 0], circles[k, 1], ax, ay, bx, by) - circles[k, 2]
    if which == 1:
        dx = ax - points[it, 0]
        dy = ay - points[it, 1]
        return math.sqrt(dx * dx + dy * dy)
    if it < nb:
        d, _, _, _ = _box_feature(ax, ay, boxes[it])
        return d
    k = it - nb
    d, _, _ = _circle_feature(ax, ay, circles[k, 0], circles[k, 1], circles[k, 2])
    return d


@njit(cache=True, inline="always")
def _least_distance_all(ax, ay, bx, by, seg, w):
    """The least workspace distance from A (``seg``: from AB) to any shape or
    sensed point, by the loop over every one (no index)."""
    boxes = w.boxes
    circles = w.circles
    points = w.points
    ns = boxes.shape[0] + circles.shape[0]
    best = np.inf
    for i in range(ns):
        best = min(best, _item_distance(0, i, seg, ax, ay, bx, by, boxes, circles, points))
    for p in range(points.shape[0]):
        best = min(best, _item_distance(1, p, seg, ax, ay, bx, by, boxes, circles, points))
    _count(w.ints, ns + points.shape[0])
    return best


@njit(cache=True)
def _row_span(x0, y0, cell, nx, j, ax, ay, bx, by, rc, e):
    """Columns ``(i0, i1)`` (not clipped to the grid) of row ``j`` of a grid
    that hold points within ``rc`` (Chebyshev) of segment AB, widened by ``e``
    (``i0 > i1``: none)."""
    ylo = y0 + j * cell - rc - e
    yhi = y0 + (j + 1) * cell + rc + e
    if ay <= by:
        xa, ya, xb, yb = ax, ay, bx, by
    else:
        xa, ya, xb, yb = bx, by, ax, ay
    lo = max(ylo, ya)
    hi = min(yhi, yb)
    if lo > hi:
        return nx, -1
    dy = yb - ya
    dx = xb - xa
    if dy == 0.0 or dy * 1e6 <= abs(dx):  # (nearly) along the row: all of it
        xl = min(xa, xb)
        xh = max(xa, xb)
    else:
        t0 = min(1.0, max(0.0, (lo - ya) / dy))
        t1 = min(1.0, max(0.0, (hi - ya) / dy))
        xs = xa + t0 * dx
        xt = xa + t1 * dx
        xl = min(xs, xt)
        xh = max(xs, xt)
    return _cell(xl - rc - e, x0, cell, nx), _cell(xh + rc + e, x0, cell, nx)


@njit(cache=True, inline="always")
def _round(ax, ay, bx, by, seg, boxes, circles, points, ints, reals, rho, e, epochs, best):
    """One round of a query: the least workspace distance from A (``seg``: from
    segment AB) to the items not visited yet (``epochs``: shapes, points) in the
    cells within ``rho`` (Chebyshev) of A (of AB: a corridor, row by row), each
    grid's range narrower by its registration margin, and ``best``; whether
    those cells are both whole grids; and how many items were new."""
    n = 0
    whole_all = True
    for which in range(2):
        x0, y0, cell, nx, ny, margin, o_start, o_items = _grid_of(ints, reals, which)
        if nx == 0:
            continue
        rc = max(rho - margin, 0.0)
        o_stamp = ints[_S_STAMP + which]
        epoch = epochs[which]
        i0 = i1 = 0
        if seg:
            j0 = _cell(min(ay, by) - rc - e, y0, cell, ny)
            j1 = _cell(max(ay, by) + rc + e, y0, cell, ny)
        else:  # the same columns in every row
            ext = rc + e
            i0 = _cell(ax - ext, x0, cell, nx)
            i1 = _cell(ax + ext, x0, cell, nx)
            j0 = _cell(ay - ext, y0, cell, ny)
            j1 = _cell(ay + ext, y0, cell, ny)
        whole = j0 <= 0 and j1 >= ny - 1
        for j in range(max(j0, 0), min(j1, ny - 1) + 1):
            if seg:
                i0, i1 = _row_span(x0, y0, cell, nx, j, ax, ay, bx, by, rc, e)
            if i0 > 0 or i1 < nx - 1:
                whole = False
            for i in range(max(i0, 0), min(i1, nx - 1) + 1):
                c = o_start + j * nx + i
                for t in range(o_items + ints[c], o_items + ints[c + 1]):
                    it = ints[t]
                    if ints[o_stamp + it] == epoch:
                        continue
                    ints[o_stamp + it] = epoch
                    n += 1
                    d = _item_distance(which, it, seg, ax, ay, bx, by, boxes, circles, points)
                    best = min(best, d)
        whole_all = whole_all and whole
    return best, whole_all, n


@njit(cache=True)
def _first_radius(ints, reals):
    """The search radius (workspace) of a query's first round: the smaller
    registration margin, so that it reads the cells at the query itself."""
    rho = np.inf
    if ints[_SNX] > 0:
        rho = reals[_SMARGIN]
    if ints[_PNX] > 0:
        rho = min(rho, reals[_PMARGIN])
    return rho


@njit(cache=True, inline="always")
def _least_distance_indexed(ax, ay, bx, by, seg, w, e, bound):
    """:func:`_least_distance_all` through the index: rounds of :func:`_round`
    with a growing radius until the least distance found, or ``bound`` (what
    the border gives: nothing farther matters), is within it."""
    ints = w.ints
    reals = w.reals
    epochs = (_next_epoch(ints, 0), _next_epoch(ints, 1))
    best = np.inf
    rho = _first_radius(ints, reals)
    n = 0
    while True:
        # every item within rho of the query is in the cells read: exact once best <= rho
        best, whole, k = _round(
            ax, ay, bx, by, seg, w.boxes, w.circles, w.points, ints, reals, rho, e, epochs, best
        )
        n += k
        target = min(best, bound)
        if target <= rho - e or whole:
            break
        rho = target + 2.0 * e if target < np.inf else 2.0 * rho
    _count(ints, n)
    return best


@njit(cache=True, inline="always")
def _query_clearance(ax, ay, bx, by, seg, w, cap):
    """:func:`segment_clearance` of AB (``seg``), else :func:`clearance` of A;
    at most ``cap`` (exactly ``min(clearance, cap)``: the query stops once
    nothing nearer than ``cap`` can be left unvisited)."""
    W = w.width
    H = w.height
    cx, cy = (bx, by) if seg else (0.0, 0.0)  # B as the index's checks see it
    if not _queryable(w, ax, ay, cx, cy):
        best = _least_distance_all(ax, ay, bx, by, seg, w)
    else:
        e = _query_slack(w.reals, ax, ay, cx, cy)
        bound = cap + w.radius  # nothing farther matters: the cap ...
        if w.border:  # ... or what the border gives
            if seg:
                bound = min(bound, ax, W - ax, ay, H - ay, bx, W - bx, by, H - by)
            else:
                bound = min(bound, ax, W - ax, ay, H - ay)
        best = _least_distance_indexed(ax, ay, bx, by, seg, w, e, bound)
    if w.border:
        if seg:
            # the free region of the border is convex: the minimum is at an endpoint
            best = min(best, ax, W - ax, ay, H - ay, bx, W - bx, by, H - by)
        else:
            best = min(best, ax, W - ax, ay, H - ay)
    return min(best - w.radius, cap)


@njit(cache=True)
def clearance(qx, qy, w):
    """C-space clearance of point ``q``: min over all obstacles (negative inside)."""
    return _query_clearance(qx, qy, qx, qy, False, w, np.inf)


@njit(cache=True)
def _segment_clearance_below(ax, ay, bx, by, w, cap):
    """:func:`segment_clearance`, at most ``cap`` (exactly ``min(clearance,
    cap)``). The one compiled copy of the segment query, which
    :func:`segment_clearance` and :func:`path_clearances` call (each
    inlining it would compile it again: some 10 s of a first run)."""
    return _query_clearance(ax, ay, bx, by, True, w, cap)


@njit(cache=True)
def segment_clearance(ax, ay, bx, by, w):
    """C-space clearance of the segment AB: the least clearance of any of its points.

    This is the feasibility test of regression search (Section 3.4): a shortcut
    is feasible when this is >= D0. A value <= 0 means the segment enters or
    crosses a C-space obstacle.
    """
    return _segment_clearance_below(ax, ay, bx, by, w, np.inf)


@njit(cache=True, inline="always")
def segment_clearance_below(ax, ay, bx, by, w, cap):
    """``min(segment_clearance(AB), max(cap, 0))``, to the bit: the query
    visits only what lies within that of the segment, not the way to the
    nearest obstacle across open space. A test ``clearance >= t`` (or ``< t``)
    asked with ``cap = t`` has the exact answer (for ``t <= 0`` too: a
    clearance below 0 is returned whole)."""
    return _segment_clearance_below(ax, ay, bx, by, w, max(cap, 0.0))


@njit(cache=True)
def path_clearances(path, w, cap):
    """Clearance of every segment of a polyline ``path`` (n, 2) -> (n-1,), each
    at most ``cap`` (``inf``: exact): a caller that reads only ``min(c, cap)``
    pays for the cells within ``cap`` of each segment, not for the way to the
    nearest obstacle across open space."""
    n = path.shape[0]
    out = np.empty(max(n - 1, 0))
    for i in range(n - 1):
        a0, a1, b0, b1 = path[i, 0], path[i, 1], path[i + 1, 0], path[i + 1, 1]
        out[i] = _segment_clearance_below(a0, a1, b0, b1, w, cap)
    return out


@njit(cache=True)
def point_clearances(pts, w):
    """Clearance of each point of ``pts`` (n, 2) -> (n,)."""
    out = np.empty(pts.shape[0])
    for i in range(pts.shape[0]):
        out[i] = clearance(pts[i, 0], pts[i, 1], w)
    return out
