"""The geodesic search of sensed worlds: in A*'s order (exact, fewer cells) and
bounded per control step (a work budget, resumed at the next step).

* (the focused search against the plain-Python Dijkstra: tests/test_geodesic.py);
* it settles a fraction of what Dijkstra's order settles on an open seen map;
* with a budget, no call settles more cells than it allows, and the search
  resumed step after step ends with the way of an unbounded one;
* :class:`SeenMapEscape` drives what is clear of its last way while a new one
  is searched, and the replanner does not count those steps as stalling.
"""

from __future__ import annotations

import numpy as np
import pytest

from apf_mujoco.planning import geodesic
from apf_mujoco.planning.focused_search import grid_norm
from apf_mujoco.planning.geodesic_grid import _MOVES
from apf_mujoco.planning.replanning import Replanner
from apf_mujoco.planning.scenario import Params, Tuning, scenario_from_dict
from apf_mujoco.planning.seen_map import SeenMapEscape
from apf_mujoco.planning.world import WorldView


def _seen_view(size=40.0):
    """A seen map: one wall of sensed points across the middle, the rest unseen."""
    ys = np.arange(5.0, 35.0, 0.05)
    pts = np.column_stack([np.full(len(ys), size / 2), ys])
    return WorldView((size, size), 0.2, points=pts, groups=np.zeros(len(pts), dtype=np.int64))


def test_big_seen_maps_are_searched_in_a_star_order_small_ones_as_before():
    """A* only where the grid is big: on smaller seen maps the plain search
    keeps the ways it always gave (its ties broken the same way)."""
    big = _seen_view(40.0)  # 160 000 cells
    small = WorldView((20.0, 20.0), 0.2, points=big.points[:50], groups=big.groups[:50])
    assert geodesic.uses_focused_search(big, Tuning())
    assert not geodesic.uses_focused_search(small, Tuning())
    known = WorldView.from_shapes((40.0, 40.0), 0.2, [])
    assert not geodesic.uses_focused_search(known, Tuning())
    g = (30.0, 20.0)
    assert geodesic.geodesic_field(big, g, Params(), Tuning()).focused
    assert not geodesic.geodesic_field(small, (15.0, 15.0), Params(), Tuning()).focused


def test_focused_search_settles_a_fraction_of_dijkstras_cells():
    view = _seen_view()
    q, g = np.array([10.0, 20.0]), np.array([30.0, 20.0])
    ways, work = [], []
    for focused in (True, False):
        fresh = WorldView(view.size, view.robot_radius, points=view.points, groups=view.groups)
        field = geodesic.geodesic_field(fresh, g, Params(), Tuning())
        field.focused = focused  # before its first search: the order is all that differs
        field._scratch = None
        way = geodesic.way_on(field, fresh, q, Params(), Tuning())
        ways.append(way)
        work.append(field.settled)
    assert np.allclose(ways[0], ways[1])
    assert work[0] < 0.5 * work[1], work


def _lattice_distances(n: int) -> np.ndarray:
    """Plain-Python Dijkstra over the 16 moves on an open (2n+1)^2 lattice from
    its centre: the reference of :func:`grid_norm` at integer offsets."""
    import heapq

    dist = {(0, 0): 0.0}
    heap = [(0.0, 0, 0)]
    while heap:
        d, i, j = heapq.heappop(heap)
        if d > dist[(i, j)]:
            continue
        for di, dj in _MOVES:
            a, b = i + int(di), j + int(dj)
            nd = d + float(np.hypot(di, dj))
            if max(abs(a), abs(b)) <= n and nd < dist.get((a, b), np.inf):
                dist[(a, b)] = nd
                heapq.heappush(heap, (nd, a, b))
    out = np.empty((2 * n + 1, 2 * n + 1))
    for (i, j), d in dist.items():
        out[j + n, i + n] = d
    return out


def test_the_a_star_key_is_the_grid_metric_a_consistent_lower_bound():
    """The key's lower bound (:func:`grid_norm`) is the length of the shortest
    chain of the 16 moves at every integer offset (a plain-Python Dijkstra on an
    open lattice; within 12 cells, where the lattice's edge cannot bend a
    chain), at least the straight distance, and consistent at any real point:
    no move shortens it by more than the move's length."""
    n = 24
    ref = _lattice_distances(n)
    for j in range(-12, 13):
        for i in range(-12, 13):
            assert grid_norm(float(i), float(j)) == pytest.approx(ref[j + n, i + n], rel=1e-12)
    rng = np.random.default_rng(3)
    for x, y in rng.uniform(-30.0, 30.0, size=(2000, 2)):
        here = grid_norm(x, y)
        assert here >= np.hypot(x, y) - 1e-12
        for di, dj in _MOVES * rng.uniform(0.05, 0.3):
            assert here <= np.hypot(di, dj) + grid_norm(x + di, y + dj) + 1e-12


