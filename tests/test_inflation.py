"""The footprint's inflation margin, ``tuning.inflation`` (:mod:`apf_mujoco.planning.inflation`).

A room with a pillar and a wall across it with a door of 0.6 m: the C-space
gap of the door is 0.2 m wide (its middle 0.1 m from both jambs), narrower than
``2 D0`` and than twice any inflation. With ``inflation: 0.3`` the plan keeps
0.3 m from every obstacle where the room is wide, and passes the door in its
middle; without it the plan comes to about ``D0`` of the pillar. An inflation
the door cannot give still plans through it; 0 (and anything up to ``D0``, and
rules ``paper``) plans exactly as without the field.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from apf_mujoco.planning import inflation as inflation_module
from apf_mujoco.planning.geodesic import geodesic_way
from apf_mujoco.planning.planners import plan
from apf_mujoco.planning.scenario import Box, Params, ScenarioError, Tuning
from apf_mujoco.planning.scenario.tuning import TuningError
from apf_mujoco.planning.scenario.validate import scenario_from_dict
from apf_mujoco.planning.world import WorldView

RADIUS = 0.2
#: The door: wall at x = 5 (0.1 m thick), its gap from y = 1.7 to 2.3.
DOOR_X, DOOR_LO, DOOR_HI = 5.0, 1.7, 2.3
DOOR_MIDDLE = 0.5 * (DOOR_HI - DOOR_LO) - RADIUS  # 0.1 m of C-space clearance
START, GOAL = (1.0, 0.6), (9.0, 3.4)


def _world() -> WorldView:
    shapes = [
        Box((DOOR_X, 0.5 * DOOR_LO), (0.1, DOOR_LO)),
        Box((DOOR_X, 0.5 * (4.0 + DOOR_HI)), (0.1, 4.0 - DOOR_HI)),
        Box((2.5, 1.3), (0.6, 0.6)),  # a pillar in the way
        Box((7.5, 2.9), (0.6, 0.6)),
    ]
    return WorldView.from_shapes((10.0, 4.0), RADIUS, shapes)


def _samples(path: np.ndarray, ds: float = 0.01) -> np.ndarray:
    out = [path[:1]]
    for a, b in itertools.pairwise(path):
        n = max(1, math.ceil(float(np.hypot(*(b - a))) / ds))
        out.append(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    return np.vstack(out)


def _plan(inflation: float, **kw):
    world = _world()
    res = plan(world, START, GOAL, Params(), tuning=Tuning(inflation=inflation, **kw))
    assert res.success, res.reason
    pts = _samples(np.asarray(res.path))
    return world, pts, world.clearances(pts)


def _wide(pts: np.ndarray) -> np.ndarray:
    """The samples away from the door and the ends (where 0.3 m is free all round)."""
    return (np.abs(pts[:, 0] - DOOR_X) > 0.8) & (pts[:, 0] > 1.4) & (pts[:, 0] < 8.6)


def _at_door(pts: np.ndarray) -> np.ndarray:
    return np.abs(pts[:, 0] - DOOR_X) <= 0.05


def test_inflated_plan_keeps_the_margin_where_wide_and_the_middle_of_the_door():
    _, pts, clr = _plan(0.3)
    assert clr.min() > 0.0
    assert clr[_wide(pts)].min() >= 0.3 * 0.98  # RS's tolerance of rules ours
    door = clr[_at_door(pts)]
    assert len(door) and door.min() >= 0.9 * DOOR_MIDDLE
    ys = pts[_at_door(pts), 1]
    assert np.abs(ys - 0.5 * (DOOR_LO + DOOR_HI)).max() <= 0.01


def test_without_inflation_the_same_plan_comes_closer():
    _, pts, clr = _plan(0.0)
    assert clr[_wide(pts)].min() < 0.25  # about D0 = 0.2 round the pillars


def test_an_inflation_the_door_cannot_give_still_goes_through_its_middle():
    _, pts, clr = _plan(1.0)
    assert _at_door(pts).any()
    assert clr[_at_door(pts)].min() >= 0.9 * DOOR_MIDDLE
    assert clr[_wide(pts)].min() >= 0.2 * 0.98  # never below what D0 alone keeps


def test_the_inflated_length_costs_little():
    def length(inflation):
        world = _world()
        p = np.asarray(plan(world, START, GOAL, Params(), tuning=Tuning(inflation=inflation)).path)
        return float(np.hypot(*np.diff(p, axis=0).T).sum())

    assert length(0.3) <= 1.05 * length(0.0)


@pytest.mark.parametrize("inflation", [0.0, 0.1, 0.2])
def test_no_inflation_above_d0_is_exactly_the_plan_without_it(inflation):
    base = plan(_world(), START, GOAL, Params(), tuning=Tuning())
    res = plan(_world(), START, GOAL, Params(), tuning=Tuning(inflation=inflation))
    np.testing.assert_array_equal(res.path, base.path)
    np.testing.assert_array_equal(res.apf_path, base.apf_path)


def test_rules_paper_ignore_the_inflation():
    base = plan(_world(), START, GOAL, Params(), tuning=Tuning(rules="paper"))
    res = plan(_world(), START, GOAL, Params(), tuning=Tuning(rules="paper", inflation=0.5))
    np.testing.assert_array_equal(res.path, base.path)
    paper = Tuning(rules="paper", inflation=0.5)
    assert inflation_module.preferred_clearance(Params(), paper) == Params().D0


def test_the_geodesic_keeps_the_inflation_along_a_wall():
    """The way round a wall (the escapes of rules ours) runs at the preferred clearance."""
    world = WorldView.from_shapes((8.0, 7.0), RADIUS, [Box((4.0, 2.5), (0.2, 5.0))])

    def least(tuning):
        way = geodesic_way(world, (2.0, 2.0), (6.0, 2.0), Params(), tuning)
        assert way is not None
        pts = _samples(way)
        inner = (np.hypot(*(pts - (2.0, 2.0)).T) > 0.5) & (np.hypot(*(pts - (6.0, 2.0)).T) > 0.5)
        return float(world.clearances(pts[inner]).min())

    assert least(Tuning(inflation=0.5)) >= 0.5 * 0.95  # cells of 0.1 m, pulled taut
    assert least(Tuning()) < 0.25


def test_smoothing_never_costs_clearance_and_centres_a_gap():
    """:func:`smooth_clearance` on a chord that grazes a door's jamb: through
    the middle, and no stretch less clear than before."""
    world = _world()
    path = np.array([[4.0, 1.62], [6.0, 2.38]])  # through the door, near both jambs
    before = float(world.path_clearances(path).min())
    out = inflation_module.smooth_clearance(path, world, 0.3)
    np.testing.assert_array_equal(out[0], path[0])
    np.testing.assert_array_equal(out[-1], path[-1])
    clr = world.clearances(_samples(out))
    assert clr.min() >= before
    pts = _samples(out)
    assert clr[_at_door(pts)].min() >= 0.9 * DOOR_MIDDLE


@pytest.mark.parametrize(
    "value, problem",
    [(-0.1, "[0, 5]"), (5.5, "[0, 5]"), (math.nan, "finite"), (math.inf, "finite"),
     (True, "finite"), ("0.3", "finite")],
)  # fmt: skip
def test_bad_inflations_are_refused_naming_the_field(value, problem):
    with pytest.raises(TuningError, match=r"tuning\.inflation") as err:
        Tuning(inflation=value)
    assert problem in str(err.value)


def test_the_scenario_files_block_sets_and_checks_it():
    data = {
        "format": 1,
        "name": "door",
        "world": {"size": [10.0, 4.0]},
        "robot": {"radius": RADIUS},
        "obstacles": [],
        "cases": [{"name": "a", "start": [1.0, 1.0], "goal": [9.0, 3.0]}],
    }
    assert scenario_from_dict({**data, "tuning": {"inflation": 0.3}}).tuning.inflation == 0.3
    assert scenario_from_dict(data).tuning.inflation == 0.0
    with pytest.raises(ScenarioError, match=r"tuning\.inflation"):
        scenario_from_dict({**data, "tuning": {"inflation": -1}})
    assert Tuning(inflation=1).as_dict()["inflation"] == 1.0


@pytest.mark.parametrize("value", ["-0.1", "5.5", "nan", "inf", "abc"])
def test_import_map_inflation_out_of_range_names_the_option(tmp_path, capsys, value):
    """``import-map --inflation`` takes what ``tuning.inflation`` takes ([0, 5] m): a
    value beyond is an error naming ``--inflation``, before the map is read."""
    from apf_mujoco import cli

    out = tmp_path / "o.yaml"
    code = cli.main(["import-map", "missing.map", f"--inflation={value}", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert "argument --inflation" in err and "[0, 5]" in err, err
    assert not out.exists()
