"""The geodesic search in A*'s order, with a work budget (seen maps).

On big grids of views with sensed points -- mostly unseen, so open, space --
the search from the goal (:mod:`apf_mujoco.planning.grid_search`) runs in A*'s
order towards the cells asked about: the same distances, fewer cells settled
where the way is mostly open; and it may stop after a budget of settled cells,
to go on where it stopped at the next control step.
"""

from __future__ import annotations

import math

from numba import njit

from apf_mujoco.planning.binary_heap import heap_pop, heap_push, heapify
from apf_mujoco.planning.geodesic_grid import _move_cost
from apf_mujoco.planning.grid_search import _mark_targets, _settle

_SQRT2 = math.sqrt(2.0)
_SQRT5 = math.sqrt(5.0)


@njit(cache=True, inline="always")
def grid_norm(dx, dy):
    """The length of the shortest chain of the grid's 16 moves (eight directions
    and the knight's) from ``(0, 0)`` to ``(dx, dy)``, any real offset: the two
    moves whose directions bracket it. The grid's own metric, 1-3 % above the
    Euclidean off the axes and diagonals; every move costs at least its length
    in it (its length in it is its Euclidean length)."""
    u = abs(dx)
    v = abs(dy)
    if v > u:
        u, v = v, u
    if 2.0 * v <= u:  # between (1, 0) and (2, 1)
        return u + (_SQRT5 - 2.0) * v
    return (_SQRT5 - _SQRT2) * u + (2.0 * _SQRT2 - _SQRT5) * v  # (2, 1) and (1, 1)


@njit(cache=True, inline="always")
def _to_box(c, W, pad, h, box):
    """A lower bound of the way (m) from the centre of the padded cell ``c``
    (grid ``W`` cells wide) to the rectangle ``box`` = [x0, y0, x1, y1] (0
    inside it): its :func:`grid_norm` distance, which the clamp to the box
    gives (the norm grows with each of ``|dx|``, ``|dy|``). Tighter than the
    straight distance: 20-30 % fewer cells settled on open 100-200 m grids."""
    x = (c % W - pad + 0.5) * h
    y = (c // W - pad + 0.5) * h
    dx = max(box[0] - x, 0.0, x - box[2])
    dy = max(box[1] - y, 0.0, y - box[3])
    return grid_norm(dx, dy)


@njit(cache=True)
def _rekey(hk, hv, size, dist, W, pad, h, box):
    """Key the heap's entries for a new target ``box``, and heapify."""
    for k in range(size):
        hk[k] = dist[hv[k]] + _to_box(hv[k], W, pad, h, box)
    heapify(hk, hv, size)


@njit(cache=True)
def _focused_search(
    clr, margin, D0, cost, dist, nxt, done, hk, hv, state, touched, delta, via1, via2,
    length, h, W, pad, mark, stamp, targets, allowed, bound, box, max_settled,
    band_head, band_next, band_w, listed,
):  # fmt: skip
    """:func:`~apf_mujoco.planning.grid_search._search` in A*'s order: the queue
    is a binary heap keyed by the distance from the goal plus the grid-metric
    distance on to the bounding ``box`` of the targets (:func:`_to_box`). That
    is a lower bound of the way on (a move costs at least its length in that
    metric) which changes by at most a move's cost from cell to cell, so a
    settled cell's distance is exact, as in Dijkstra's order. The search stops
    once the least key passes ``bound``, or after ``max_settled`` cells (a work
    budget; negative: none). ``state`` holds [heap entries, cells touched];
    ``touched`` lists every cell whose distance was set, once (``listed``).
    Each settled cell joins the list of its distance band
    (``band_head[0, int(dist / band_w)]``, linked by ``band_next``, and
    counted in ``band_head[1]``: what
    :func:`~apf_mujoco.planning.search_update._rewind_bands` reads). Returns how
    many cells it settled and whether it stopped because ``touched``, the heap
    or ``band_head`` had no room for the next cell: then the caller gives them
    more room and calls again with a new ``stamp``, and the search goes on as
    one search would (none of them is grown in here: a call that may allocate in
    the search's loop keeps the compiler from holding its arrays in registers)."""
    size, n_touched = state[0], state[1]
    left = _mark_targets(targets, done, mark, stamp)
    settled = 0
    n_moves = delta.shape[0]
    full = False
    while size > 0 and left > allowed and hk[0] <= bound and settled != max_settled:
        c = hv[0]
        if (
            n_touched + n_moves > touched.shape[0]
            or size + n_moves > min(hk.shape[0], hv.shape[0])
            or (not done[c] and int(dist[c] / band_w) >= band_head.shape[1])
        ):
            full = True
            break
        _, c = heap_pop(hk, hv, size)
        size -= 1
        if done[c]:
            continue
        settled, left, d, fc = _settle(c, clr, D0, cost, dist, done, mark, stamp, settled, left)
        b = int(d / band_w)
        band_next[c] = band_head[0, b]
        band_head[0, b] = c
        band_head[1, b] += 1
        for mv in range(n_moves):
            cc = c + delta[mv]
            if done[cc]:
                continue
            nd = d + _move_cost(clr, margin, D0, cost, c, cc, via1[mv], via2[mv], length[mv], fc)
            if nd < dist[cc]:
                if not listed[cc]:
                    listed[cc] = True
                    touched[n_touched] = cc
                    n_touched += 1
                dist[cc] = nd
                nxt[cc] = c
                heap_push(hk, hv, size, nd + _to_box(cc, W, pad, h, box), cc)
                size += 1
    state[0], state[1] = size, n_touched
    return settled, full
