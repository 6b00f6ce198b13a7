"""Dijkstra's search from the goal over the geodesic grid, in a bucket queue.

The search runs on demand
(:class:`~apf_mujoco.planning.geodesic_field.GeodesicField`): it stops as soon
as the cells asked about are settled and is resumed by the next question,
settling the cells in the order one search would. Settling a cell
(:func:`_settle`) and the cost of its 16 moves
(:mod:`apf_mujoco.planning.geodesic_grid`) are shared with the search in A*'s
order (:mod:`apf_mujoco.planning.focused_search`).
"""

from __future__ import annotations

from numba import njit

from apf_mujoco.planning.geodesic_grid import _cost_factor, _move_cost


@njit(cache=True, inline="always")
def _mark_targets(targets, done, mark, stamp):
    """Mark the unsettled ``targets`` with ``stamp``; how many there are."""
    left = 0
    for t in targets:
        if not done[t] and mark[t] != stamp:
            mark[t] = stamp
            left += 1
    return left


@njit(cache=True, inline="always")
def _settle(c, clr, D0, cost, dist, done, mark, stamp, settled, left):
    """Settle the unsettled cell ``c``: the count of cells ``settled`` and of
    targets (marked ``stamp``) ``left`` after it, and what its moves start
    from: its distance to the goal and its cost factor."""
    done[c] = True
    if mark[c] == stamp:
        left -= 1
    return settled + 1, left, dist[c], _cost_factor(clr[c], D0, cost)


#: Slots of the bucket queue's ring: a move spans at most 5 buckets (see
#: :func:`_search`). A power of two: a bucket's slot is ``b & _SLOT_MASK``.
_SLOTS = 8
_SLOT_MASK = _SLOTS - 1


@njit(cache=True)
def _search(
    clr, margin, D0, cost, dist, nxt, done, head, e_node, e_next, state, delta, via1, via2,
    length, h, mark, stamp, targets, allowed, bound, in_corridor, piece, corridor,
):  # fmt: skip
    """Go on with Dijkstra's search from the goal until at most ``allowed`` of
    the ``targets`` (padded cells) are unsettled, or every cell within ``bound``
    of the goal is settled, or nothing is left. A settled cell's ``dist`` is its
    geodesic distance to the goal and ``nxt`` the cell one move closer; a
    search stopped and resumed settles the cells in the order one search would.

    A cell is free where its clearance ``clr`` (padded, flat) is at least
    ``margin``; a move costs its length times the mean :func:`_cost_factor` of its
    two cells (>= 1); a diagonal or knight's move needs the cells it passes
    through free as well. With ``in_corridor``, only cells whose ``piece`` is
    in the ``corridor`` (:mod:`apf_mujoco.planning.corridor`) are entered.
    The queue is a ring of buckets of width ``h``, the least move cost: a move
    from a cell of bucket b lands in bucket b + 1 or later, so the cells of one
    bucket cannot improve each other and settling bucket after bucket is exact.
    A move costs at most ``0.5 h sqrt(5) * 4 < 5 h``: it spans at most 5 buckets.
    ``state`` holds [current bucket, entries in use, live entries]. Returns how
    many cells it settled and whether it stopped because the entry lists
    ``e_node``, ``e_next`` had no room left for a cell's moves: then the caller
    gives them more room and calls again with a new ``stamp``, and the search
    goes on as one search would. The lists are never grown in here: a call that
    may allocate in the search's loop keeps the compiler from holding the loop's
    arrays in registers (it cost the search some 1.5 x its time per cell)."""
    cur, n_entries, live = state[0], state[1], state[2]
    left = _mark_targets(targets, done, mark, stamp)
    settled = 0
    n_moves = delta.shape[0]
    room = min(e_node.shape[0], e_next.shape[0]) - n_moves  # the last entry a cell may start at
    full = False
    while live > 0 and left > allowed and cur * h <= bound:
        slot = cur & _SLOT_MASK
        e = head[slot]
        head[slot] = -1
        while e >= 0 and left > allowed:
            if n_entries > room:
                full = True
                break
            c = e_node[e]
            e = e_next[e]
            live -= 1
            if done[c]:
                continue
            settled, left, d, fc = _settle(c, clr, D0, cost, dist, done, mark, stamp, settled, left)
            for mv in range(n_moves):
                cc = c + delta[mv]
                if done[cc] or (in_corridor and not corridor[piece[cc]]):
                    continue
                nd = d + _move_cost(
                    clr, margin, D0, cost, c, cc, via1[mv], via2[mv], length[mv], fc
                )
                if nd < dist[cc]:
                    dist[cc] = nd
                    nxt[cc] = c
                    b = max(int(nd / h), cur + 1)
                    s2 = b & _SLOT_MASK
                    e_node[n_entries] = cc
                    e_next[n_entries] = head[s2]
                    head[s2] = n_entries
                    n_entries += 1
                    live += 1
        if e >= 0:  # stopped inside the bucket: keep the rest of it for later
            head[slot] = e
            break
        cur += 1
    state[0], state[1], state[2] = cur, n_entries, live
    return settled, full
