"""The corridor of the geodesic search (:mod:`apf_mujoco.planning.corridor`) and
the map's preparation: the coarse graph connects exactly what the grid
connects, the search in the corridor finds the way the whole-grid search finds
at a fraction of the work, and the per-cell arrays shared by the goals of one
map never leak one goal's search into another's."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from apf_mujoco.bench.families import family_scenario
from apf_mujoco.planning import corridor, geodesic
from apf_mujoco.planning.geodesic_grid import _PAD
from apf_mujoco.planning.geometry import polyline_length
from apf_mujoco.planning.planners import plan, prepare
from apf_mujoco.planning.scenario import Box, Params, Tuning
from apf_mujoco.planning.world import WorldView

scipy_ndimage = pytest.importorskip("scipy.ndimage")


def _padded(free: np.ndarray) -> np.ndarray:
    clr = np.where(free, 0.2, -1.0)
    return np.pad(clr, _PAD, constant_values=-np.inf)


def _coarse_components(graph: corridor.CoarseGraph) -> np.ndarray:
    """The connected component of every piece (BFS over the CSR graph)."""
    comp = np.full(graph.n_pieces, -1)
    k = 0
    for s in range(graph.n_pieces):
        if comp[s] >= 0:
            continue
        comp[s] = k
        stack = [s]
        while stack:
            v = stack.pop()
            for u in graph.indices[graph.indptr[v] : graph.indptr[v + 1]]:
                if comp[u] < 0:
                    comp[u] = k
                    stack.append(int(u))
        k += 1
    return comp


@pytest.mark.parametrize("seed", range(8))
def test_coarse_graph_connects_exactly_what_the_grid_connects(seed):
    rng = np.random.default_rng(seed)
    ny, nx = rng.integers(5, 70, size=2)
    free = rng.random((ny, nx)) > rng.uniform(0.2, 0.55)
    block = int(rng.integers(2, 9))
    graph = corridor.coarse_graph(_padded(free), 0.0, _PAD, 0.1, 0.2, 1.0, block)
    fine, _ = scipy_ndimage.label(free)  # 4-neighbours, as the fine moves connect
    lab = graph.label.reshape(ny + 2 * _PAD, nx + 2 * _PAD)
    lab = lab[_PAD:-_PAD, _PAD:-_PAD]
    assert np.array_equal(lab >= 0, free)
    coarse = _coarse_components(graph)[lab[free]]
    # the same partition of the free cells: a bijection between component ids
    pairs = np.unique(np.column_stack([fine[free], coarse]), axis=0)
    assert len(pairs) == len(np.unique(fine[free])) == len(np.unique(coarse))
    # every piece lies in one block
    j, i = np.nonzero(free)
    blocks = (j // block) * 1000 + i // block
    per_piece = np.unique(np.column_stack([lab[free], blocks]), axis=0)
    assert len(per_piece) == graph.n_pieces
    assert np.all(graph.weights > 0)


def _rooms_world():
    scn = family_scenario("rooms", size=50.0, seed=3, n_cases=3)
    return scn, WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)


def test_the_corridor_finds_the_same_way_for_a_fraction_of_the_work():
    """On a 50 m office floor (250 000 cells) the way from each case's start to
    its goal is the same length, within 2 % (the tube's coarse way may pick
    another door than the fine optimum: 1.2 % longer here once), with the
    corridor as over the whole grid; the corridor's search settles under half
    the cells."""
    scn, world = _rooms_world()
    on = Tuning()
    off = Tuning(without=frozenset({"geodesic_corridor"}))
    assert geodesic.uses_corridor(world, on) and not geodesic.uses_corridor(world, off)
    for case in scn.cases:
        ways, work = [], []
        for tuning in (on, off):
            fresh = WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)
            way = geodesic.geodesic_way(fresh, case.start, case.goal, Params(), tuning)
            assert way is not None
            assert fresh.path_clearances(way).min() >= 0.0
            ways.append(polyline_length(way))
            (field,) = [f for f in fresh.memo("geodesic").values() if f is not None]
            work.append(field.settled)
        assert ways[0] == pytest.approx(ways[1], rel=0.02), case.name
        assert work[0] < 0.5 * work[1], (case.name, work)


def test_plans_with_and_without_the_corridor_agree():
    scn, world = _rooms_world()
    prepare(world, scn.params, scn.tuning)
    off = dataclasses.replace(scn.tuning, without=frozenset({"geodesic_corridor"}))
    for case in scn.cases:
        a = plan(world, case.start, case.goal, scn.params, "improved-apf-rs", scn.tuning)
        b = plan(world, case.start, case.goal, scn.params, "improved-apf-rs", off)
        assert a.success and b.success
        assert a.path_length == pytest.approx(b.path_length, rel=0.02)
        assert world.path_clearances(a.path).min() >= 0.0


def test_small_maps_search_the_whole_grid():
    """At most ``tuning.geodesic_corridor_cells`` cells (10 000: a 10 m world
    of 0.1 m cells) the search is the plain one; the paper's 20 m world keeps
    to a corridor, and sensed views of it are searched in Dijkstra's order
    (A*'s only beyond ``tuning.seen_map_focus_cells``)."""
    small = WorldView.from_shapes((10.0, 10.0), 0.2, [Box((5.0, 5.0), (4.0, 0.3))])
    assert not geodesic.uses_corridor(small, Tuning())
    field = geodesic.geodesic_field(small, (5.0, 2.0), Params(), Tuning())
    assert field is not None and field.corridor is None
    assert geodesic.uses_corridor(small, Tuning(geodesic_corridor_cells=1000))
    paper = WorldView.from_shapes((20.0, 20.0), 0.2, [Box((10.0, 10.0), (6.0, 0.3))])
    assert geodesic.uses_corridor(paper, Tuning())
    field = geodesic.geodesic_field(paper, (10.0, 5.0), Params(), Tuning())
    assert field is not None and field.corridor is not None
    seen = paper.with_points(np.array([[10.0, 12.0]]), np.array([0]))
    assert not geodesic.uses_corridor(seen, Tuning())
    assert not geodesic.uses_focused_search(seen, Tuning())
    assert geodesic.uses_focused_search(seen, Tuning(seen_map_focus_cells=1000))


@pytest.mark.parametrize("corridor_on", [True, False])
def test_fields_of_several_goals_share_the_arrays_without_mixing_them(corridor_on):
    """Three goals on one map, asked in turn with two sets of per-cell arrays
    between them: every answer equals that of a field with arrays of its own
    (and, with the corridor, the same corridor)."""
    world = WorldView.from_shapes(
        (30.0, 30.0), 0.2, [Box((15.0, 15.0), (20.0, 0.3)), Box((8.0, 22.0), (0.3, 12.0))]
    )
    tuning = Tuning(geodesic_corridor_cells=1000 if corridor_on else 10**6)
    goals = [(15.0, 5.0), (25.0, 25.0), (3.0, 27.0)]
    shared = [geodesic.geodesic_field(world, g, Params(), tuning) for g in goals]
    assert all(f is not None for f in shared)
    assert shared[0]._pool is shared[1]._pool is shared[2]._pool
    shared[0]._pool.size = 2  # fewer sets than goals: they are taken back and forth
    assert len(shared[0]._pool.sets) <= 2
    rng = np.random.default_rng(0)
    free = np.flatnonzero(shared[0].free.ravel())
    for _ in range(12):
        k = int(rng.integers(3))
        cells = rng.choice(free, size=5, replace=False)
        shared[k].settle(cells)
        alone = WorldView.from_shapes(world.size, world.robot_radius, world.boxes)
        ref = geodesic.geodesic_field(alone, goals[k], Params(), tuning)
        if corridor_on:
            ref.corridor.widen(shared[k].corridor._asked)
            assert np.array_equal(ref.corridor.allowed, shared[k].corridor.allowed)
        ref.settle(cells)
        np.testing.assert_array_equal(shared[k].distances(cells), ref.distances(cells))
    assert len(shared[0]._pool.sets) == 2


def test_prepare_builds_the_map_once():
    scn, world = _rooms_world()
    first = prepare(world, scn.params, scn.tuning)
    graph = world.memo("coarse_graph")
    grid = world.memo("clearance_grid")
    assert first > 0.0 and len(graph) == 1 and len(grid) == 1
    built = next(iter(graph.values()))
    case = scn.cases[0]
    res = plan(world, case.start, case.goal, scn.params, "improved-apf-rs", scn.tuning)
    assert res.success
    assert list(world.memo("coarse_graph").values()) == [built]  # reused, not rebuilt
    # a fresh view is prepared by its first plan, and says so apart from the plan time
    fresh = WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)
    res = plan(fresh, case.start, case.goal, scn.params, "improved-apf-rs", scn.tuning)
    assert res.prepare_ms > 0.0 and len(fresh.memo("coarse_graph")) == 1


