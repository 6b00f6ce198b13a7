"""The searches' queues and per-cell arrays (:mod:`apf_mujoco.planning.search_arrays`,
:func:`~apf_mujoco.planning.binary_heap.with_room`): queues grown before a cell's
moves, not inside them, still give the textbook distances; a set of arrays made
during a plan is filled only where a corridor search goes, and gives the
answers of a set filled whole."""

from __future__ import annotations

import numpy as np
import pytest
from test_geodesic import _field, _reference_dijkstra

from apf_mujoco.planning import geodesic, geodesic_field, search_arrays
from apf_mujoco.planning.binary_heap import with_room
from apf_mujoco.planning.scenario import Box, Params, Tuning
from apf_mujoco.planning.world import WorldView


def test_with_room_keeps_the_array_or_copies_its_first_entries():
    a = np.arange(10, dtype=np.int64)
    assert with_room(a, 6, 4) is a  # room for 4 after 6
    b = with_room(a, 8, 4)
    assert b is not a and len(b) >= 12
    assert np.array_equal(b[:8], a[:8])


@pytest.mark.parametrize("focused", [False, True], ids=["dijkstra", "a-star"])
def test_queues_grown_many_times_give_the_reference_distances(focused, monkeypatch):
    """A 70 x 70 grid with walls, the queue's arrays cut to the seeds: they
    grow many times (in Dijkstra's order the search stops each time its lists
    are full and is called again), and every distance is the textbook Dijkstra's."""
    monkeypatch.setattr(geodesic_field, "_MIN_ENTRIES", 0)  # grown 4 x at a time
    rng = np.random.default_rng(7)
    free = rng.random((70, 70)) > 0.15
    factor = 1.0 + rng.random((70, 70))
    seeds = np.flatnonzero(free.ravel())[:2].astype(np.int64)
    seed_dist = np.array([0.0, 0.05])
    field, factor = _field(free, factor, seeds, seed_dist, 0.1, focused=focused)
    field._arrays()  # the search set up: its queue holds the seeds
    names = ("_hk", "_hv", "_e_node") if focused else ("_e_node", "_e_next")
    for name in names:
        setattr(field, name, getattr(field, name)[:2].copy())
    if focused:  # and its distance bands cut to the first metre (the way reaches 9 m)
        field._band_head = field._band_head[:, :1].copy()
    every = np.arange(free.size)
    field.settle(every)
    assert all(len(getattr(field, name)) >= 32 for name in names)  # grown
    if focused:  # every settled cell in the list of its band, once
        bands = field._band_head
        assert bands.shape[1] >= 9 and int(bands[1].sum()) == field._settled
        sc = field._arrays()
        for b in range(bands.shape[1]):
            listed, c = [], bands[0, b]
            while c >= 0:
                listed.append(c)
                c = sc.band_next[c]
            assert len(listed) == bands[1, b]
            assert all(int(sc.dist[c] / geodesic_field._BAND) == b for c in listed)
    ref = _reference_dijkstra(free, factor, seeds, seed_dist, 0.1)
    fin = np.isfinite(ref)
    dist = field.distances(every)
    assert np.array_equal(np.isfinite(dist), fin)
    np.testing.assert_allclose(dist[fin], ref[fin], rtol=1e-12, atol=1e-12)


def _fresh_corridor_world() -> tuple[WorldView, Tuning]:
    """A 200 x 20 m map searched in corridors, with a pool of arrays of its own
    grid size made anew (no set reserved: the sets a plan makes, lazy)."""
    world = WorldView.from_shapes(
        (200.0, 20.0), 0.2, [Box((15.0, 10.0), (20.0, 0.3)), Box((8.0, 15.0), (0.3, 8.0))]
    )
    tuning = Tuning(geodesic_corridor_cells=1000)
    assert geodesic.uses_corridor(world, tuning)
    search_arrays._POOLS.pop((200 + 4) * (2000 + 4), None)
    return world, tuning


def _poisoned(field: geodesic.GeodesicField) -> search_arrays._Scratch:
    """The field's set, its distances not filled yet set to -1: read anywhere
    by a search, they would end it there (no move is shorter than -1)."""
    sc = field._arrays()
    assert sc.ready is not None  # a lazy set
    unfilled = np.repeat(~sc.ready, search_arrays.CHUNK)[: sc.dist.shape[0]]
    sc.dist[unfilled] = -1.0
    return sc


def test_a_lazy_set_is_filled_only_along_the_corridor_and_answers_as_a_full_one():
    world, tuning = _fresh_corridor_world()
    goal, asks = (4.0, 4.0), [(25.0, 16.0), (2.0, 17.0), (28.0, 3.0)]
    lazy = geodesic.geodesic_field(world, goal, Params(), tuning)
    sc = _poisoned(lazy)
    twin = WorldView.from_shapes(world.size, world.robot_radius, world.boxes)
    full = geodesic.geodesic_field(twin, goal, Params(), tuning)
    full._arrays().fill_all()
    for q in asks:
        c = full.entry(twin, np.array(q))
        assert c >= 0 and lazy.entry(world, np.array(q)) == c
        way = full.cells_to_goal(c)
        assert np.array_equal(lazy.cells_to_goal(c), way)
        np.testing.assert_array_equal(lazy.distances(way), full.distances(way))
    assert lazy._scratch is sc and sc.ready is not None
    assert 0 < sc.ready.sum() < 0.5 * len(sc.ready)  # the rest of its memory untouched
    # taken by a search over the whole grid (a seen map's, same size): filled whole
    plain = geodesic.GeodesicField(
        np.array(goal), lazy.h, lazy.margin, *lazy.settings[2:], lazy._clr,
        *lazy.seeds, None, lazy._pool,
    )  # fmt: skip
    lazy._pool.size = 1
    lazy._pool.sets = [sc]
    assert plain._arrays() is sc and sc.ready is None
    every = np.arange(plain.free.size)
    plain.settle(every)
    reached = np.isfinite(plain.distances(every))
    assert np.array_equal(reached, plain.free.ravel())  # one free space, all of it reached
