"""A geodesic search moved onto a changed map (:mod:`apf_mujoco.planning.search_update`):
every distance it keeps or finds is the textbook Dijkstra's on the new map, and a
change far from the goal keeps most of the search, in both queue orders; the seen
map's grid patched where its points changed (:mod:`apf_mujoco.planning.seen_grid`)
is the grid built anew; and the replanner's way on the seen map, moved on from
view to view, costs far fewer cells than searched anew (``seen_map_update``)."""

from __future__ import annotations

import numpy as np
import pytest
from test_geodesic import _D0, _reference_dijkstra

from apf_mujoco.planning import geodesic, geodesic_field
from apf_mujoco.planning.geodesic_grid import _PAD, _near_cells, clearance_grid
from apf_mujoco.planning.geodesic_way import uses_focused_search
from apf_mujoco.planning.geometry import polyline_length
from apf_mujoco.planning.scenario import Box, Cylinder, Params, Tuning
from apf_mujoco.planning.search_update import reverse_moves
from apf_mujoco.planning.seen_grid import SeenGrid
from apf_mujoco.planning.seen_map import SeenMapEscape
from apf_mujoco.planning.world import WorldView


def _field(free, factor, goal_cell, h, focused):
    """A field over ``free`` (cells cost ``factor``, in [1, 2)) rooted at the centre
    of ``goal_cell``: seeded there and at its free 4-neighbours, at their straight
    distances, as :func:`~apf_mujoco.planning.geodesic_way.geodesic_field` seeds."""
    ny, nx = free.shape
    clr = np.where(free, _D0 * (2.0 - factor), -1.0)
    padded = np.pad(clr, _PAD, constant_values=-np.inf)
    gj, gi = divmod(int(goal_cell), nx)
    goal = np.array([(gi + 0.5) * h, (gj + 0.5) * h])
    seeds, seed_dist = [int(goal_cell)], [0.0]
    for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        i, j = gi + di, gj + dj
        if 0 <= i < nx and 0 <= j < ny and free[j, i]:
            seeds.append(j * nx + i)
            seed_dist.append(h)
    seeds, seed_dist = np.array(seeds, dtype=np.int64), np.array(seed_dist)
    field = geodesic.GeodesicField(
        goal, h, 0.0, _D0, 1.0, padded, seeds, seed_dist, focused=focused
    )
    eff = np.where(clr < _D0, 1.0 + np.minimum((_D0 - clr) / _D0, 1.0), 1.0)
    return field, (padded, seeds, seed_dist), eff


def _changed(rng, free, factor, goal_cell):
    """``free`` and ``factor`` with a disc of cells blocked, freed or both, and new costs there."""
    ny, nx = free.shape
    free2, factor2 = free.copy(), factor.copy()
    jj, ii = np.mgrid[:ny, :nx]
    cj, ci = rng.integers(0, ny), rng.integers(0, nx)
    disc = (jj - cj) ** 2 + (ii - ci) ** 2 <= rng.integers(0, 9)
    mode = rng.integers(0, 3)
    if mode in (0, 2):
        free2[disc] = False
    if mode in (1, 2):
        free2[disc & (rng.random((ny, nx)) < 0.5)] = True
    factor2[disc] = np.where(factor[disc] > 1.0, 1.0 + rng.random(int(disc.sum())), 1.0)
    free2.ravel()[goal_cell] = free.ravel()[goal_cell]
    return free2, factor2


def _exact(field, ref, cells):
    np.testing.assert_allclose(field.distances(cells), ref[cells], rtol=1e-12, atol=1e-12)


def test_each_move_has_its_opposite():
    delta = np.array([1, -1, 9, -9, 10, -8, 8, -10], dtype=np.int64)
    rev = reverse_moves(delta)
    assert np.array_equal(delta[rev], -delta)