def _way_and_work(scn, case, tuning):
    world = WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)
    way = geodesic.geodesic_way(world, case.start, case.goal, Params(), tuning)
    (field,) = [f for f in world.memo("geodesic").values() if f is not None]
    assert way is not None, case.name
    assert world.path_clearances(way).min() >= 0.0, case.name
    return polyline_length(way), field.work, field.corridor


@pytest.mark.parametrize(("family", "size", "seed"), [("rooms", 50.0, 3), ("paper_like", 60.0, 1)])
def test_the_tube_finds_the_same_way_for_less_work(family, size, seed):
    """The corridor as a tube round the taut coarse way (``corridor_tube``)
    finds ways of the slack corridor's length, within 2 %, settling under
    four fifths of its cells (a half in open space, where the slack's ellipse is metres wide)."""
    scn = family_scenario(family, size=size, seed=seed, n_cases=3)
    tube = Tuning()
    slack = Tuning(without=frozenset({"corridor_tube"}))
    work = {"tube": 0, "slack": 0}
    for case in scn.cases:
        a, wa, ca = _way_and_work(scn, case, tube)
        b, wb, cb = _way_and_work(scn, case, slack)
        assert ca.tube and not cb.tube, case.name  # the tube held, no fall-back
        assert a == pytest.approx(b, rel=0.02), case.name
        work["tube"] += wa
        work["slack"] += wb
    assert work["tube"] < 0.8 * work["slack"], work


