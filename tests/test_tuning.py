"""The tuning config: validated, settable from a scenario file, honoured by every planner."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from apf_mujoco.planning.planners import PLANNERS, PlannerError, plan, plan_case
from apf_mujoco.planning.replanning import Replanner
from apf_mujoco.planning.scenario import (
    Box,
    Params,
    ScenarioError,
    Tuning,
    TuningError,
    scenario_from_dict,
)
from apf_mujoco.planning.world import WorldView


def _doc(**extra) -> dict:
    return {
        "format": 1,
        "name": "t",
        "world": {"size": [10.0, 6.0]},
        "obstacles": [{"type": "box", "center": [5.0, 3.0], "size": [0.4, 3.0]}],
        "cases": [{"name": "c", "start": [1.0, 3.0], "goal": [9.0, 3.0]}],
        **extra,
    }


def test_defaults_and_as_dict_cover_every_field():
    t = Tuning()
    d = t.as_dict()
    assert set(d) == {f.name for f in dataclasses.fields(Tuning)}
    assert d["avoid_radius"] == 0.3 and d["stall_steps"] == 60
    assert Tuning(**d) == t  # round trip


@pytest.mark.parametrize(
    ("field", "value", "problem"),
    [
        ("avoid_radius", -0.1, "must be > 0"),
        ("avoid_radius", float("nan"), "finite"),
        ("stall_steps", 0, "integer >= 1"),
        ("stall_steps", 2.5, "integer >= 1"),
        ("leave_clearance_fraction", 1.5, "fraction"),
        ("force_eps", True, "finite number"),
    ],
)
def test_bad_values_name_the_field(field, value, problem):
    with pytest.raises(TuningError, match=rf"^tuning\.{field}: .*{problem}"):
        Tuning(**{field: value})


def test_scenario_file_block_is_read_and_validated():
    scn = scenario_from_dict(_doc(tuning={"avoid_radius": 1, "stall_steps": 10}))
    assert scn.tuning.avoid_radius == 1.0 and isinstance(scn.tuning.avoid_radius, float)
    assert scn.tuning.stall_steps == 10
    assert scenario_from_dict(_doc()).tuning == Tuning()
    with pytest.raises(ScenarioError) as e:
        scenario_from_dict(_doc(tuning={"avoid_radiuss": 1.0}), "f.yaml")
    assert str(e.value).startswith("f.yaml: tuning.avoid_radiuss: unknown key")
    with pytest.raises(ScenarioError) as e:
        scenario_from_dict(_doc(tuning={"stall_steps": -3}), "f.yaml")
    assert str(e.value) == "f.yaml: tuning.stall_steps: must be an integer >= 1, got -3"
    with pytest.raises(ScenarioError, match=r"tuning\.progress_min: must be a number"):
        scenario_from_dict(_doc(tuning={"progress_min": "x"}), "f.yaml")


@pytest.mark.parametrize("planner", PLANNERS)
def test_plan_honours_the_step_budget_of_its_tuning(planner):
    scn = scenario_from_dict(_doc())
    ok = plan_case(scn, scn.cases[0], planner)
    tiny = dataclasses.replace(scn, tuning=Tuning(budget_perimeters=0.05))  # 16 steps
    short = plan_case(tiny, tiny.cases[0], planner)
    if planner != "apf":  # the traditional APF stops at the wall's local minimum anyway
        assert ok.success
        assert not short.success and short.reason == "max_steps"
        assert len(short.apf_path) <= 17


def test_stuck_thresholds_come_from_the_tuning():
    """A force threshold above the attraction's saturated magnitude k*d makes
    every point a local minimum (eq. (14)): the traditional APF stops at once."""
    world = WorldView.from_shapes((10.0, 6.0), 0.2, [Box((5.0, 3.0), (0.4, 3.0))])
    free = plan(world, (1.0, 1.0), (9.0, 1.0), Params(), "apf")
    assert free.success
    stuck = plan(world, (1.0, 1.0), (9.0, 1.0), Params(), "apf", Tuning(force_eps=10.0))
    assert not stuck.success and stuck.reason == "local_minimum"
    assert len(stuck.apf_path) == 1


def test_plan_rejects_a_tuning_of_the_wrong_type():
    world = WorldView.from_shapes((10.0, 6.0), 0.2, [])
    with pytest.raises(PlannerError, match="tuning: expected a Tuning"):
        plan(world, (1.0, 1.0), (9.0, 1.0), Params(), "improved-apf", {"avoid_radius": 1.0})


def test_replanner_takes_its_stall_window_from_the_scenario():
    scn = scenario_from_dict(_doc(tuning={"stall_steps": 5}))
    rp = Replanner(scn, scn.cases[0])
    assert rp.progress.maxlen == 5
    for _ in range(4):
        assert not rp._stalled(8.0)
    assert rp._stalled(8.0)  # five control steps without progress


def test_replanner_takes_a_tuning_of_its_own():
    scn = scenario_from_dict(_doc(tuning={"stall_steps": 5}))
    rp = Replanner(scn, scn.cases[0], tuning=Tuning(stall_steps=7))
    assert rp.progress.maxlen == 7 and rp.escape.tuning.stall_steps == 7
    with pytest.raises(PlannerError, match="tuning: expected a Tuning"):
        Replanner(scn, scn.cases[0], tuning={"stall_steps": 7})


def test_sensed_side_rule_d_threshold_comes_from_the_tuning():
    """A tendency 20 degrees off the wall normal is rule (c) by default (10 degrees)
    and rule (d) when the perpendicular band is widened to 30 degrees."""
    from apf_mujoco.planning.perception import scan_obstacles, simulate_scan
    from apf_mujoco.planning.wall_following import choose_side_sensed

    wall = Box((6.0, 5.0), (0.4, 30.0))  # longer than the sensing range: no side visible
    scan = simulate_scan((5.0, 5.0), [wall], 3.0, 72)
    pts, groups = scan_obstacles(scan)
    world = WorldView((20.0, 10.0), 0.2, points=pts, groups=groups, border=False)
    a = np.radians(20.0)
    tendency = np.array([np.cos(a), np.sin(a)])  # into the wall (normal -x), 20 deg off
    rng = np.random.default_rng(0)
    q, goal = (5.0, 5.0), (9.0, 5.0)
    assert choose_side_sensed(world, scan, q, goal, tendency, rng).rule == "c"
    wide = Tuning(perpendicular_deg=30.0)
    assert choose_side_sensed(world, scan, q, goal, tendency, rng, wide).rule == "d"
