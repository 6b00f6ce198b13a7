"""The per-cell arrays of the geodesic searches, pooled per grid size.

A search (:class:`~apf_mujoco.planning.geodesic_field.GeodesicField`) needs,
per cell of its grid, a distance, a next cell, a settled flag and a mark: a
million cells take some 25 MB, and filling fresh memory costs more than a
search in a corridor. So the arrays are pooled per grid size and reused by the
fields of the goals used last; a field whose set is taken by another gives it
back cleared, and starts over when asked again.

A set made after the map's preparation (:meth:`_ScratchPool.reserve`: up to
:data:`_RESERVE_CELLS` cells, filled) is *lazy*: nothing of it is written when it is made,
and the distances are filled (``inf``) a page at a time (:data:`CHUNK` cells),
those of the blocks a corridor search may enter
(:meth:`_Scratch.fill_blocks`) -- the rest of its memory is never touched. The
search reads the distance of a cell only once it is in the corridor (a cell
outside it is passed over first, a blocked one costs ``inf`` and ``inf < x``
holds for no ``x``), its next cell only once it is settled, and the settled
flags and marks start as zeros, which the system gives without writing them.
First-touching fresh memory cost 20-50 ms per 18 MB array on our 2-core VM: a
finer grid's two fresh sets were three quarters of a dense grid's plan.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numba import njit

#: Cells per chunk of a lazy set's distances that are filled at once: a 4 KB page.
CHUNK = 512


@njit(cache=True)
def _fill_chunks(dist, ready, lo, hi):
    """Fill with ``inf`` the chunks of ``dist`` not ``ready`` that overlap the
    cells ``[lo[k], hi[k])``, and mark them ready."""
    n = dist.shape[0]
    for k in range(lo.shape[0]):
        if hi[k] <= lo[k]:
            continue
        for c in range(lo[k] // CHUNK, (hi[k] - 1) // CHUNK + 1):
            if not ready[c]:
                ready[c] = True
                dist[c * CHUNK : min(n, (c + 1) * CHUNK)] = np.inf


@njit(cache=True)
def _block_rows(blocks, nbx, s, nx, ny, W, pad):
    """The padded flat cell ranges ``[lo, hi)`` of the rows of the blocks
    ``blocks`` (``j * nbx + i``, ``s`` cells a side) of a grid of ``nx`` x
    ``ny`` cells padded by ``pad`` (``W`` cells a padded row)."""
    lo = np.empty(blocks.shape[0] * s, dtype=np.int64)
    hi = np.empty(blocks.shape[0] * s, dtype=np.int64)
    m = 0
    for b in blocks:
        i0, j0 = (b % nbx) * s, (b // nbx) * s
        for j in range(j0, min(ny, j0 + s)):
            lo[m] = (j + pad) * W + i0 + pad
            hi[m] = (j + pad) * W + min(nx, i0 + s) + pad
            m += 1
    return lo[:m], hi[:m]


def compile_fills() -> None:
    """Load (or compile) the lazy sets' kernels, on a set of two chunks."""
    s = _Scratch(2 * CHUNK, lazy=True)
    s.fill_cells(np.zeros(1, dtype=np.int64))
    s.fill_blocks(np.zeros(1, dtype=np.int64), 1, 8, (8, 8), 2)
    s.fill_all()


class _Owner(Protocol):
    """What a pool needs of the field holding a set of arrays (a
    :class:`~apf_mujoco.planning.geodesic_field.GeodesicField`)."""

    def _touched(self) -> np.ndarray: ...

    def _release(self) -> None: ...