@pytest.mark.parametrize("focused", [False, True], ids=["dijkstra", "a-star"])
@pytest.mark.parametrize("seed", range(12))
def test_a_search_moved_onto_a_changed_map_is_exact_there(seed, focused):
    """Stopped, moved onto a map with walls added or taken away (three times),
    asked again: every distance settled, before and after asking, is the
    reference's on the new map, every way runs down to a seed, and searched to
    the end it reaches exactly the cells the new map connects."""
    rng = np.random.default_rng(seed)
    ny, nx = rng.integers(5, 45, size=2)
    free = rng.random((ny, nx)) > rng.uniform(0.0, 0.3)
    free.ravel()[0] = True
    factor = 1.0 + rng.random((ny, nx)) * (seed % 3 == 0)
    goal_cell = int(rng.choice(np.flatnonzero(free.ravel())))
    h = 0.1
    field, _, eff = _field(free, factor, goal_cell, h, focused)
    ref = _reference_dijkstra(free, eff, *_field(free, factor, goal_cell, h, focused)[1][1:], h)
    reach = np.flatnonzero(np.isfinite(ref))
    field.settle(rng.choice(reach, size=min(3, len(reach)), replace=False))
    every = np.arange(free.size)
    for _ in range(3):
        free, factor = _changed(rng, free, factor, goal_cell)
        _, (padded, seeds, seed_dist), eff = _field(free, factor, goal_cell, h, focused)
        field.rebase(padded, seeds, seed_dist)
        ref = _reference_dijkstra(free, eff, seeds, seed_dist, h)
        _exact(field, ref, np.flatnonzero(np.isfinite(field.distances(every))))
        reach = np.flatnonzero(np.isfinite(ref))
        ask = rng.choice(reach, size=min(3, len(reach)), replace=False)
        field.settle(ask)
        _exact(field, ref, np.flatnonzero(np.isfinite(field.distances(every))))
        for c in ask:
            way = field.cells_to_goal(int(c))
            assert way[-1] in seeds
            assert np.all(np.diff(field.distances(way)) < 0)
    field.settle(every)
    assert np.array_equal(np.isfinite(field.distances(every)), np.isfinite(ref))
    _exact(field, ref, reach)


@pytest.mark.parametrize("focused", [False, True], ids=["dijkstra", "a-star"])
def test_a_change_far_from_the_goal_keeps_the_search_near_the_goal(focused):
    """A 120 x 120 cell grid, the goal at one side behind a long wall, a
    question at the other; then a short wall appears next to the cell asked
    about (where a robot sees it). The moved search keeps most of its cells,
    answers the question again with a small part of the work of a new search,
    and gives the new search's distance. In A*'s order the cells of the heap
    whose tentative distance came from a cell the change leaves settled keep it
    too: only the settled cells past the change's radius and the heap's cells
    that came from them get a distance anew (all of the heap did before)."""
    n, h = 120, 0.1
    free = np.ones((n, n), dtype=bool)
    free[5:115, 20] = False
    factor = np.ones((n, n))
    goal_cell = 60 * n + 5
    ask = np.array([60 * n + 110])
    field, _, _ = _field(free, factor, goal_cell, h, focused)
    field.settle(ask)
    before = int(np.isfinite(field.distances(np.arange(n * n))).sum())
    queue = field.tentative
    free[50:70, 100] = False  # a wall 1 m before the cell asked about
    moved, (padded, seeds, seed_dist), eff = _field(free, factor, goal_cell, h, focused)
    work0 = field.settled
    field.rebase(padded, seeds, seed_dist)
    kept = int(np.isfinite(field.distances(np.arange(n * n))).sum())
    if focused:
        assert queue > 200 and kept < before
        kept_in_queue = queue - (field.rewound - (before - kept))  # 0: the heap redone
        assert kept_in_queue >= 0.3 * queue, (field.rewound, before - kept, queue)
    field.settle(ask)
    moved.settle(ask)
    assert kept >= 0.6 * before
    assert field.settled - work0 <= 0.4 * moved.settled
    np.testing.assert_allclose(field.distances(ask), moved.distances(ask), rtol=1e-12)
    ref = _reference_dijkstra(free, eff, seeds, seed_dist, h)
    np.testing.assert_allclose(field.distances(ask), ref[ask], rtol=1e-12)


