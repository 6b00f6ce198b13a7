"""Passages narrower than the geodesic grid's cell are found when the map is
prepared (:mod:`apf_mujoco.planning.narrow_passages`), and the finer grids they
need are built then -- not by the first plan, nor in a control step."""

from __future__ import annotations

import dataclasses

import pytest

from apf_mujoco.bench.family_benchmark import judge_path
from apf_mujoco.planning.narrow_passages import grid_splits_free_space, prepare_finer_grids
from apf_mujoco.planning.planners import plan, prepare, warm_up
from apf_mujoco.planning.replanning import Replanner
from apf_mujoco.planning.scenario import Params, Tuning, scenario_from_dict
from apf_mujoco.planning.world import WorldView


@pytest.fixture(scope="module", autouse=True)
def _compiled():
    warm_up(sensed=False)


def _wall_world(gap: float, left_end: float = 5.0, knowledge: str = "known", pocket=False):
    """A wall across a 20 m world with one gap ``gap`` m wide starting at
    ``left_end``; with ``pocket``, also a 0.6 x 0.6 m box pressed into the
    lower left corner with a 0.44 m slit to the border (a pocket of C-space
    far smaller than :data:`~apf_mujoco.planning.narrow_passages.LEAST_PIECES`
    blocks)."""
    right = left_end + gap
    obstacles = [
        {"type": "box", "center": [left_end / 2, 10.0], "size": [left_end, 0.2]},
        {"type": "box", "center": [(right + 20.0) / 2, 10.0], "size": [20.0 - right, 0.2]},
    ]
    if pocket:
        obstacles.append({"type": "box", "center": [0.74, 0.74], "size": [0.6, 0.6]})
    return scenario_from_dict(
        {
            "format": 1,
            "name": "wall",
            "world": {"size": [20.0, 20.0]},
            "robot": {"radius": 0.2},
            "obstacles": obstacles,
            "cases": [
                {"name": "c1", "start": [3.0, 5.0], "goal": [15.0, 15.0], "knowledge": knowledge}
            ],
        }
    )


def _grids(world: WorldView) -> list[float]:
    return sorted(h for h, _ in world.memo("clearance_grid"))


def _view(scn):
    return WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)


@pytest.mark.parametrize(
    ("gap", "prepared", "planned"),
    [
        (0.45, [0.05, 0.1], [0.05, 0.1]),  # 0.05 m of C-space: the 0.05 m grid resolves it
        # 0.04 m, centred between the 0.05 m grid's cells: only 0.025 m does
        (0.44, [0.025, 0.05, 0.1], [0.025, 0.05, 0.1]),
        (1.0, [0.1], [0.1]),  # 0.6 m: the 0.1 m grid resolves it
    ],
)
def test_preparing_a_map_builds_the_finer_grid_its_passages_need(gap, prepared, planned):
    """The map's preparation tells whether the 0.1 m grid cuts the free C-space
    and builds each finer level while the one before still does; the plan
    through the gap then builds no grid of its own, and goes through it."""
    left_end = 5.015 if gap == 0.44 else 5.0
    scn = _wall_world(gap, left_end)
    world = _view(scn)
    prepare(world, scn.params, scn.tuning)
    assert _grids(world) == prepared
    assert grid_splits_free_space(world, scn.params, scn.tuning) == (len(prepared) > 1)
    res = plan(world, (3.0, 5.0), (15.0, 15.0), scn.params, "improved-apf-rs", scn.tuning)
    assert res.success, res.reason
    assert _grids(world) == planned
    ok, why, clear = judge_path(scn, (3.0, 5.0), (15.0, 15.0), res.path)
    assert ok, why
    if gap < 1.0:
        assert 0.0 < clear <= 0.5 * (gap - 0.4) + 1e-9  # through the gap


def test_without_the_preparation_the_first_plan_builds_the_finer_grid():
    """The same slot, the view not prepared by :func:`prepare_finer_grids` (as
    before it): the plan itself builds the finer grid -- what preparing spares it."""
    scn = _wall_world(0.45)
    world = _view(scn)
    from apf_mujoco.planning.geodesic import prepare_geodesic

    prepare_geodesic(world, scn.params, scn.tuning)
    assert _grids(world) == [0.1]
    res = plan(world, (3.0, 5.0), (15.0, 15.0), scn.params, "improved-apf-rs", scn.tuning)
    assert res.success, res.reason
    assert _grids(world) == [0.05, 0.1]


