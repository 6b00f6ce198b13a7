"""A geodesic search moved onto a changed map: what stays exact is kept, not searched again.

In a sensed world (rules ``"ours"``, :mod:`apf_mujoco.planning.seen_map`) the
map seen so far changes step after step, and each change used to start the
way on it anew: one search from the goal over the whole region between the
goal and the robot, tens of thousands of cells on a 100 m map, again and again
as walls come into view. But the search is rooted at the goal and the new walls
are where the robot is, at the far end of it: every cell whose way to the goal
stays clear of the change keeps its distance. This is the principle of D* Lite
(Koenig and Likhachev, 2002: repair the search where the map changed); we do
it the simple way, by rewinding a Dijkstra (or A*-order) search from the goal
to the distance the change cannot reach, and going on from there.

**Which cells keep their distance.** A move's cost, and whether it is free,
depend on its two cells and the two it passes through
(:mod:`apf_mujoco.planning.geodesic_grid`), all within 2 cells (Chebyshev) of
the move's first cell. Let ``C`` be the cells within 2 of a cell whose
clearance changed, and ``m`` (:func:`_change_radius`) the least, over ``C``,
of a lower bound of a cell's distance on the old map: its settled distance,
else the queue's least key less the key's bound on to the targets (the first
unsettled cell of its way is in the queue), and at least its straight
distance to the goal (a move costs at least its length, and a seed's
distance is its straight distance to the goal). A settled cell of distance
below ``m`` keeps its way (a cell of it in ``C`` would be nearer the goal than
``m``), and no new way can be shorter: it would enter ``C`` (a way that keeps
out of ``C`` moves only as on the old map), and up to the first cell ``y`` of
``C`` it enters, it moves as on the old map (each move's cells are within 2
of its first cell, which is not in ``C``), so that part alone costs at least
``y``'s old distance, at least ``m``. So its distance and next cell are exact
on the new map, whether the change raised clearances or lowered them.
:func:`_rewind` keeps those, forgets the rest, gives each forgotten cell
that borders a kept one its tentative distance from them (as the search would
have), and returns them for the queue. The moves out of a kept cell are all
unchanged, so every cell a kept one reaches was touched by the search and is
among those. A cell of the queue whose tentative distance came from a kept
cell keeps it (it was the least over its settled neighbours, so it is the least
over the kept ones): only the queue's cells that came from forgotten ones are
given a distance anew, not the whole queue (a 100 m seen map's heap holds
thousands of cells, most of them along the kept part of the search).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from apf_mujoco.planning.binary_heap import grown
from apf_mujoco.planning.focused_search import _to_box
from apf_mujoco.planning.geodesic_grid import _cost_factor, _move_cost

__all__ = ["reverse_moves"]


def reverse_moves(delta: np.ndarray) -> np.ndarray:
    """For each move (flat offset ``delta[k]``), the index of the opposite move."""
    where = {int(d): k for k, d in enumerate(delta)}
    return np.array([where[-int(d)] for d in delta], dtype=np.int64)


@njit(cache=True)
def _changed_cells(old, new):
    """The cells whose clearance differs between ``old`` and ``new`` (flat)."""
    n = 0
    for c in range(old.shape[0]):
        if old[c] != new[c]:
            n += 1
    cells = np.empty(n, dtype=np.int64)
    k = 0
    for c in range(old.shape[0]):
        if old[c] != new[c]:
            cells[k] = c
            k += 1
    return cells


@njit(cache=True)
def _change_radius(cells, new, dist, done, W, pad, h, gx, gy, slack, frontier, box):
    """``m`` of the module docstring: the least lower bound of the distance to
    the goal ``(gx, gy)`` of the cells within 2 of a changed cell (``cells``,
    padded and flat in the grid ``new``, ``W`` wide); ``inf`` when none
    changed. The straight distance to the goal is a lower bound less
    ``slack``: how much nearer the goal than their seed distance the seeds'
    centres are (0 but for rounding when it is their
    distance). A settled cell's distance is one (on the old map: the module
    docstring), and so is, for a cell the search has not settled, ``frontier``
    less the key's lower bound from the cell on to ``box``
    (:func:`~apf_mujoco.planning.focused_search._to_box`; no ``box``, NaN:
    Dijkstra's order, 0): the first unsettled cell of its way is in the queue
    at its distance, keyed at least ``frontier`` (the least key), and the key's
    bound is consistent. In a maze, where the way is far longer than the
    straight line, this keeps the search up to the robot instead of up to the
    straight distance."""
    rows = new.shape[0] // W
    keyed = box[0] == box[0]
    m = np.inf
    for k in range(cells.shape[0]):
        c = cells[k]
        cj = c // W
        ci = c % W
        for j in range(max(0, cj - 2), min(rows, cj + 3)):
            y = (j - pad + 0.5) * h - gy
            for i in range(max(0, ci - 2), min(W, ci + 3)):
                x = j * W + i
                v = math.sqrt(((i - pad + 0.5) * h - gx) ** 2 + y * y) - slack
                if done[x]:
                    v = max(v, dist[x])
                else:
                    v = max(v, frontier - (_to_box(x, W, pad, h, box) if keyed else 0.0))
                if v < m:
                    m = v
    return m


@njit(cache=True, inline="always")
def _came_from_kept(u, nxt, done):
    """Whether the tentative cell ``u`` had its distance from a cell now kept
    (settled) or is a seed (no next cell): then it is exact (module docstring)."""
    p = nxt[u]
    return p < 0 or done[p]


@njit(cache=True, inline="always")
def _from_kept(u, clr, margin, D0, cost, dist, nxt, done, delta, via1, via2, length, rev):
    """Give the forgotten cell ``u`` its tentative distance and next cell from its
    kept (settled) neighbours, as the search would have; whether it has one."""
    best = np.inf
    arg = -1
    for mv in range(delta.shape[0]):
        v = u + delta[mv]
        if not done[v]:  # done now means kept
            continue
        r = rev[mv]
        fv = _cost_factor(clr[v], D0, cost)
        nd = dist[v] + _move_cost(clr, margin, D0, cost, v, u, via1[r], via2[r], length[r], fv)
        if nd < best:
            best = nd
            arg = v
    if arg < 0:
        return False
    dist[u] = best
    nxt[u] = arg
    return True


@njit(cache=True, inline="always")
def _reseed(seeds, seed_dist, dist, nxt, done, front, n_front):
    """The seeds' own distances where they are not kept and beat their tentative
    one (added to ``front`` when they had none); the new length of ``front``."""
    for k in range(seeds.shape[0]):
        s = seeds[k]
        if done[s] or not seed_dist[k] < dist[s]:
            continue
        if dist[s] == np.inf:  # not yet in the queue
            front[n_front] = s
            n_front += 1
        dist[s] = seed_dist[k]
        nxt[s] = -1
    return n_front


@njit(cache=True, inline="always")
def _front(
    reset, clr, margin, D0, cost, dist, nxt, done, seeds, seed_dist, delta, via1, via2,
    length, rev,
):  # fmt: skip
    """The queue after forgetting the cells ``reset``: those of them with a kept
    neighbour (at their tentative distance from it), then the seeds not kept."""
    front = np.empty(reset.shape[0] + seeds.shape[0], dtype=np.int64)
    n_front = 0
    for k in range(reset.shape[0]):
        u = reset[k]
        if _from_kept(u, clr, margin, D0, cost, dist, nxt, done, delta, via1, via2, length, rev):
            front[n_front] = u
            n_front += 1
    n_front = _reseed(seeds, seed_dist, dist, nxt, done, front, n_front)
    return front[:n_front].copy()


@njit(cache=True)
def _rewind(
    clr, margin, D0, cost, dist, nxt, done, mark, stamp, touched, m, seeds, seed_dist,
    delta, via1, via2, length, rev,
):  # fmt: skip
    """Keep the settled cells of distance below ``m``, and the tentative ones
    whose distance came from one of them (as :func:`_rewind_bands`); forget
    every other cell of ``touched`` (those whose distance the search set); give
    each forgotten one its tentative distance and next cell from its kept
    neighbours, and the ``seeds`` theirs. Returns the cells whose distance is
    now set (kept and tentative, each once; the tentative ones last) and the
    tentative ones: the queue to go on from. ``mark`` is stamped with ``stamp`` (a fresh one) to
    count each cell once."""
    n = touched.shape[0]
    out = np.empty(n + seeds.shape[0], dtype=np.int64)
    reset = np.empty(n, dtype=np.int64)
    queued = np.empty(n, dtype=np.int64)
    n_out = 0
    n_reset = 0
    n_queued = 0
    for k in range(n):
        u = touched[k]
        if mark[u] == stamp:
            continue
        mark[u] = stamp
        if done[u] and dist[u] < m:
            out[n_out] = u
            n_out += 1
        elif not done[u] and dist[u] < np.inf:  # tentative: sorted out once all are marked
            queued[n_queued] = u
            n_queued += 1
        else:
            dist[u] = np.inf
            done[u] = False
            nxt[u] = -1
            reset[n_reset] = u
            n_reset += 1
    n_kept = 0
    for k in range(n_queued):  # kept where its distance came from a kept cell (or a seed)
        u = queued[k]
        if _came_from_kept(u, nxt, done):
            queued[n_kept] = u
            n_kept += 1
        else:
            dist[u] = np.inf
            nxt[u] = -1
            reset[n_reset] = u
            n_reset += 1
    front = _front(
        reset[:n_reset], clr, margin, D0, cost, dist, nxt, done, seeds, seed_dist, delta,
        via1, via2, length, rev,
    )  # fmt: skip
    out[n_out : n_out + n_kept] = queued[:n_kept]
    out[n_out + n_kept : n_out + n_kept + len(front)] = front
    total = n_out + n_kept + len(front)
    return out[:total].copy(), out[n_out:total].copy()


@njit(cache=True)
def _rewind_bands(
    clr, margin, D0, cost, dist, nxt, done, mark, stamp, band_head, band_next, band_w,
    queued, m, seeds, seed_dist, delta, via1, via2, length, rev,
):  # fmt: skip
    """:func:`_rewind` of a search in A*'s order, in time for what it forgets:
    its settled cells are listed by distance band (``band_head[0]``,
    ``band_next``; ``band_head[1]`` counts them; bands ``band_w`` wide), so
    only the bands from ``m`` on are read, and its
    tentative cells are those ``queued`` in its heap (each once, not settled).
    Forgets the settled cells of distance ``m`` or more and every tentative
    one whose distance came from one of them, then gives each its tentative
    distance from its kept neighbours, and the seeds theirs. A tentative cell
    whose distance came from a kept cell keeps it: it was the least over the
    settled neighbours, so it is the least over the kept ones, and the move
    from a kept cell is unchanged (the module docstring). Returns the
    tentative cells (the heap to go on from) and how many cells were forgotten."""
    reset = np.empty(1024, dtype=np.int64)
    n_reset = 0
    b0 = int(m / band_w)
    for b in range(max(b0, 0), band_head.shape[1]):
        c = band_head[0, b]
        band_head[0, b] = -1
        band_head[1, b] = 0
        while c >= 0:
            nc = band_next[c]
            if done[c] and dist[c] < m:  # band b0 holds some that stay
                band_next[c] = band_head[0, b]
                band_head[0, b] = c
                band_head[1, b] += 1
            else:
                reset = grown(reset, n_reset)
                mark[c] = stamp
                dist[c] = np.inf
                done[c] = False
                nxt[c] = -1
                reset[n_reset] = c
                n_reset += 1
            c = nc
    kept = np.empty(queued.shape[0], dtype=np.int64)
    n_kept = 0
    for k in range(queued.shape[0]):
        u = queued[k]
        if done[u] or mark[u] == stamp:
            continue
        mark[u] = stamp
        if _came_from_kept(u, nxt, done):
            kept[n_kept] = u
            n_kept += 1
            continue
        reset = grown(reset, n_reset)
        dist[u] = np.inf
        nxt[u] = -1
        reset[n_reset] = u
        n_reset += 1
    front = _front(
        reset[:n_reset], clr, margin, D0, cost, dist, nxt, done, seeds, seed_dist, delta,
        via1, via2, length, rev,
    )  # fmt: skip
    out = np.empty(n_kept + front.shape[0], dtype=np.int64)
    out[:n_kept] = kept[:n_kept]
    out[n_kept:] = front
    return out, n_reset
