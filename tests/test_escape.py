"""The escape memory (stops, directions, leave points) shared by the one-shot planner
and the replanner: each rule, and a world where switching the memory off makes the
planner fail."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from apf_mujoco.planning.escape import EscapeState
from apf_mujoco.planning.planners import plan_case
from apf_mujoco.planning.replanning import Replanner
from apf_mujoco.planning.scenario import Params, Tuning, load_scenario

DATA = Path(__file__).resolve().parent / "data"


def test_best_stop_and_leave_threshold():
    m = EscapeState(Params())
    e1 = m.begin(np.array([1.0, 1.0]), 8.0, clearance=0.5)
    assert e1.leave_below == pytest.approx(8.0 - 0.1)  # one step closer than the best stop
    e2 = m.begin(np.array([2.0, 1.0]), 9.0, clearance=0.5)  # a worse stop keeps the best
    assert e2.leave_below == pytest.approx(8.0 - 0.1)
    e3 = m.begin(np.array([3.0, 1.0]), 5.0, clearance=0.5)
    assert e3.leave_below == pytest.approx(5.0 - 0.1)


def test_wall_clearance_is_d0_unless_stuck_closer():
    m = EscapeState(Params(D0=0.2), Tuning(close_wall_fraction=0.9, min_wall_offset=0.02))
    q = np.zeros(2)
    assert m.begin(q, 5.0, clearance=0.35).offset == 0.2
    assert m.begin(q, 5.0, clearance=0.1).offset == pytest.approx(0.09)
    assert m.begin(q, 5.0, clearance=0.005).offset == 0.02
    assert m.begin(q, 5.0, clearance=0.35).fallback_offset == 0.1


def test_a_repeated_stop_keeps_the_direction_of_the_nearest_earlier_stop():
    m = EscapeState(Params(step=0.1), Tuning(repeat_stop_steps=3.0))  # 0.3 m
    a = m.begin(np.array([0.0, 0.0]), 5.0, 1.0)
    assert a.direction == 0  # nothing to keep: choose a side
    m.chose(a, +1, "shorter")
    b = m.begin(np.array([1.0, 0.0]), 5.0, 1.0)
    assert b.direction == 0
    m.chose(b, -1, "shorter")
    assert m.begin(np.array([0.25, 0.0]), 5.0, 1.0).direction == +1
    assert m.begin(np.array([0.8, 0.0]), 5.0, 1.0).direction == -1
    assert m.begin(np.array([0.5, 0.0]), 5.0, 1.0).direction == 0  # 0.5 m from both
    assert m.rules == ["shorter", "shorter"]


def test_leave_points_are_remembered():
    m = EscapeState(Params())
    assert m.avoid.shape == (0, 2)
    m.left_at(np.array([1.0, 2.0]))
    m.left_at((3.0, 4.0))
    assert m.avoid.tolist() == [[1.0, 2.0], [3.0, 4.0]]


def test_replanner_and_planner_share_the_one_escape_state():
    scn = load_scenario(DATA / "escape_memory.yaml")
    rp = Replanner(scn, scn.cases[0])
    assert isinstance(rp.escape, EscapeState)
    assert rp.escape.tuning is scn.tuning and rp.escape.params is scn.params


@pytest.mark.parametrize("planner", ["improved-apf", "improved-apf-rs"])
def test_leave_point_memory_is_what_solves_this_world(planner):
    """In this world the APF leads from a wall's leave point back into the minimum
    it escaped. With the memory the robot leaves elsewhere and gets there; without
    it (a vanishing ``avoid_radius``), it leaves at the same point again and again
    until the step budget is spent. (Budget: two world perimeters, 1600 steps.)"""
    scn = load_scenario(DATA / "escape_memory.yaml")
    # the paper's wall-following escape (rules "ours" escape along the geodesic)
    scn = dataclasses.replace(scn, tuning=Tuning(budget_perimeters=2.0, rules="paper"))
    case = scn.cases[0]
    ok = plan_case(scn, case, planner)
    assert ok.success, ok.reason
    assert ok.wall_follows <= 8
    assert ok.path_length < 30.0
    forgetful = dataclasses.replace(
        scn, tuning=Tuning(budget_perimeters=2.0, avoid_radius=1e-9, rules="paper")
    )
    bad = plan_case(forgetful, case, planner)
    assert not bad.success
    assert bad.reason == "max_steps"
    assert bad.wall_follows > 50