def test_a_small_pocket_behind_a_slit_builds_no_finer_grid():
    """A pocket of a few cells behind a slit narrower than the cell is a split of
    the free C-space too, but of less than LEAST_PIECES blocks: preparing builds
    nothing for it (a plan into it would build its grid itself)."""
    scn = _wall_world(1.0, pocket=True)
    world = _view(scn)
    assert prepare_finer_grids(world, scn.params, scn.tuning) == 0
    assert _grids(world) == [0.1]


def test_finer_grids_are_built_only_for_rules_ours_with_the_mechanism_on():
    scn = _wall_world(0.45)
    off = dataclasses.replace(Tuning(), without=("finer_grid",))
    world = _view(scn)
    assert prepare_finer_grids(world, Params(), off) == 0
    prepare(world, scn.params, dataclasses.replace(scn.tuning, rules="paper"))
    assert world.memo("clearance_grid") == {}


def test_a_partial_worlds_preparation_builds_its_static_maps_finer_grids():
    """Partially known: the replanner's preparation builds the static map's finer
    grid (the seen-map escape searches it where its own grid finds no way:
    ``SeenMapEscape.finer_way_from``), so no control step builds it."""
    scn = _wall_world(0.45, knowledge="partial")
    rp = Replanner(scn, scn.case("c1"), "improved-apf-rs")
    rp.prepare()
    assert 0.05 in _grids(rp.static_view)
    unknown = _wall_world(0.45, knowledge="unknown")
    ru = Replanner(unknown, unknown.case("c1"), "improved-apf-rs")
    ru.prepare()
    assert 0.05 not in _grids(ru.static_view)


def _calls_of(monkeypatch, name: str) -> list:
    """The calls of ``narrow_passages.<name>`` from now on (one entry each)."""
    from apf_mujoco.planning import narrow_passages

    calls = []
    function = getattr(narrow_passages, name)

    def counted(*args):
        calls.append(1)
        return function(*args)

    monkeypatch.setattr(narrow_passages, name, counted)
    return calls


def test_a_prepared_view_is_not_tested_again(monkeypatch):
    """Every plan prepares its view first (outside its clock, inside the
    caller's wait): the test for narrow passages runs once per view, not per plan."""
    calls = _calls_of(monkeypatch, "_component_cells")
    scn = _wall_world(0.45)
    world = _view(scn)
    for gx in (15.0, 12.0, 17.0):
        res = plan(world, (3.0, 5.0), (gx, 15.0), scn.params, "improved-apf-rs", scn.tuning)
        assert res.success, res.reason
    assert len(calls) == 2  # the 0.1 m grid, then the 0.05 m one (which resolves the slot)


@pytest.mark.parametrize("gap", [0.45, 1.0])  # a map with a narrow passage and one without
def test_a_prepared_view_prepared_again_makes_no_finer_tuning(monkeypatch, gap):
    """Preparing a view prepared before (every plan does) does not walk the
    finer levels again: no finer tuning made (each a validated ``Tuning``: some
    65 of the 75 us of preparing a prepared ``paper_like`` view), the grids as they were."""
    calls = _calls_of(monkeypatch, "finer_tunings")
    scn = _wall_world(gap)
    world = _view(scn)
    first = prepare_finer_grids(world, scn.params, scn.tuning)
    grids = _grids(world)
    assert (first, len(calls)) == ((1, 1) if gap < 0.5 else (0, 1))
    assert prepare_finer_grids(world, scn.params, scn.tuning) == 0
    assert len(calls) == 1 and _grids(world) == grids
    coarser = dataclasses.replace(scn.tuning, geodesic_cell=0.2)  # another grid: tested anew
    prepare_finer_grids(world, scn.params, coarser)
    assert len(calls) == 2


def test_on_a_big_map_preparing_builds_the_first_finer_level_only():
    """A 100 x 20 m world, whose 0.025 m grid would have 3.2 million cells (over
    the 1 million of the map's own grid's budget): preparing builds the 0.05 m
    level of a 0.04 m passage's grids, and the plan the 0.025 m one it needs,
    as before."""
    scn = _wall_world(0.44, 5.015)
    scn = dataclasses.replace(scn, world_size=(100.0, 20.0))
    shapes = list(scn.obstacles)
    shapes[1] = dataclasses.replace(
        shapes[1], center=((5.455 + 100.0) / 2, 10.0), size=(100.0 - 5.455, 0.2)
    )
    world = WorldView.from_shapes(scn.world_size, scn.robot.radius, shapes)
    assert prepare_finer_grids(world, scn.params, scn.tuning) == 1
    assert _grids(world) == [0.05, 0.1]
    res = plan(world, (3.0, 5.0), (15.0, 15.0), scn.params, "improved-apf-rs", scn.tuning)
    assert res.success, res.reason
    assert _grids(world) == [0.025, 0.05, 0.1]