class _Scratch:
    """The per-cell arrays of one search: distances, next cells, settled flags,
    the marks of the cells asked about (compared with ``stamp``) and the links
    of the distance bands of settled cells."""

    def __init__(self, n: int, lazy: bool = False) -> None:
        """``lazy``: write nothing now (see the module docstring); else fill
        every array now, so that no page is first touched in a search."""
        self.dist = np.empty(n)
        self.nxt = np.empty(n, dtype=np.int64)  # written before it is read
        self.done = np.zeros(n, dtype=np.bool_)
        self.mark = np.zeros(n, dtype=np.int64)
        #: Lazy sets: whether each chunk of :attr:`dist` is filled (``None``: all are).
        self.ready: np.ndarray | None = np.zeros(-(-n // CHUNK), dtype=np.bool_)
        if not lazy:  # every page written now, none first touched in a search
            self.fill_all()
            self.done.fill(False)
            self.mark.fill(0)
        self.stamp = 0
        self.owner: _Owner | None = None
        self._band_next: np.ndarray | None = None
        self._listed: np.ndarray | None = None

    @property
    def band_next(self) -> np.ndarray:
        """A*-order searches (made on first use): the next settled cell of the same
        distance band (written when a cell is settled, read only then)."""
        if self._band_next is None:
            self._band_next = np.full(self.dist.shape[0], -1, dtype=np.int64)
        return self._band_next

    @property
    def listed(self) -> np.ndarray:
        """A*-order searches (made on first use): whether the cell is in the
        search's list of cells whose distance was set (once, even when forgotten
        and set again)."""
        if self._listed is None:
            self._listed = np.full(self.dist.shape[0], False)
        return self._listed

    def fill_all(self) -> None:
        """Fill every distance not filled yet, and the next cells, as a set
        filled when made (a search not kept to a corridor: a seen map's)."""
        if self.ready is not None:
            n = self.dist.shape[0]
            _fill_chunks(self.dist, self.ready, np.zeros(1, np.int64), np.full(1, n, np.int64))
            self.nxt.fill(-1)
            self.ready = None

    def fill_cells(self, cells: np.ndarray) -> None:
        """Fill the distances of the chunks of ``cells`` (padded, flat) not filled yet."""
        if self.ready is not None:
            c = np.asarray(cells, dtype=np.int64)
            _fill_chunks(self.dist, self.ready, c, c + 1)

    def fill_blocks(
        self, blocks: np.ndarray, nbx: int, side: int, shape: tuple[int, int], pad: int
    ) -> None:
        """Fill the distances of the chunks of the blocks ``blocks`` (``j * nbx +
        i``, ``side`` cells a side) of the grid of ``shape`` = (ny, nx) cells
        padded by ``pad`` not filled yet: every cell a corridor of those blocks
        lets a search enter."""
        if self.ready is not None:
            ny, nx = shape
            b = np.asarray(blocks, dtype=np.int64)
            lo, hi = _block_rows(b, nbx, side, nx, ny, nx + 2 * pad, pad)
            _fill_chunks(self.dist, self.ready, lo, hi)

    def clear(self, touched: np.ndarray) -> None:
        """Undo a search that set the distances of ``touched`` (and no others)."""
        self.dist[touched] = np.inf
        self.done[touched] = False
        if self._listed is not None:
            self._listed[touched] = False


#: Cells of search arrays a pool keeps per grid size (some 25 bytes each; 34 in
#: A*-order searches).
_POOL_CELLS = 2_000_000
#: ... of which a map's preparation allocates this many (at least two sets).
_RESERVE_CELLS = 1_000_000


class _ScratchPool:
    """A grid's per-cell arrays, reused by the fields of its goals: a million
    cells take some 25 MB, and filling fresh memory costs more than a search
    in a corridor. The fields of the ``size`` goals used last keep theirs
    (default: as many as :data:`_POOL_CELLS` cells hold, 2 to 16)."""

    def __init__(self, n: int, size: int | None = None) -> None:
        self.n = n
        self.size = size if size is not None else max(2, min(16, _POOL_CELLS // max(n, 1)))
        self.sets: list[_Scratch] = []

    def reserve(self, focused: bool = False) -> None:
        """Allocate and fill the sets now (a map's preparation), not at the
        first searches: two, or as many as :data:`_RESERVE_CELLS` cells hold (a
        small map's goals each get theirs without filling fresh memory in a
        plan); with ``focused`` also their A*-order arrays (``band_next``,
        ``listed``). The sets made later are lazy."""
        while len(self.sets) < min(self.size, max(2, _RESERVE_CELLS // max(self.n, 1))):
            self.sets.append(_Scratch(self.n))
        if focused:
            for s in self.sets:
                s.band_next, s.listed  # noqa: B018 (made now, on first use)

    def acquire(self, field: _Owner) -> _Scratch:
        """A cleared set of arrays for ``field`` (taken from the field used longest ago)."""
        free = [s for s in self.sets if s.owner is None]
        if free:
            s = free[0]
            self.sets.remove(s)
        elif len(self.sets) < self.size:
            s = _Scratch(self.n, lazy=True)
        else:
            s = self.sets.pop(0)
            if s.owner is not None:
                s.clear(s.owner._touched())
                s.owner._release()
        s.owner = field
        self.sets.append(s)
        return s

    def drop(self) -> None:
        """Take every set back from its field (which starts over when asked
        again), so that the arrays are freed with the pool."""
        for s in self.sets:
            if s.owner is not None:
                s.owner._release()
                s.owner = None
        self.sets.clear()

    def used(self, s: _Scratch) -> None:
        """``s`` was used now (the last to be taken back)."""
        self.sets.remove(s)
        self.sets.append(s)


#: Pools of search arrays by grid size (the most recently used last), at most
#: :data:`_POOLS_KEPT` of them: a known map's grid and the finer grids of its
#: narrow passages (:func:`~apf_mujoco.planning.geodesic.finer_way`: 0.05 m and
#: 0.025 m) are used plan after plan, and a pool dropped while its fields keep
#: their arrays frees nothing -- each plan then filled fresh ones (some 90 % of
#: a plan's time on a dense grid).
_POOLS: dict[int, _ScratchPool] = {}
_POOLS_KEPT = 4


def _pool(n: int) -> _ScratchPool:
    """The pool of per-cell search arrays for grids of ``n`` cells, shared by
    every view of that grid size: the known map's cases, and the views a
    replanner makes of its seen map step after step."""
    pool = _POOLS.pop(n, None) or _ScratchPool(n)
    _POOLS[n] = pool  # the most recently used last
    while len(_POOLS) > _POOLS_KEPT:
        _POOLS.pop(next(iter(_POOLS))).drop()
    return pool
