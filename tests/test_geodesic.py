"""The geodesic of the rules ``ours``: the compiled grid search against a
plain-Python reference, and the way it gives on small maps."""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest

from apf_mujoco.planning import geodesic
from apf_mujoco.planning.geodesic_grid import _MOVES, _PAD
from apf_mujoco.planning.geometry import polyline_length
from apf_mujoco.planning.scenario import Box, Cylinder, Params, Tuning
from apf_mujoco.planning.world import WorldView


def _reference_dijkstra(free, factor, seeds, seed_dist, h):
    """Textbook Dijkstra over the same 16-neighbour moves (heapq, no tricks)."""
    ny, nx = free.shape
    dist = np.full(nx * ny, np.inf)
    heap = []
    for c, d in zip(seeds, seed_dist, strict=True):
        if d < dist[c]:
            dist[c] = d
            heapq.heappush(heap, (d, int(c)))
    while heap:
        d, c = heapq.heappop(heap)
        if d > dist[c]:
            continue
        j, i = divmod(c, nx)
        for di, dj in _MOVES:
            ii, jj = i + di, j + dj
            if not (0 <= ii < nx and 0 <= jj < ny and free[jj, ii]):
                continue
            passes = []
            if abs(di) == 1 and abs(dj) == 1:
                passes = [(i + di, j), (i, j + dj)]
            elif abs(di) == 2:
                s = 1 if di > 0 else -1
                passes = [(i + s, j), (i + s, jj)]
            elif abs(dj) == 2:
                s = 1 if dj > 0 else -1
                passes = [(i, j + s), (ii, j + s)]
            if not all(0 <= a < nx and 0 <= b < ny and free[b, a] for a, b in passes):
                continue
            nd = d + 0.5 * h * math.hypot(di, dj) * (factor[j, i] + factor[jj, ii])
            cc = jj * nx + ii
            if nd < dist[cc]:
                dist[cc] = nd
                heapq.heappush(heap, (nd, cc))
    return dist


#: D0 of the test grids: a cell of clearance c < D0 costs 1 + (D0 - c) / D0 (cost 1).
_D0 = 0.2


def _field(free, factor, seeds, seed_dist, h, focused=False):
    """A field over ``free`` whose cells cost ``factor`` (in [1, 2)): the clearance
    that gives that factor, ``-1`` where blocked; and the factors it really gives.
    ``focused``: searched in A*'s order (:func:`focused_search._focused_search`)."""
    clr = np.where(free, _D0 * (2.0 - factor), -1.0)
    padded = np.pad(clr, _PAD, constant_values=-np.inf)
    field = geodesic.GeodesicField(
        np.zeros(2), h, 0.0, _D0, 1.0, padded, seeds, seed_dist, focused=focused
    )
    eff = np.where(clr < _D0, 1.0 + np.minimum((_D0 - clr) / _D0, 1.0), 1.0)
    return field, eff


def _random_grid(seed):
    rng = np.random.default_rng(seed)
    ny, nx = rng.integers(3, 40, size=2)
    free = rng.random((ny, nx)) > rng.uniform(0.0, 0.4)
    factor = 1.0 + rng.random((ny, nx)) * (seed % 2)
    cells = np.flatnonzero(free.ravel())
    seeds = rng.choice(cells, size=min(3, len(cells)), replace=False).astype(np.int64)
    seed_dist = rng.uniform(0.0, 0.2, size=len(seeds))
    return rng, free, factor, seeds, seed_dist


@pytest.mark.parametrize("seed", range(6))
def test_compiled_grid_search_equals_the_reference(seed):
    _, free, factor, seeds, seed_dist = _random_grid(seed)
    h = 0.1
    field, factor = _field(free, factor, seeds, seed_dist, h)
    every = np.arange(free.size)
    field.settle(every)
    dist = field.distances(every)
    ref = _reference_dijkstra(free, factor, seeds, seed_dist, h)
    assert np.array_equal(np.isfinite(dist), np.isfinite(ref))
    fin = np.isfinite(ref)
    np.testing.assert_allclose(dist[fin], ref[fin], rtol=1e-12, atol=1e-12)
    # every reached cell's next cell is one move closer, down to a seed
    for c in np.flatnonzero(fin):
        way = field.cells_to_goal(int(c))
        assert way[-1] in seeds
        assert np.all(np.diff(field.distances(way)) < 0)