@pytest.mark.parametrize("bounded", [True, False], ids=["queue-bound", "straight-only"])
def test_a_change_beyond_the_search_keeps_what_the_queue_bounds(bounded, monkeypatch):
    """The goal behind a long wall, the cell asked about on the far side (its way
    goes round the wall: 1.5 x the straight distance); a wall appears just beyond
    that cell, where the search has not been. No cell there is nearer the goal
    than the queue's least key: the search is kept nearly whole. Bounded by the
    straight distance alone (as before), half of it is forgotten. The distances
    stay the reference's either way."""
    n, h = 120, 0.1
    free = np.ones((n, n), dtype=bool)
    free[5:115, 20] = False
    goal_cell, ask = 60 * n + 5, np.array([60 * n + 110])
    field, _, _ = _field(free, np.ones((n, n)), goal_cell, h, False)
    if not bounded:
        monkeypatch.setattr(field, "_frontier", lambda: (-np.inf, np.full(4, np.nan)))
    field.settle(ask)
    every = np.arange(n * n)
    before = int(np.isfinite(field.distances(every)).sum())
    free[40:52, 112] = False
    _, (padded, seeds, seed_dist), eff = _field(free, np.ones((n, n)), goal_cell, h, False)
    field.rebase(padded, seeds, seed_dist)
    kept = int(np.isfinite(field.distances(every)).sum())
    if bounded:
        assert kept >= 0.9 * before, (kept, before)
    else:
        assert kept <= 0.6 * before, (kept, before)
    field.settle(ask)
    _exact(
        field,
        _reference_dijkstra(free, eff, seeds, seed_dist, h),
        every[np.isfinite(field.distances(every))],
    )


def test_a_moved_a_star_search_that_would_forget_too_much_starts_over(monkeypatch):
    """A* order, the wall of the test above: a move that would forget more
    settled cells than ``REWIND_MAX_CELLS`` clears the search instead (nothing
    settled is left), and asked again it gives the reference's distance."""
    monkeypatch.setattr(geodesic_field, "REWIND_MAX_CELLS", 10)
    n, h = 120, 0.1
    free = np.ones((n, n), dtype=bool)
    free[5:115, 20] = False
    goal_cell, ask = 60 * n + 5, np.array([60 * n + 110])
    field, _, _ = _field(free, np.ones((n, n)), goal_cell, h, True)
    field.settle(ask)
    every = np.arange(n * n)
    assert np.isfinite(field.distances(every)).sum() > 1000
    free[50:70, 100] = False
    _, (padded, seeds, seed_dist), eff = _field(free, np.ones((n, n)), goal_cell, h, True)
    field.rebase(padded, seeds, seed_dist)
    assert not np.isfinite(field.distances(every)).any()
    field.settle(ask)
    ref = _reference_dijkstra(free, eff, seeds, seed_dist, h)
    np.testing.assert_allclose(field.distances(ask), ref[ask], rtol=1e-12)


def test_a_change_at_the_goal_starts_the_search_over():
    """A wall next to the goal changes the cells that see it: nothing is kept."""
    n, h = 40, 0.1
    free = np.ones((n, n), dtype=bool)
    goal_cell = 20 * n + 20
    field, _, _ = _field(free, np.ones((n, n)), goal_cell, h, False)
    field.settle(np.array([20 * n + 35]))
    free[20, 21] = False
    _, (padded, seeds, seed_dist), eff = _field(free, np.ones((n, n)), goal_cell, h, False)
    field.rebase(padded, seeds, seed_dist)
    assert not np.isfinite(field.distances(np.arange(n * n))).any()
    field.settle(np.array([20 * n + 35]))
    ref = _reference_dijkstra(free, eff, seeds, seed_dist, h)
    np.testing.assert_allclose(field.distances(np.array([20 * n + 35])), ref[[20 * n + 35]])


def test_a_search_is_moved_only_onto_a_grid_of_its_shape():
    free = np.ones((10, 10), dtype=bool)
    field, (padded, seeds, seed_dist), _ = _field(free, np.ones((10, 10)), 55, 0.1, False)
    with pytest.raises(ValueError, match="shape"):
        field.rebase(np.pad(padded, 1, constant_values=-np.inf), seeds, seed_dist)