def test_a_budgeted_search_resumed_gives_the_way_of_an_unbounded_one():
    view = _seen_view()
    q, g = np.array([10.0, 20.0]), np.array([30.0, 20.0])
    free = geodesic.geodesic_way(
        WorldView(view.size, view.robot_radius, points=view.points, groups=view.groups),
        q,
        g,
        Params(),
        Tuning(),
    )
    field = geodesic.geodesic_field(view, g, Params(), Tuning())
    budget, rounds = 2000, 0
    while True:
        before = field.settled
        field.budget = budget
        way = geodesic.way_on(field, view, q, Params(), Tuning())
        assert field.settled - before <= budget  # a bounded step: a count of work
        rounds += 1
        if not field.exhausted:
            break
        assert way is None
    assert rounds > 3
    assert way is not None and np.allclose(way, free)


def test_seen_map_escape_drives_the_clear_part_of_its_way_while_it_searches():
    view = _seen_view()
    q, g = np.array([10.0, 20.0]), np.array([30.0, 20.0])
    esc = SeenMapEscape(Params(), Tuning(seen_map_step_cells=1500))
    assert esc.way_from(view, q, g) is None and esc.pending  # nothing to drive yet
    steps = 1
    while esc.pending:
        way = esc.way_from(view, q, g)
        steps += 1
        assert steps < 500
    assert way is not None and esc.ways_made == 1 and esc.pending_steps == steps - 1
    # a wall seen across the way: while the new way is searched, the robot
    # drives the way up to that wall
    cut = np.column_stack([np.full(400, 14.0), np.linspace(12.0, 33.0, 400)])
    pts = np.vstack([view.points, cut])
    later = WorldView(view.size, 0.2, points=pts, groups=np.zeros(len(pts), dtype=np.int64))
    part = esc.way_from(later, q, g)
    assert esc.pending
    assert part is not None and len(part) >= 2 and np.allclose(part[0], q)
    assert later.path_clearances(part).min() >= 0.0
    assert part[:, 0].max() < 14.0


def test_searching_steps_are_not_stalling():
    """With a tiny budget the replanner's seen-map way takes many control steps
    to find; the robot stands or drives meanwhile, and the episode does not end
    as ``stalled`` for it."""
    scn = scenario_from_dict(
        {
            "format": 1,
            "name": "bounded",
            "world": {"size": [40, 40]},
            "robot": {"radius": 0.2},
            "obstacles": [{"type": "box", "center": [20, 20], "size": [0.3, 30]}],
            "cases": [{"name": "c", "start": [18, 20], "goal": [30, 20], "knowledge": "unknown"}],
            "tuning": {"seen_map_step_cells": 300, "stall_steps": 5},
        }
    )
    from apf_mujoco.planning.perception import simulate_scan

    case = scn.cases[0]
    rp = Replanner(scn, case, "improved-apf-rs", tuning=scn.tuning)
    q = np.array(case.start, dtype=float)
    reasons = []
    for k in range(200):
        scan = simulate_scan(q, scn.obstacles, scn.sensing.range, scn.sensing.rays)
        res = rp.update(k * 0.05, q, case.goal, scan)
        assert not res.ends_episode, res.reason
        reasons.append(res.reason)
        if len(res.path) > 1:
            step = res.path[1] - q
            q = q + step * min(1.0, 0.05 / max(float(np.hypot(*step)), 1e-9))
    assert reasons.count("searching") > 5


def test_preparing_a_seen_map_makes_its_a_star_arrays_before_the_first_step():
    """``prepare_seen_map`` (``Replanner.prepare``) fills the search arrays the
    first A*-order search of the seen map uses, so that the first control step
    does not: the search after it takes the prepared sets, none made anew."""
    from apf_mujoco.planning.geodesic_grid import _PAD, _grid_shape
    from apf_mujoco.planning.geodesic_way import prepare_seen_map
    from apf_mujoco.planning.search_arrays import _POOLS, _pool

    view = _seen_view(40.0)
    _, nx, ny = _grid_shape(view, Tuning())
    n = (ny + 2 * _PAD) * (nx + 2 * _PAD)
    _POOLS.pop(n, None)  # as in a fresh process: no sets of earlier tests
    prepare_seen_map(WorldView.from_shapes((40.0, 40.0), 0.2, []), Params(), Tuning())
    pool = _pool(n)
    made = [(s, s._band_next, s._listed) for s in pool.sets]
    assert len(made) >= 1 and all(b is not None and li is not None for _, b, li in made)
    geodesic.geodesic_way(view, (10.0, 20.0), (30.0, 20.0), Params(), Tuning())
    assert {id(s) for s in pool.sets} == {id(s) for s, _, _ in made}
    assert all(s._band_next is b and s._listed is li for s, b, li in made)