@pytest.mark.parametrize("focused", [False, True], ids=["dijkstra", "a-star"])
@pytest.mark.parametrize("seed", range(6))
def test_stopped_and_resumed_searches_settle_exact_distances(seed, focused):
    """A search stopped once a few cells are settled has them at their true
    distance; resumed for other cells, it is exact again; with a bound, every
    cell nearer than it is settled. So in A*'s order (keyed anew towards the
    cells of each question)."""
    rng, free, factor, seeds, seed_dist = _random_grid(seed + 10 + 10 * focused)
    h = 0.1
    field, factor = _field(free, factor, seeds, seed_dist, h, focused=focused)
    assert field.focused == focused
    ref = _reference_dijkstra(free, factor, seeds, seed_dist, h)
    reach = np.flatnonzero(np.isfinite(ref))
    every = np.arange(free.size)
    for _ in range(3):
        ask = rng.choice(reach, size=min(4, len(reach)), replace=False)
        field.settle(ask)
        np.testing.assert_allclose(field.distances(ask), ref[ask], rtol=1e-12, atol=1e-12)
        settled = np.flatnonzero(np.isfinite(field.distances(every)))
        np.testing.assert_allclose(field.distances(settled), ref[settled], rtol=1e-12, atol=1e-12)
    bound = float(np.median(ref[reach]))
    field.settle(reach, bound=bound)
    near = reach[ref[reach] <= bound]
    np.testing.assert_allclose(field.distances(near), ref[near], rtol=1e-12, atol=1e-12)


def test_a_stop_near_the_goal_costs_only_the_cells_nearer_the_goal():
    """In an open 40 x 40 m world (160 000 cells), a stop behind a 4 m wall
    5 m from the goal settles the cells within its way to the goal, about 6.5 m
    (a disc of some 13 000 cells), not the whole map."""
    world = WorldView.from_shapes((40.0, 40.0), 0.2, [Box((20.0, 22.5), (4.0, 0.3))])
    field = geodesic.geodesic_field(world, (20.0, 20.0), Params(), Tuning())
    assert field is not None and field.settled == 0
    assert field.entry(world, np.array([20.0, 25.0])) >= 0
    assert 0 < field.settled < 0.12 * field.free.size


def test_way_round_a_wall_is_near_the_shortest_and_keeps_clear():
    world = WorldView.from_shapes((10.0, 10.0), 0.2, [Box((5.0, 5.0), (6.0, 0.3))])
    q, g = np.array([5.0, 7.0]), np.array([5.0, 3.0])
    way = geodesic.geodesic_way(world, q, g, Params(), Tuning())
    assert way is not None
    assert np.allclose(way[0], q) and np.allclose(way[-1], g)
    # round one end of the wall: 2 * hypot(3.55, 2) at clearance 0 is the optimum
    best = 2 * math.hypot(3.0 + 0.15 + 0.2, 2.0)
    assert best < polyline_length(way) < 1.08 * best
    assert world.path_clearances(way).min() >= 0.0


def test_no_way_to_a_walled_in_goal():
    ring = [
        Box((5.0, 6.0), (2.4, 0.2)),
        Box((5.0, 4.0), (2.4, 0.2)),
        Box((4.0, 5.0), (0.2, 2.2)),
        Box((6.0, 5.0), (0.2, 2.2)),
    ]
    world = WorldView.from_shapes((10.0, 10.0), 0.2, [*ring, Cylinder((8.0, 8.0), 0.3)])
    assert geodesic.geodesic_way(world, (1.0, 1.0), (5.0, 5.0), Params(), Tuning()) is None


@pytest.mark.parametrize("seed", range(4))
def test_the_escape_is_checked_on_its_chords_as_on_its_steps(seed):
    """:func:`~apf_mujoco.planning.geodesic._escape_points` measures the way's
    chords, not every step along them: the same answer as measuring the steps,
    on random ways that graze, touch and cross boxes and cylinders, with and
    without a walk back before them."""
    rng = np.random.default_rng(seed)
    shapes = [
        Box(tuple(rng.uniform(2, 18, 2)), tuple(rng.uniform(0.2, 3, 2)), float(rng.uniform(0, 3)))
        for _ in range(10)
    ] + [Cylinder(tuple(rng.uniform(2, 18, 2)), float(rng.uniform(0.2, 1.0))) for _ in range(5)]
    world = WorldView.from_shapes((20.0, 20.0), 0.2, shapes)
    params = Params()
    answers = set()
    for _ in range(80):
        way = rng.uniform(0.5, 19.5, (int(rng.integers(2, 6)), 2))
        back = rng.uniform(0.5, 19.5, (int(rng.integers(0, 3)), 2))
        if len(back):
            back = np.vstack([back, way[:1]])  # the walk back ends where the way begins
        q = rng.uniform(0.5, 19.5, 2)
        got = geodesic._escape_points(world, q, back, way, params)
        steps = geodesic._walk(way, params.step)
        if len(back):
            steps = np.vstack([q[None], back[:-1], steps])
        clear = bool(world.path_clearances(steps).min() > 0.0)
        assert (got is not None) == clear
        if got is not None:
            np.testing.assert_array_equal(got, steps)
        answers.add(clear)
    assert answers == {True, False}