def test_a_patched_seen_grid_is_the_grid_built_anew():
    """Points dropped, moved, added and reordered, view after view, in worlds with
    boxes and cylinders: the patched grid equals the grid built whole for the
    new view, to the bit, and the cells it reports changed are exactly those
    that differ, with their values before."""
    for seed in range(8):
        rng = np.random.default_rng(seed)
        W, H = float(rng.uniform(5, 25)), float(rng.uniform(5, 25))
        h = float(rng.choice([0.1, 0.13, 0.2]))
        lo = min(W, H) - 1.0
        shapes = [
            Box(
                tuple(rng.uniform(1, lo, 2)),
                tuple(rng.uniform(0.1, 1, 2)),
                float(rng.uniform(0, 3)),
            )
            for _ in range(int(rng.integers(0, 4)))
        ] + [Cylinder(tuple(rng.uniform(1, lo, 2)), float(rng.uniform(0.1, 0.5))) for _ in range(2)]
        base = WorldView.from_shapes((W, H), 0.2, shapes)
        pts = rng.uniform(0, 1, (int(rng.integers(0, 300)), 2)) * [W, H]
        view = base.with_points(pts, np.zeros(len(pts), dtype=np.int64))
        k = view.kernel
        grid = SeenGrid(
            clearance_grid(view, h, _D0), k.points, k.boxes, k.circles, (k.width, k.height),
            k.radius, h, _D0, _PAD,
        )  # fmt: skip
        for _ in range(5):
            pts = pts[rng.random(len(pts)) > 0.1]
            moved = rng.random(len(pts)) < 0.05
            pts[moved] += rng.normal(0.0, 0.05, (int(moved.sum()), 2))
            pts = np.vstack([pts, rng.uniform(0, 1, (int(rng.integers(0, 30)), 2)) * [W, H]])
            pts = pts[rng.permutation(len(pts))]
            view = base.with_points(pts, np.zeros(len(pts), dtype=np.int64))
            before = grid.clr.copy()
            cells, was = grid.patch(view.kernel.points)
            fresh = clearance_grid(view, h, _D0)
            assert np.array_equal(grid.clr, fresh)
            differ = np.flatnonzero(before.ravel() != fresh.ravel())
            order = np.argsort(cells)
            assert np.array_equal(cells[order], differ)
            assert np.array_equal(was[order], before.ravel()[differ])


def _walled_views():
    """An unknown 64 x 64 m world (a grid searched in A*'s order) whose wall across
    the way to the goal comes into view a little more at every step."""
    base = WorldView.from_shapes((64.0, 64.0), 0.2, [])
    ys = np.arange(8.0, 56.0, 0.05)
    wall = np.column_stack([np.full(len(ys), 30.0), ys])
    for k in range(6):
        seen = wall[np.abs(wall[:, 1] - 32.0) <= 3.0 + 2.0 * k]
        yield base.with_points(seen, np.zeros(len(seen), dtype=np.int64))
    # and a post beside the goal: the cells that see the goal change
    post = np.array([[60.5, 32.3], [60.55, 32.3], [60.6, 32.3]])
    yield base.with_points(np.vstack([seen, post]), np.zeros(len(seen) + 3, dtype=np.int64))


def test_the_seen_map_way_is_moved_on_not_searched_anew():
    """The way on the seen map, made anew at each of seven views as the wall
    comes into view (and, last, a post beside the goal): with ``seen_map_update``
    the search moves on with the map -- its patched grid and the cells that see
    the goal those of the view -- and settles far fewer cells than starting over
    (switched off), for ways as long and as clear."""
    params = Params()
    goal, q = np.array([60.0, 32.0]), np.array([26.0, 32.0])
    runs = {}
    for name, without in (("moved", frozenset()), ("anew", frozenset({"seen_map_update"}))):
        tuning = Tuning(seen_map_step_cells=1_000_000, without=without)
        seen = SeenMapEscape(params, tuning)
        lengths = []
        for view in _walled_views():
            seen.way = None  # a new way at every view
            way = seen.way_from(view, q, goal)
            assert way is not None and not seen.pending
            assert view.path_clearances(way).min() >= 0.0
            lengths.append(polyline_length(way))
            field = seen._field
            if field.seen_grid is not None:  # its grid and goal cells, as if made anew
                assert np.array_equal(field.seen_grid.clr, clearance_grid(view, 0.1, _D0))
                h, reach = 0.1, 2.5 * 0.1 + params.D0
                margin = Tuning().min_wall_offset
                fresh = _near_cells(60.0, 32.0, reach, field.seen_grid.clr, _PAD, margin, h,
                                    view.kernel, 0.0)  # fmt: skip
                for a, b in zip(field.seeds, fresh, strict=True):
                    assert np.array_equal(a, b)
        runs[name] = (seen.cells_settled, np.array(lengths))
    assert uses_focused_search(next(_walled_views()), Tuning())
    np.testing.assert_allclose(runs["moved"][1], runs["anew"][1], rtol=1e-3)
    assert runs["moved"][0] <= 0.6 * runs["anew"][0], runs
