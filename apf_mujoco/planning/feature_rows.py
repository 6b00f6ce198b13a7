"""The feature rows of the APF step: per obstacle, how near it is and where.

For a robot centre ``q``, one row ``[clearance, nx, ny, kind]`` per obstacle:
the C-space distance rho of eq. (6), the unit vector from the obstacle's
closest point towards ``q`` (the direction of the repulsive force, eqs.
(7)-(10)) and the feature kind of that point (a face, a corner, round: what
the tangential repulsion tells apart, Figs. 5-6). :func:`obstacle_features`
gives every obstacle's row by the loop over all of them; :func:`near_features`
the rows of the obstacles near ``q`` through the spatial index
(:mod:`apf_mujoco.planning.spatial_index`), the same rows in the same order;
:func:`nearest_feature` the row of the nearest obstacle.

Obstacle indices: boxes, circles, the four border walls, then the point
groups (:mod:`apf_mujoco.planning.packed_world`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from apf_mujoco.planning.packed_world import (
    _G_NEAR,
    _G_SIDE,
    _G_STAMP,
    _REALS,
    _ROWS,
    _TOUCHED,
    _count,
    _near_items,
    _next_epoch,
    _query_slack,
    _queryable,
    _sort_range,
)
from apf_mujoco.planning.shape_features import (
    FACE,
    ROUND,
    SENSED_FACE_SPAN,
    _box_feature,
    _circle_feature,
)
from apf_mujoco.planning.spatial_index import INDEX_REACH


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
    ns = boxes.shape[0] + circles.shape[0]
    for i in range(ns):
        _shape_row(qx, qy, boxes, circles, r, i, out, i)
    _wall_rows(qx, qy, w, r, out, ns)
    k = ns + 4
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
    _count(w.ints, ns + points.shape[0])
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
        side = _tangent_side(points, p, nearest[gi], out[k + gi, 1], out[k + gi, 2])
        if side == _AFTER:
            after[gi] = True
        elif side == _BEFORE:
            before[gi] = True
    for gi in range(n_groups):
        if before[gi] and after[gi]:
            out[k + gi, 3] = FACE


#: Sides of a sensed point along the tangent at its group's nearest point
#: (:func:`_tangent_side`); a group seen on both is on a face.
_BEFORE, _AFTER = 1, 2


@njit(cache=True, inline="always")
def _tangent_side(points, p, c, nx, ny):
    """On which side of point ``c`` (its group's nearest to the robot, normal
    ``(nx, ny)``) sensed point ``p`` lies along the tangent: :data:`_BEFORE`,
    :data:`_AFTER`, or 0 when ``p`` is ``c``, farther than
    :data:`SENSED_FACE_SPAN` from it, or on the normal."""
    ex = points[p, 0] - points[c, 0]
    ey = points[p, 1] - points[c, 1]
    if p == c or ex * ex + ey * ey > SENSED_FACE_SPAN * SENSED_FACE_SPAN:
        return 0
    t = -ny * ex + nx * ey
    if t > 0.0:
        return _AFTER
    if t < 0.0:
        return _BEFORE
    return 0


@njit(cache=True)
def _wall_rows(qx, qy, w, r, out, m):
    """Rows ``m..m + 3`` of ``out``: the features of the four border walls (west,
    east, south, north), clearance ``inf`` when the border is no wall."""
    W = w.width
    H = w.height
    walls_on = w.border
    wd = (qx, W - qx, qy, H - qy)
    wn = ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0))
    for j in range(4):
        out[m + j, 0] = (wd[j] - r) if walls_on else np.inf
        out[m + j, 1] = wn[j][0]
        out[m + j, 2] = wn[j][1]
        out[m + j, 3] = FACE


@njit(cache=True)
def _shape_row(qx, qy, boxes, circles, r, i, out, m):
    """Row ``m`` of ``out``: the feature of shape ``i``, as :func:`obstacle_features`."""
    nb = boxes.shape[0]
    if i < nb:
        d, nx, ny, kind = _box_feature(qx, qy, boxes[i])
        out[m, 0] = d - r
        out[m, 1] = nx
        out[m, 2] = ny
        out[m, 3] = kind
    else:
        c = circles[i - nb]
        d, nx, ny = _circle_feature(qx, qy, c[0], c[1], c[2])
        out[m, 0] = d - r
        out[m, 1] = nx
        out[m, 2] = ny
        out[m, 3] = ROUND


@njit(cache=True)
def _group_rows(qx, qy, points, groups, r, ints, reals, n_groups, base, n, first, idx, out, m):
    """Rows of the point groups seen among the points ``ints[base:base + n]``
    (ascending), appended from row ``m`` in group order (obstacle index
    ``first + g``); returns the new row count, or -1 when ``q`` sits on a sensed
    point (then only the loop over all points gives :func:`obstacle_features`'
    direction)."""
    g_stamp = ints[_G_STAMP]
    g_near = ints[_G_NEAR]
    g_side = ints[_G_SIDE]
    touched = ints[_TOUCHED]
    g_best = _REALS
    g_dir = _REALS + n_groups
    epoch = _next_epoch(ints, 2)
    nt = 0
    for t in range(base, base + n):
        p = ints[t]
        dx = qx - points[p, 0]
        dy = qy - points[p, 1]
        h = math.sqrt(dx * dx + dy * dy)
        gi = groups[p]
        if ints[g_stamp + gi] != epoch:
            ints[g_stamp + gi] = epoch
            reals[g_best + gi] = np.inf
            ints[g_near + gi] = -1
            ints[g_side + gi] = 0
            ints[touched + nt] = gi
            nt += 1
        if h - r < reals[g_best + gi]:
            if not h > 1e-12:
                return -1
            reals[g_best + gi] = h - r
            ints[g_near + gi] = p
            reals[g_dir + 2 * gi] = dx / h
            reals[g_dir + 2 * gi + 1] = dy / h
    _count(ints, n)
    for t in range(base, base + n):  # _mark_sensed_faces on the points seen
        p = ints[t]
        gi = groups[p]
        c = ints[g_near + gi]
        ints[g_side + gi] |= _tangent_side(
            points, p, c, reals[g_dir + 2 * gi], reals[g_dir + 2 * gi + 1]
        )
    _sort_range(ints, touched, touched + nt)
    for a in range(nt):
        gi = ints[touched + a]
        out[m, 0] = reals[g_best + gi]
        out[m, 1] = reals[g_dir + 2 * gi]
        out[m, 2] = reals[g_dir + 2 * gi + 1]
        out[m, 3] = FACE if ints[g_side + gi] == _BEFORE | _AFTER else ROUND
        idx[m] = first + gi
        m += 1
    return m


@njit(cache=True)
def _all_rows(qx, qy, w, idx, out):
    obstacle_features(qx, qy, w, out)
    for i in range(w.n_obstacles):
        idx[i] = i
    return w.n_obstacles


@njit(cache=True)
def near_features(qx, qy, w, reach, idx, out):
    """The rows of :func:`obstacle_features` of the obstacles near ``q``.

    Fills ``out[:m]`` (``out`` at least (n_obstacles, 4)) with ``[clearance,
    nx, ny, kind]`` rows and ``idx[:m]`` with their obstacle indices,
    ascending, and returns ``m``. Every obstacle with C-space clearance
    ``<= reach`` has its row, equal to :func:`obstacle_features`' row; an
    obstacle without a row is farther than ``reach``, and a row farther than
    ``reach`` may be inexact (a point group only partly looked at). The four
    border walls always have their rows. With the index, the time is in
    proportion to the obstacles within about ``reach`` (one grid cell for a
    reach up to :data:`INDEX_REACH`).
    """
    if not _queryable(w, qx, qy, 0.0, 0.0):
        return _all_rows(qx, qy, w, idx, out)
    ints = w.ints
    reals = w.reals
    e = _query_slack(reals, qx, qy, 0.0, 0.0)
    r = w.radius
    boxes = w.boxes
    circles = w.circles
    need = reach + r + e
    ns = boxes.shape[0] + circles.shape[0]
    base, n = _near_items(qx, qy, ints, reals, 0, need, e)
    m = 0
    for t in range(base, base + n):
        _shape_row(qx, qy, boxes, circles, r, ints[t], out, m)
        idx[m] = ints[t]
        m += 1
    _count(ints, n)
    _wall_rows(qx, qy, w, r, out, m)
    for j in range(4):
        idx[m] = ns + j
        m += 1
    points = w.points
    if points.shape[0] > 0:
        base, n = _near_items(qx, qy, ints, reals, 1, need + SENSED_FACE_SPAN, e)
        m = _group_rows(
            qx, qy, points, w.groups, r, ints, reals, w.n_groups, base, n, ns + 4, idx, out, m
        )
        if m < 0:
            return _all_rows(qx, qy, w, idx, out)
    return m


@njit(cache=True)
def nearest_feature(qx, qy, w, feats):
    """``(clearance, nx, ny)`` of the obstacle nearest ``q``: the first least
    row of :func:`obstacle_features` (``feats``, (n_obstacles, 4), is working
    memory). With the index, only the obstacles near ``q`` are looked at unless
    none is within :data:`INDEX_REACH`."""
    if w.indexed:
        o = w.ints[_ROWS]
        m = near_features(qx, qy, w, INDEX_REACH, w.ints[o : o + w.n_obstacles], feats)
        k = 0
        for i in range(1, m):
            if feats[i, 0] < feats[k, 0]:
                k = i
        if feats[k, 0] <= INDEX_REACH:
            return feats[k, 0], feats[k, 1], feats[k, 2]
    obstacle_features(qx, qy, w, feats)
    k = 0
    for i in range(1, feats.shape[0]):
        if feats[i, 0] < feats[k, 0]:
            k = i
    return feats[k, 0], feats[k, 1], feats[k, 2]
