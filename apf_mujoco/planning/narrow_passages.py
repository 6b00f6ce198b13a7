"""Passages narrower than the geodesic grid's cell, found when a map is prepared.

The geodesic escape of the rules ``ours`` (:mod:`apf_mujoco.planning.geodesic`)
searches a grid of ``tuning.geodesic_cell`` cells; where the free C-space joins
two places through a passage no cell centre falls in (a one-cell squeeze of a
dense grid: 0.05 m once the robot's radius is taken off), the grid does not
join them, and :func:`~apf_mujoco.planning.geodesic.finer_way` searches again
on grids of half, then a quarter, the cell (:func:`finer_tunings`). Those finer
grids depend only on the map, yet until now the first plan that needed one
built it: a one-off 0.1-0.3 s charged to one plan on a known map, and to one
control step of a partially known world.

:func:`grid_splits_free_space` tells, once per map, whether a grid cuts the
free C-space: it labels the components of the grid (the coarse graph's pieces,
:mod:`apf_mujoco.planning.corridor`, which connect exactly as the free cells
do) and finds the component of the exact free C-space
(:meth:`~apf_mujoco.planning.world.WorldView.free_space`) of one cell of each.
Two grid components in one free-space component: some way between them is
narrower than the cell. :func:`prepare_finer_grids`, called by the map's
preparation, then builds the finer grids :func:`finer_way` will search (on
big maps the first level only), so that no plan and no control step pays for
them. A passage the test misses (a pocket with no free cell at all, or two
pieces joined only at a block corner), or one that needs a grid finer than
those built, is found by :func:`finer_way`, which builds its grid on first use
as before.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import replace

import numpy as np
import shapely
from numba import njit
from shapely.geometry import MultiPolygon

from apf_mujoco.planning.geodesic_grid import _PAD, _grid_shape, clearance_grid
from apf_mujoco.planning.geodesic_way import map_graph
from apf_mujoco.planning.inflation import preferred_clearance
from apf_mujoco.planning.scenario import Params, Tuning
from apf_mujoco.planning.world import WorldView, map_is_known, merge_for

__all__ = [
    "FINER_MAX_CELLS",
    "FINER_OFFSET",
    "FINEST_CELL",
    "LEAST_PIECES",
    "finer_tunings",
    "grid_splits_free_space",
    "prepare_finer_grids",
]

#: :func:`finer_tunings`: the finest cell (m) tried, and the clearance its cells need
#: (at most ``tuning.min_wall_offset``), as a fraction of the cell: a passage of
#: C-space width ``w`` is resolved by cells of about ``w / 1.5`` or finer.
FINEST_CELL = 0.025
FINER_OFFSET = 0.25
#: :func:`finer_tunings`: the most cells a finer grid may have (``tuning.geodesic_max_cells``
#: if more): 0.05 m cells in a 100 m world, 0.1 m in a 200 m one.
FINER_MAX_CELLS = 4_000_000


def finer_tunings(world: WorldView, tuning: Tuning) -> Iterator[Tuning]:
    """The tunings of the finer grids of ``world``, coarsest first: cells of half,
    a quarter, ... ``tuning``'s (down to :data:`FINEST_CELL`, and to the finest
    cell that keeps :data:`FINER_MAX_CELLS`), whose cells need a clearance of
    :data:`FINER_OFFSET` cells (at most ``tuning.min_wall_offset``)."""
    W, H = world.size
    h = _grid_shape(world, tuning)[0]
    cells = max(tuning.geodesic_max_cells, FINER_MAX_CELLS)
    finest = max(FINEST_CELL, math.sqrt(W * H / cells))
    while h > finest * 1.25:
        h = max(0.5 * h, finest)
        offset = min(tuning.min_wall_offset, FINER_OFFSET * h)
        yield replace(tuning, geodesic_cell=h, geodesic_max_cells=cells, min_wall_offset=offset)


@njit(cache=True)
def _component_cells(indptr, indices, label, least):
    """The components of the coarse graph (CSR ``indptr``, ``indices``) of at
    least ``least`` pieces and, for each, the first cell (padded, flat) of
    ``label`` (the piece of every cell, -1 where not free) that lies in it."""
    n = indptr.shape[0] - 1
    comp = np.full(n, -1, dtype=np.int64)
    big = np.zeros(n, dtype=np.bool_)
    stack = np.empty(n, dtype=np.int64)
    m = 0
    for s in range(n):
        if comp[s] >= 0:
            continue
        comp[s] = m
        top = 1
        stack[0] = s
        size = 0
        while top > 0:
            top -= 1
            v = stack[top]
            size += 1
            for e in range(indptr[v], indptr[v + 1]):
                u = indices[e]
                if comp[u] < 0:
                    comp[u] = m
                    stack[top] = u
                    top += 1
        big[m] = size >= least
        m += 1
    first = np.full(m, -1, dtype=np.int64)
    left = 0
    for k in range(m):
        left += big[k]
    for c in range(label.shape[0]):
        if left == 0:
            break
        p = label[c]
        if p >= 0 and big[comp[p]] and first[comp[p]] < 0:
            first[comp[p]] = c
            left -= 1
    return first[first >= 0]


#: :func:`grid_splits_free_space` counts the grid's components of at least this
#: many pieces of the coarse graph (blocks of 8 x 8 cells): a pocket of a few
#: blocks, joined to the rest through a gap narrower than the cell, needs
#: no finer grid before a plan starts or ends in it (:func:`finer_way` builds
#: one then).
LEAST_PIECES = 8


def _grid_key(world: WorldView, params: Params, tuning: Tuning) -> tuple:
    """What a grid of ``tuning`` on ``world`` depends on (its cell, the clearance
    its costs keep, the least its cells need, the free space's merge): the key of
    the memos of this module."""
    h = _grid_shape(world, tuning)[0]
    return (h, preferred_clearance(params, tuning), tuning.min_wall_offset, merge_for(tuning.rules))


def grid_splits_free_space(world: WorldView, params: Params, tuning: Tuning) -> bool:
    """Whether the geodesic grid of ``tuning`` splits a component of ``world``'s
    free C-space into two or more components of at least :data:`LEAST_PIECES`
    pieces: some passage of the map between places of some size is narrower
    than the grid resolves (see the module docstring). Memoised on the view,
    as the grid's coarse graph it builds (every plan on the view uses it), so
    that a view prepared again (each :func:`~apf_mujoco.planning.planners.plan`
    prepares its view) costs nothing."""
    h, nx, _ = _grid_shape(world, tuning)
    merge = merge_for(tuning.rules)
    key = _grid_key(world, params, tuning)
    memo = world.memo("grid_splits")
    if key in memo:
        return memo[key]
    graph = map_graph(world, params, tuning)
    first = _component_cells(graph.indptr, graph.indices, graph.label, LEAST_PIECES)
    split = False
    if len(first) >= 2:
        j, i = np.divmod(first, nx + 2 * _PAD)
        points = shapely.points((i - _PAD + 0.5) * h, (j - _PAD + 0.5) * h)
        free = world.free_space(0.0, merge=merge)
        parts = list(free.geoms) if isinstance(free, MultiPolygon) else [free]
        which, part = shapely.STRtree(parts).query(points, predicate="intersects")
        _, once = np.unique(which, return_index=True)  # a point on two parts' shared vertex
        split = bool(len(np.unique(part[once])) < len(once))
    memo[key] = split
    return split


def prepare_finer_grids(world: WorldView, params: Params, tuning: Tuning) -> int:
    """Build the finer grids :func:`~apf_mujoco.planning.geodesic.finer_way` will
    search on ``world`` (a known map, rules ``ours``, ``finer_grid`` on) -- each
    one's clearances and coarse graph -- while the grid before it splits the
    free C-space (:func:`grid_splits_free_space`): the first finer level, and
    the next ones only while they hold at most ``tuning.geodesic_max_cells``
    cells (the map's own grid's budget: on a small map every level its
    passages need; on a big one the next level would be four times the
    cells, and on the maps measured its test there found splits no plan
    needed -- :func:`finer_way` builds such a grid on first use, as before).
    Returns how many grids were built (0 for a view prepared so before: the
    levels are not walked again, no finer tuning made). Their search arrays
    are not made here: a finer grid's are lazy, filled only where a search
    goes (:mod:`~apf_mujoco.planning.search_arrays`)."""
    if not tuning.enabled("finer_grid") or not map_is_known(world):
        return 0
    D0 = preferred_clearance(params, tuning)
    key = (*_grid_key(world, params, tuning), tuning.geodesic_max_cells)
    done = world.memo("finer_grids_prepared")
    if key in done:  # (every plan prepares its view: the second time costs nothing)
        return 0
    built = 0
    coarser = tuning
    for fine in finer_tunings(world, tuning):
        h, nx, ny = _grid_shape(world, fine)
        if built and nx * ny > tuning.geodesic_max_cells:
            break
        if not grid_splits_free_space(world, params, coarser):
            break
        clearance_grid(world, h, D0)
        map_graph(world, params, fine)
        built += 1
        coarser = fine
    done[key] = True
    return built
