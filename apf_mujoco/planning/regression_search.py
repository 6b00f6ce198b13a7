"""Regression search (RS): shortening the APF point sequence (Section 3.4, Fig. 9).

The paper's algorithm (steps 6-21 of Section 3.4), greedily: from the current
anchor, connect to ever later APF points while the segment stays feasible --
it crosses no obstacle and keeps a C-space clearance of at least ``D0`` from
every obstacle; the last
feasible point becomes the next anchor, until the goal is an anchor. That is
the Fig. 9 prose ("T_i is the terminative point", Fig. 9(g)-(h)); step 12 read
literally would restart from T_j, the first infeasible point, and keep a
segment that crosses the obstacle. The
segment from an anchor to the very next APF point is always kept, even when it
is closer than ``D0`` to an obstacle (the APF itself went there safely), so RS
never fails and never makes the path longer.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from apf_mujoco.planning.geometry import segment_clearance_below
from apf_mujoco.planning.world import WorldView


@njit(cache=True)
def regression_search_indices(path, D0, w):
    """Indices into ``path`` (n, 2) of the RS anchors, first 0 and last n-1."""
    return tolerant_regression_indices(path, np.full(path.shape[0], np.inf), D0, 1.0, w)


@njit(cache=True)
def tolerant_regression_indices(path, clr, D0, keep_fraction, w):
    """Greedy anchors (indices into ``path``) where a chord may replace a stretch
    of the path when it keeps ``keep_fraction`` of the clearance the stretch had
    (at most ``D0``; ``clr`` per point). With every ``clr`` infinite and
    ``keep_fraction`` 1 that is the paper's RS test, clearance >= ``D0``
    (:func:`regression_search_indices`). Any other fraction is ours, not the
    paper's RS: the geodesic way of the rules "ours" is pulled taut with
    ``1 - tuning.rs_tolerance_fraction``, accepting chords under ``D0`` in gaps
    narrower than the robot plus ``2 D0``."""
    n = path.shape[0]
    idx = np.empty(max(n, 1), dtype=np.int64)
    idx[0] = 0
    m = 1
    a = 0
    while a < n - 1:
        j = a + 1
        low = min(D0, clr[a], clr[j])
        while j + 1 < n:
            need = min(low, clr[j + 1])
            t = keep_fraction * need  # (the clearance asked only as far as the test reads)
            c = segment_clearance_below(
                path[a, 0], path[a, 1], path[j + 1, 0], path[j + 1, 1], w, t
            )
            if c < t:
                break
            low = need
            j += 1
        idx[m] = j
        m += 1
        a = j
    return idx[:m]


def regression_search(path: np.ndarray, world: WorldView, D0: float) -> np.ndarray:
    """The RS path: the anchors of :func:`regression_search_indices` as an (m, 2) array."""
    p = np.ascontiguousarray(path, dtype=np.float64)
    if len(p) < 2:
        return p.copy()
    return p[regression_search_indices(p, float(D0), world.kernel)]


# ---------------------------------------------------------------------------
# Rules "ours": loop erasure before RS
# ---------------------------------------------------------------------------


@njit(cache=True)
def _range_min_table(v):
    """Sparse table of ``v`` for range minima in O(1)."""
    n = v.shape[0]
    levels = 1
    while (1 << levels) <= n:
        levels += 1
    t = np.empty((levels, max(n, 1)))
    t[0, :n] = v
    for k in range(1, levels):
        span = 1 << (k - 1)
        for i in range(n - (1 << k) + 1):
            t[k, i] = min(t[k - 1, i], t[k - 1, i + span])
    return t


@njit(cache=True, inline="always")
def _range_min(t, a, b):
    """min of ``v[a:b]`` (``b > a``) from :func:`_range_min_table`."""
    k = 0
    while (1 << (k + 1)) <= b - a:
        k += 1
    return min(t[k, a], t[k, b - (1 << k)])


@njit(cache=True)
def loop_erasure_indices(path, seg_clear, radius, D0, keep_fraction, w):
    """Indices into ``path`` (n, 2) without its loops: from each kept point, jump
    to the *last* later point within ``radius`` of it whose chord keeps
    ``keep_fraction`` of the clearance of the stretch it replaces (at most
    ``D0``; ``seg_clear`` per segment) and enters no obstacle.

    The APF may walk into a pocket and the escape walk back out past where it
    came in; RS (Section 3.4) shortcuts only forwards from each anchor, so such
    a spur would stay in the path. Points are hashed in cells of ``radius``.
    """
    n = path.shape[0]
    if n < 3:
        return np.arange(n)
    x0 = path[:, 0].min()
    y0 = path[:, 1].min()
    ncx = int((path[:, 0].max() - x0) / radius) + 1
    ncy = int((path[:, 1].max() - y0) / radius) + 1
    cell = np.empty(n, dtype=np.int64)
    for i in range(n):
        cell[i] = int((path[i, 1] - y0) / radius) * ncx + int((path[i, 0] - x0) / radius)
    order = np.argsort(cell, kind="mergesort")  # ascending index within a cell
    start = np.full(ncx * ncy + 1, n, dtype=np.int64)
    for k in range(n - 1, -1, -1):
        start[cell[order[k]]] = k
    for c in range(ncx * ncy - 1, -1, -1):
        if start[c] > start[c + 1]:
            start[c] = start[c + 1]
    table = _range_min_table(seg_clear)
    idx = np.empty(n, dtype=np.int64)
    idx[0] = 0
    m = 1
    i = 0
    cand = np.empty(n, dtype=np.int64)
    r2 = radius * radius
    while i < n - 1:
        cxi = int((path[i, 0] - x0) / radius)
        cyi = int((path[i, 1] - y0) / radius)
        nc = 0
        for cy in range(max(cyi - 1, 0), min(cyi + 2, ncy)):
            for cx in range(max(cxi - 1, 0), min(cxi + 2, ncx)):
                c = cy * ncx + cx
                for k in range(start[c], start[c + 1]):
                    j = order[k]
                    if j > i + 1:
                        dx = path[j, 0] - path[i, 0]
                        dy = path[j, 1] - path[i, 1]
                        if dx * dx + dy * dy <= r2:
                            cand[nc] = j
                            nc += 1
        best = i + 1
        if nc:
            js = np.sort(cand[:nc])[::-1]
            for j in js:
                need = keep_fraction * min(D0, _range_min(table, i, j))
                # (asked only as far as the test reads: at least a hair above 0)
                c = segment_clearance_below(
                    path[i, 0], path[i, 1], path[j, 0], path[j, 1], w, max(need, 1e-300)
                )
                if c > 0.0 and c >= need:
                    best = j
                    break
        idx[m] = best
        m += 1
        i = best
    return idx[:m]


def erase_loops(
    path: np.ndarray, world: WorldView, D0: float, radius: float, keep: float
) -> np.ndarray:
    """``path`` without the loops of :func:`loop_erasure_indices`."""
    p = np.ascontiguousarray(path, dtype=np.float64)
    if len(p) < 3:
        return p.copy()
    seg = world.path_clearances(p, cap=D0)  # only min(D0, ...) of it is read
    return p[loop_erasure_indices(p, seg, float(radius), float(D0), float(keep), world.kernel)]