def test_a_cut_tube_falls_back_to_the_slack(monkeypatch):
    """A tube the fine moves cannot pass (here: one of no blocks at all) is
    found out by the search running dry with the way unsettled, and the search
    goes on in the slack's corridor: the same way as without the tube."""
    scn, _ = _rooms_world()
    case = scn.cases[0]
    slack, _, _ = _way_and_work(scn, case, Tuning(without=frozenset({"corridor_tube"})))

    def no_blocks(*args):
        nbx, nby = args[13], args[14]
        return np.zeros(nbx * nby, dtype=np.bool_)

    monkeypatch.setattr(corridor, "_tube_blocks", no_blocks)
    length, _, cut = _way_and_work(scn, case, Tuning())
    assert not cut.tube  # it fell back
    assert length == pytest.approx(slack, rel=1e-9)
    # without the fall-back the cut tube leaves no way
    from apf_mujoco.planning.geodesic_field import GeodesicField

    monkeypatch.setattr(GeodesicField, "_leave_a_cut_tube", lambda self, *a: None)
    world = WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)
    assert geodesic.geodesic_way(world, case.start, case.goal, Params(), Tuning()) is None


@pytest.mark.parametrize("tube", [True, False])
def test_the_search_from_the_goal_stops_short_and_gives_the_same_corridor(tube):
    """The coarse search from the goal goes only as far as the pieces asked
    about need (and further when later ones do): the corridor it gives, tube
    or slack, is the one the whole search gives, question after question."""
    scn, world = _rooms_world()
    tuning = Tuning() if tube else Tuning(without=frozenset({"corridor_tube"}))
    field = geodesic.geodesic_field(world, scn.cases[0].goal, Params(), tuning)
    c = field.corridor
    assert c.tube == tube
    args = (c.graph, c._goal_pieces, c._goal_d, c._free)
    short, whole = corridor.Corridor(*args), corridor.Corridor(*args)
    full = whole.from_goal  # searched whole before any question
    rng = np.random.default_rng(1)
    reachable = np.flatnonzero(np.isfinite(full))
    near = reachable[np.argsort(full[reachable])][: len(reachable) // 6]
    went = []
    for pool in (near, near, reachable, reachable):  # near the goal first, then anywhere
        asked = rng.choice(pool, size=3, replace=False)
        short.widen(asked)
        whole.widen(asked)
        went.append(short._searched_to)
        # no further than the slack's limit of the farthest piece asked so far
        margin = corridor.CORRIDOR_MARGIN_BLOCKS * c.graph.block * c.graph.h
        far = (1.0 + corridor.CORRIDOR_SLACK) * full[short._asked].max() + margin
        assert went[-1] <= far + 1e-9
        np.testing.assert_array_equal(short.allowed, whole.allowed)
        # exact wherever the distance plus the A* bound is within the limit
        boxes = corridor.target_boxes(c.graph.centres[short._searched_for])
        bound = np.array([corridor._to_boxes(x, y, boxes) for x, y in c.graph.centres])
        exact = np.isfinite(short._from_goal) & (short._from_goal + bound <= short._searched_to)
        np.testing.assert_array_equal(short._from_goal[exact], full[exact])
        assert (short._from_goal >= full).all()  # and never below the true distance
    assert np.isfinite(went[0]) and went[0] < 0.5 * full[reachable].max()  # it stopped short
    assert short.reachable(asked) and whole.reachable(asked)


def test_target_boxes_hold_every_point():
    rng = np.random.default_rng(4)
    for n in (1, 5, 16, 17, 300):
        pts = rng.uniform(0.0, 50.0, (n, 2))
        boxes = corridor.target_boxes(pts)
        assert 1 <= len(boxes) <= corridor.TARGET_BOXES
        inside = (
            (boxes[None, :, 0] <= pts[:, None, 0])
            & (pts[:, None, 0] <= boxes[None, :, 2])
            & (boxes[None, :, 1] <= pts[:, None, 1])
            & (pts[:, None, 1] <= boxes[None, :, 3])
        )
        assert inside.any(axis=1).all()


def test_the_search_from_the_goal_runs_towards_the_pieces_asked():
    """A*'s order: to a piece across the floor the coarse search reaches (sets a
    distance for) under half the pieces Dijkstra's order does to the same
    limit, with the same exact distances on the way."""
    scn, world = _rooms_world()
    field = geodesic.geodesic_field(world, scn.cases[0].goal, Params(), Tuning())
    c = field.corridor
    g = c.graph
    full, _ = g.distances_from(c._goal_pieces, c._goal_d)
    reachable = np.flatnonzero(np.isfinite(full))
    far = reachable[np.argsort(full[reachable])][int(0.9 * len(reachable)) :][:1]
    towards, limit = g.distances_towards(c._goal_pieces, c._goal_d, far, 0.02, 0.8)
    assert math.isfinite(limit) and towards[far[0]] == full[far[0]]
    around, _ = g.distances_from(c._goal_pieces, c._goal_d, limit=limit)
    n_towards, n_around = np.isfinite(towards).sum(), np.isfinite(around).sum()
    assert n_towards < 0.5 * n_around, (n_towards, n_around)
    assert (towards >= full).all()
