"""The geodesic field of one goal: distances on the grid, searched on demand.

A :class:`GeodesicField` holds one search from the goal over the geodesic grid
(:mod:`apf_mujoco.planning.geodesic_grid`) and answers, for the cells asked
about, their geodesic distance to the goal and the way there, searching only
as far as the question needs (Dijkstra's order,
:mod:`apf_mujoco.planning.grid_search`, kept to a corridor on big known maps,
:mod:`apf_mujoco.planning.corridor`; or A*'s order with a work budget,
:mod:`apf_mujoco.planning.focused_search`). Its per-cell arrays come from the
grid's pool (:mod:`apf_mujoco.planning.search_arrays`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from apf_mujoco.planning import kernel_mode
from apf_mujoco.planning.corridor import CoarseGraph, Corridor, FreeCells
from apf_mujoco.planning.focused_search import _focused_search, _rekey
from apf_mujoco.planning.geodesic_grid import _MOVES, _PAD, _move_tables, _near_cells
from apf_mujoco.planning.grid_search import _SLOTS, _search
from apf_mujoco.planning.search_arrays import _Scratch, _ScratchPool
from apf_mujoco.planning.search_update import (
    _change_radius,
    _changed_cells,
    _rewind,
    _rewind_bands,
    reverse_moves,
)
from apf_mujoco.planning.world import WorldView

if TYPE_CHECKING:
    from apf_mujoco.planning.seen_grid import SeenGrid

#: A moved A*-order search that would forget more settled cells than this
#: starts over instead: forgetting costs some 0.1-0.2 us a cell (each is given
#: a distance anew from its kept neighbours), so it would bound no step (a
#: 100 m dense grid, searched through for a way it does not have, forgot a
#: million cells in 0.1 s); clearing them costs a few ns each, and the new
#: search goes on under the per-step budget.
REWIND_MAX_CELLS = 50_000

#: Width (m) of the distance bands of an A*-order search's settled cells.
_BAND = 1.0

#: The fewest entries the bucket queue's lists are grown to (:meth:`GeodesicField.settle`).
_MIN_ENTRIES = 16_384

#: The piece labels and corridor of a search without a corridor (never read).
_NO_CORRIDOR = (np.zeros(1, dtype=np.int32), np.zeros(1, dtype=np.bool_))


class GeodesicField:
    """Geodesic distances to ``goal`` on a grid of cell size ``h``, and each
    cell's next cell towards it, found on demand: :meth:`settle` goes on with one
    search from the goal, stopped as soon as the cells asked about are settled
    and resumed by the next question, so a question costs the cells nearer the
    goal than those asked about, not the whole map. ``clearance`` is the C-space
    clearance of each cell centre (capped at ``D0``); cells below ``margin`` are
    not free.

    Cells are numbered row by row, ``j * nx + i`` (``free`` is ``(ny, nx)``).
    """

    def __init__(
        self,
        goal: np.ndarray,
        h: float,
        margin: float,
        D0: float,
        cost: float,
        clearance: np.ndarray,
        seeds: np.ndarray,
        seed_dist: np.ndarray,
        graph: CoarseGraph | None = None,
        pool: _ScratchPool | None = None,
        focused: bool = False,
        tube: bool = False,
    ) -> None:
        """``clearance``: of the cell centres, padded by ``_PAD`` cells of ``-inf``
        (:func:`~apf_mujoco.planning.geodesic_grid._clearance_grid`); ``seeds``:
        the cells that see the goal, at ``seed_dist``; ``D0``, ``cost``: the cost
        factor (:func:`~apf_mujoco.planning.geodesic_grid._cost_factor`);
        ``graph``: the map's :class:`~apf_mujoco.planning.corridor.CoarseGraph`
        of this grid, to keep each search to a corridor (``None``: the whole grid);
        ``pool``: the grid's per-cell arrays, shared by the fields of its goals;
        ``focused``: search in A*'s order towards the cells asked about
        (:func:`~apf_mujoco.planning.focused_search._focused_search`: the same
        distances, fewer cells where the way is mostly open); ``tube``: the
        corridor is a tube round the taut coarse way
        (:class:`~apf_mujoco.planning.corridor.Corridor`)."""
        self.goal, self.h, self.margin = goal, h, margin
        self._D0, self._cost = float(D0), float(cost)
        self._clr = clearance
        self._clr_flat = clearance.ravel()
        self._W = W = clearance.shape[1]
        self.shape = (clearance.shape[0] - 2 * _PAD, W - 2 * _PAD)
        self._tables = _move_tables(W, h, _MOVES)
        self._reverse = reverse_moves(self._tables[0])
        self._seeds = self._padded(seeds)
        self._seed_dist = np.asarray(seed_dist, dtype=np.float64)
        self.corridor: Corridor | None = None
        if graph is not None:
            pieces = graph.label[self._seeds]
            ok = pieces >= 0
            centres = graph.centres[pieces[ok]]
            # the seeds' pieces, at the way through their nearest seed cell
            d = self._seed_dist[ok] + np.hypot(*(centres - self.centres(seeds[ok])).T)
            free = FreeCells(self._clr_flat, W, _PAD, float(margin)) if tube else None
            self.corridor = Corridor(graph, pieces[ok].astype(np.int64), d, free)
        self.focused = bool(focused) and graph is None
        #: Focused searches: cells the search may still settle before it stops
        #: for now (``None``: no budget), and whether it stopped so, unfinished
        #: (asked again, it goes on where it stopped).
        self.budget: int | None = None
        self.exhausted = False
        self._pool = pool if pool is not None else _ScratchPool(self._clr_flat.shape[0])
        self._scratch: _Scratch | None = None
        #: The corridor (its ``allowed`` array) whose blocks the set's distances are filled for.
        self._filled_for: np.ndarray | None = None
        self._e_node = np.zeros(0, dtype=np.int64)
        self._state = np.zeros(3, dtype=np.int64)
        #: Cells settled by this field's searches, restarts and rebases included
        #: (the work done: for tests and benchmarks).
        self.work = 0
        #: Focused searches: the cells the last :meth:`rebase` forgot and gave a
        #: tentative distance anew (for tests and benchmarks).
        self.rewound = 0
        #: A seen map's grid this search moves on with
        #: (:func:`~apf_mujoco.planning.geodesic_way.field_on`; else ``None``).
        self.seen_grid: SeenGrid | None = None

    def _arrays(self) -> _Scratch:
        """The per-cell arrays of this search, from the grid's pool; taken back
        from another goal's field (which then starts over when asked again), the
        search starts over from the seeds."""
        s = self._scratch
        if s is None or s.owner is not self:
            s = self._scratch = self._pool.acquire(self)
            self._filled_for = None
            if self.corridor is None:
                s.fill_all()
            else:  # a lazy set: the seeds' distances now, the corridor's when searched
                s.fill_cells(self._seeds)
            self._start()
        elif self._pool.sets[-1] is not s:
            self._pool.used(s)
        return s

    def _release(self) -> None:
        """Give the per-cell arrays back (another field took them), and the queue
        with them: the next question starts the search over."""
        self._scratch = None
        self._e_node = np.zeros(0, dtype=np.int64)
        self._e_next = self._hk = self._hv = None
        self._state = np.zeros(3, dtype=np.int64)

    def _touched(self) -> np.ndarray:
        """Every cell whose distance this search has set (the queue's entries)."""
        return self._e_node[: self._state[1]]

    def _reset(self) -> None:
        """Nothing settled any more (this field holds its arrays): the seeds in the queue."""
        self._scratch.clear(self._touched())
        self._start()

    def _start(self) -> None:
        s = self._scratch
        h = self.h
        p = self._seeds
        np.minimum.at(s.dist, p, self._seed_dist)
        s.nxt[p] = -1
        p = np.unique(p)
        self._settled = 0
        if self.focused:
            self._box = np.full(4, np.nan)  # keyed for the first targets asked about
            self._band_head = np.full((2, 64), -1, dtype=np.int64)  # lists, counts
            self._band_head[1] = 0
            cap = max(1024, 8 * len(p))
            self._hk = np.zeros(cap)
            self._hv = np.zeros(cap, dtype=np.int64)
            self._hv[: len(p)] = p
            self._e_node = np.empty(cap, dtype=np.int64)
            self._e_node[: len(p)] = p
            s.listed[p] = True
            self._state = np.array([len(p), len(p), 0], dtype=np.int64)
            return
        cur = int(s.dist[p].min() / h)
        slots = np.minimum(s.dist[p] / h, cur + _SLOTS - 1).astype(np.int64) % _SLOTS
        self._head = np.full(_SLOTS, -1, dtype=np.int64)
        cap = max(1024, 8 * len(p))
        self._e_node = np.empty(cap, dtype=np.int64)
        self._e_next = np.empty(cap, dtype=np.int64)
        for k, (c, slot) in enumerate(zip(p, slots, strict=True)):
            self._e_node[k] = c
            self._e_next[k] = self._head[slot]
            self._head[slot] = k
        self._state = np.array([cur, len(p), len(p)], dtype=np.int64)

    def rebase(self, clearance: np.ndarray, seeds: np.ndarray, seed_dist: np.ndarray) -> None:
        """Move this search onto a changed map of the same grid (``clearance``,
        ``seeds`` and ``seed_dist`` as in the constructor): the cells the change
        leaves exact keep their distances, the rest are searched again when
        asked (:mod:`apf_mujoco.planning.search_update`). A search whose seeds
        changed (the change is at the goal) starts over."""
        if clearance.shape != self._clr.shape:
            raise ValueError(f"rebase: a grid of shape {clearance.shape}, not {self._clr.shape}")
        cells = _changed_cells(self._clr_flat, clearance.ravel())
        self.rebase_cells(clearance, cells, seeds, seed_dist)

    def rebase_cells(
        self,
        clearance: np.ndarray,
        cells: np.ndarray,
        seeds: np.ndarray,
        seed_dist: np.ndarray,
    ) -> None:
        """:meth:`rebase` when the changed ``cells`` (padded, flat) are known
        (raised or lowered clearances alike); ``clearance`` may be this search's
        own grid, changed in place."""
        if self.corridor is not None:
            raise ValueError("rebase: a search kept to a corridor (known maps) has no changed map")
        if clearance.shape != self._clr.shape:
            raise ValueError(f"rebase: a grid of shape {clearance.shape}, not {self._clr.shape}")
        self._clr = clearance
        self._clr_flat = clearance.ravel()
        padded = self._padded(seeds)
        seed_dist = np.asarray(seed_dist, dtype=np.float64)
        same_seeds = np.array_equal(padded, self._seeds) and np.array_equal(
            seed_dist, self._seed_dist
        )
        self._seeds, self._seed_dist = padded, seed_dist
        s = self._scratch
        if s is None or s.owner is not self:
            return  # holds no search: the next question starts one
        if not same_seeds:
            self._reset()
            return
        off = np.hypot(*(self.centres(seeds) - self.goal).T) - seed_dist
        slack = max(0.0, float(off.max(initial=0.0))) + 1e-9
        frontier, box = self._frontier()
        m = _change_radius(
            np.asarray(cells, dtype=np.int64), self._clr_flat, s.dist, s.done, self._W,
            _PAD, self.h, float(self.goal[0]), float(self.goal[1]), slack, frontier, box,
        )  # fmt: skip
        if m == math.inf:
            return
        delta, via1, via2, length = self._tables
        s.stamp += 1
        if self.focused:  # the settled cells by distance band: only those past m are read
            if int(self._band_head[1, max(int(m / _BAND), 0) :].sum()) > REWIND_MAX_CELLS:
                self.rewound = 0
                self._reset()  # clearing is cheaper than forgetting cell by cell
                return
            front, self.rewound = _rewind_bands(
                self._clr_flat, self.margin, self._D0, self._cost, s.dist, s.nxt, s.done,
                s.mark, s.stamp, self._band_head, s.band_next, _BAND, self._hv[: self._state[0]],
                m, self._seeds, self._seed_dist, delta, via1, via2, length, self._reverse,
            )  # fmt: skip
            self._requeue(front)
            return
        touched, front = _rewind(
            self._clr_flat, self.margin, self._D0, self._cost, s.dist, s.nxt, s.done, s.mark,
            s.stamp, self._touched(), m, self._seeds, self._seed_dist, delta, via1, via2,
            length, self._reverse,
        )  # fmt: skip
        self._queue(touched, front)

    def _frontier(self) -> tuple[float, np.ndarray]:
        """The least key of the queue and the targets' box it is keyed for (NaN:
        Dijkstra's order, keyed by distance; then the start of its bucket): no
        cell the search has not settled is nearer the goal than that, less the
        key's bound on to the box (:func:`_change_radius`). ``inf`` when the
        queue is empty (every cell the search reaches is settled); ``-inf``
        when its keys are not computed yet (moved on, not asked since)."""
        if self.focused:
            if self._state[0] == 0:
                return math.inf, self._box
            if np.isnan(self._box).any():
                return -math.inf, self._box
            return float(self._hk[0]), self._box
        if self._state[2] == 0:
            return math.inf, np.full(4, np.nan)
        return float(self._state[0]) * self.h, np.full(4, np.nan)

    def _requeue(self, front: np.ndarray) -> None:
        """The heap of an A*-order search after :func:`_rewind_bands`: its tentative
        cells ``front``. The cells whose distance was ever set stay listed, once
        (a forgotten one is not listed again when it is touched again)."""
        self._box = np.full(4, np.nan)  # keyed for the next targets asked about
        self._hk = np.zeros(max(1024, 2 * len(front)))
        self._hv = np.zeros(len(self._hk), dtype=np.int64)
        self._hv[: len(front)] = front
        self._state[0] = len(front)

    def _queue(self, touched: np.ndarray, front: np.ndarray) -> None:
        """The bucket queue of a search in Dijkstra's order whose set distances are
        those of ``touched``, ``front`` (its last cells) the tentative ones:
        settled cells are the rest."""
        s = self._scratch
        cap = max(1024, 2 * len(touched))
        self._e_node = np.empty(cap, dtype=np.int64)
        self._e_node[: len(touched)] = touched
        self._e_next = np.empty(cap, dtype=np.int64)
        self._head = np.full(_SLOTS, -1, dtype=np.int64)
        h = self.h
        cur = int(s.dist[front].min() / h) if len(front) else 0
        first = len(touched) - len(front)
        for k in range(first, len(touched)):
            c = touched[k]
            slot = min(int(s.dist[c] / h), cur + _SLOTS - 1) % _SLOTS
            self._e_next[k] = self._head[slot]
            self._head[slot] = k
        self._state = np.array([cur, len(touched), len(front)], dtype=np.int64)

    def focus(self, cells: np.ndarray) -> None:
        """Widen the corridor to hold the ways from ``cells`` to the goal; the
        search begins anew when it had settled cells in a narrower one (a no-op
        without a corridor, or when it holds them already)."""
        if self.corridor is None:
            return
        pieces = self.corridor.graph.pieces_of(self._padded(cells))
        if self.corridor.covers(pieces):
            return
        self.corridor.widen(pieces)
        if self._scratch is not None and self._scratch.owner is self and self._settled:
            self._reset()

    @property
    def settings(self) -> tuple[float, float, float, float]:
        """What the distances are measured with: cell size, free margin, ``D0``
        and the clearance cost."""
        return (self.h, self.margin, self._D0, self._cost)

    @property
    def seeds(self) -> tuple[np.ndarray, np.ndarray]:
        """The cells that see the goal (numbered as :meth:`centres` takes them) and
        their distances: what the search starts from."""
        return self._unpadded(self._seeds), self._seed_dist

    @property
    def clearance(self) -> np.ndarray:
        """The C-space clearance of each cell centre, ``(ny, nx)`` (capped at ``D0``)."""
        return self._clr[_PAD:-_PAD, _PAD:-_PAD]

    @property
    def free(self) -> np.ndarray:
        """Which cells are free (clearance >= ``margin``), ``(ny, nx)``."""
        return self.clearance >= self.margin

    @property
    def settled(self) -> int:
        """How many cells are settled so far (the work done: for the benchmarks)."""
        if self._scratch is None or self._scratch.owner is not self:
            return 0
        return self._settled

    @property
    def tentative(self) -> int:
        """How many cells have a distance the search has not settled yet (its queue)."""
        s = self._scratch
        if s is None or s.owner is not self:
            return 0
        t = np.unique(self._touched())
        return int(np.count_nonzero(np.isfinite(s.dist[t]) & ~s.done[t]))

    def _padded(self, cells: np.ndarray) -> np.ndarray:
        j, i = np.divmod(np.asarray(cells, dtype=np.int64), self.shape[1])
        return (j + _PAD) * self._W + i + _PAD

    def _unpadded(self, p: np.ndarray) -> np.ndarray:
        j, i = np.divmod(np.asarray(p, dtype=np.int64), self._W)
        return (j - _PAD) * self.shape[1] + i - _PAD

    def centres(self, cells: np.ndarray) -> np.ndarray:
        """The centres (m) of the cells numbered ``cells``."""
        nx = self.shape[1]
        j, i = np.divmod(np.asarray(cells, dtype=np.int64), nx)
        return np.column_stack([(i + 0.5) * self.h, (j + 0.5) * self.h])

    def settle(self, cells: np.ndarray, *, bound: float = math.inf, allowed: int = 0) -> None:
        """Search on until at most ``allowed`` of ``cells`` are unsettled, or every
        unsettled one is farther than ``bound`` from the goal, or none is reachable."""
        cells = np.unique(np.asarray(cells, dtype=np.int64))
        if len(cells) == 0:
            return
        kernel_mode.poll()
        self.focus(cells)
        sc = self._arrays()
        targets = self._padded(cells)
        if int(np.count_nonzero(~sc.done[targets])) <= allowed:
            return
        sc.stamp += 1
        if self.focused:
            n = self._settle_focused(sc, targets, allowed, bound)
            self._settled += n
            self.work += n
            return
        delta, via1, via2, length = self._tables
        if self.corridor is None:
            piece, corridor = _NO_CORRIDOR
        else:
            piece, corridor = self.corridor.graph.label, self.corridor.allowed
            self._fill_corridor(sc)
        full = True
        while full:  # (the entry lists given more room each time they ran out)
            settled, full = _search(
                self._clr_flat, self.margin, self._D0, self._cost, sc.dist, sc.nxt, sc.done,
                self._head, self._e_node, self._e_next, self._state, delta, via1, via2, length,
                self.h, sc.mark, sc.stamp, targets, allowed, float(bound),
                self.corridor is not None, piece, corridor,
            )  # fmt: skip
            self._settled += int(settled)
            self.work += int(settled)
            if full:
                self._more_entries(len(delta))
                sc.stamp += 1  # (the targets are marked anew)
        if self.corridor is not None and self.corridor.tube and self._state[2] == 0:
            self._leave_a_cut_tube(cells, targets, bound, allowed)

    def _more_entries(self, moves: int) -> None:
        """Room in the bucket queue's entry lists for some four times the entries in
        use (at least a cell's ``moves`` more): their first entries kept."""
        n = int(self._state[1])
        cap = max(4 * n, n + moves, _MIN_ENTRIES)
        self._e_node = _grown_to(self._e_node, n, cap)
        self._e_next = _grown_to(self._e_next, n, cap)

    def _fill_corridor(self, sc: _Scratch) -> None:
        """Fill the distances of the blocks of the corridor's pieces in a lazy
        set (:mod:`~apf_mujoco.planning.search_arrays`), once per corridor."""
        assert self.corridor is not None
        allowed = self.corridor.allowed
        if sc.ready is None or self._filled_for is allowed:  # (a set filled whole)
            return
        g = self.corridor.graph
        blocks = np.unique(g.piece_blocks[allowed])
        sc.fill_blocks(blocks, g.blocks_shape[0], g.block, self.shape, _PAD)
        self._filled_for = allowed

    def _leave_a_cut_tube(self, cells: np.ndarray, targets, bound: float, allowed: int) -> None:
        """The search ran out of cells in the tube with targets still unsettled
        that the coarse graph joins to the goal: the tube is cut (its taut line
        crossed cells the fine moves do not join), so search again in the
        slack's corridor (:meth:`~apf_mujoco.planning.corridor.Corridor.fall_back`)."""
        assert self.corridor is not None
        sc = self._arrays()
        left = targets[~sc.done[targets]]
        if len(left) <= allowed:
            return
        pieces = self.corridor.graph.label[left]
        if not self.corridor.reachable(pieces[pieces >= 0]):
            return
        self.corridor.fall_back()
        self._reset()
        self.settle(cells, bound=bound, allowed=allowed)

    def _settle_focused(self, sc: _Scratch, targets: np.ndarray, allowed: int, bound) -> int:
        """:meth:`settle` by
        :func:`~apf_mujoco.planning.focused_search._focused_search`, keyed towards
        ``targets``."""
        cx, cy = self.centres(self._unpadded(targets)).T
        box = np.array([cx.min(), cy.min(), cx.max(), cy.max()])
        size = int(self._state[0])
        if not np.array_equal(box, self._box):
            self._box = box
            _rekey(self._hk, self._hv, size, sc.dist, self._W, _PAD, self.h, box)
        delta, via1, via2, length = self._tables
        settled, full = 0, True
        while full:  # (its arrays given more room each time they ran out)
            budget = -1 if self.budget is None else self.budget - settled
            n, full = _focused_search(
                self._clr_flat, self.margin, self._D0, self._cost, sc.dist, sc.nxt, sc.done,
                self._hk, self._hv, self._state, self._e_node, delta, via1, via2, length,
                self.h, self._W, _PAD, sc.mark, sc.stamp, targets, allowed, float(bound), box,
                budget, self._band_head, sc.band_next, _BAND, sc.listed,
            )  # fmt: skip
            settled += int(n)
            if full:
                self._more_room_focused(sc, len(delta))
                sc.stamp += 1  # (the targets are marked anew)
        if self.budget is not None:
            self.budget -= int(settled)
            if self.budget <= 0 and int(np.count_nonzero(~sc.done[targets])) > allowed:
                self.exhausted = self._state[0] > 0 and self._hk[0] <= bound
        return int(settled)

    def _more_room_focused(self, sc: _Scratch, moves: int) -> None:
        """Room in an A*-order search's heap and list of touched cells for some four
        times their entries (at least a cell's ``moves`` more), and distance bands
        up to twice the next cell's: their entries kept."""
        size, n = int(self._state[0]), int(self._state[1])
        if size + moves > min(len(self._hk), len(self._hv)):
            cap = max(4 * size, size + moves, _MIN_ENTRIES)
            self._hk = _grown_to(self._hk, size, cap)
            self._hv = _grown_to(self._hv, size, cap)
        if n + moves > len(self._e_node):
            self._e_node = _grown_to(self._e_node, n, max(4 * n, n + moves, _MIN_ENTRIES))
        bands = self._band_head.shape[1]
        b = int(sc.dist[self._hv[0]] / _BAND) if size else 0
        if b >= bands:
            more = np.full((2, 2 * b + 2), -1, dtype=np.int64)
            more[1] = 0
            more[:, :bands] = self._band_head
            self._band_head = more

    def distances(self, cells: np.ndarray) -> np.ndarray:
        """The geodesic distance of each cell to the goal where it is settled,
        else ``inf`` (:meth:`settle` them first)."""
        sc = self._arrays()
        p = self._padded(cells)
        return np.where(sc.done[p], sc.dist[p], np.inf)

    def entry(self, world: WorldView, q: np.ndarray) -> int:
        """The cell through which ``q`` joins the grid: of the free cells ``q``
        reaches in a straight line, the one with the shortest way on; -1 if none."""
        reach = 2.5 * self.h + max(0.0, self.margin - world.clearance(q))
        qx, qy = float(q[0]), float(q[1])
        cells, d = _near_cells(
            qx, qy, reach, self._clr, _PAD, self.margin, self.h, world.kernel, 0.0
        )
        if len(cells) == 0:
            return -1
        self.settle(cells, allowed=len(np.unique(cells)) - 1)  # the first one reached
        total = d + self.distances(cells)
        best = float(total.min())
        if math.isfinite(best) and not self.exhausted:  # then every one that may beat it
            self.settle(cells, bound=best)
            total = d + self.distances(cells)
        if self.exhausted:
            return -1
        k = int(np.argmin(total))
        return int(cells[k]) if math.isfinite(total[k]) else -1

    def cells_to_goal(self, c: int) -> np.ndarray:
        """The cells from the settled cell ``c`` to the goal, one move apart."""
        nxt = self._arrays().nxt
        p = int(self._padded(np.array([c]))[0])
        return self._unpadded(_chain(nxt, p))


def _grown_to(a: np.ndarray, n: int, cap: int) -> np.ndarray:
    """A new array of ``cap`` entries of ``a``'s type holding its first ``n``
    (:func:`~apf_mujoco.planning.binary_heap.with_room` in Python: that kernel,
    called from here, would be compiled for each array type in a timed plan)."""
    b = np.empty(cap, dtype=a.dtype)
    b[:n] = a[:n]
    return b


@njit(cache=True)
def _chain(nxt, p):
    """``p``, ``nxt[p]``, ``nxt[nxt[p]]``, ... up to the cell whose ``nxt`` is negative."""
    n = 1
    c = p
    while nxt[c] >= 0:
        c = nxt[c]
        n += 1
    out = np.empty(n, dtype=np.int64)
    c = p
    for k in range(n):
        out[k] = c
        c = nxt[c]
    return out
