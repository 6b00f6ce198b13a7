"""Closed loop in MuJoCo on the shared scenarios (issues: MuJoCo loop, dynamic worlds).

Each case is driven with ``improved-apf-rs``: the simulated robot must reach the
target with zero robot-obstacle contacts (checked by MuJoCo at every physics
step). For the static known-world cases it plans once and the driven path must
stay within ``TRACKING_TOLERANCE`` of the planned RS path; the other cases
replan every control step from the rangefinders.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from checks import segment_cspace_clearance
from conftest import known_cases, shared_scenario

from apf_mujoco.sim.controller import polyline_distance
from apf_mujoco.sim.episode import run_episode

#: Largest allowed distance (m) of the driven robot centre from the planned path.
TRACKING_TOLERANCE = 0.05

STATIC = known_cases("paper_like") + known_cases("traps")
DYNAMIC = [("dynamic", c.name) for c in shared_scenario("dynamic").cases] + [
    ("traps", "u-trap-unknown")
]


def _no_contact(res) -> None:
    assert not res.collided, res.contacts
    assert res.contacts == []
    assert res.min_clearance > 0.0


@pytest.mark.parametrize(("scn_name", "case_name"), STATIC)
def test_static_known_cases_are_driven_without_contact(scn_name, case_name):
    scn = shared_scenario(scn_name)
    case = scn.case(case_name)
    res = run_episode(scn, case, "improved-apf-rs")
    assert res.success, res.reason
    _no_contact(res)
    assert res.n_plans == 1
    driven = np.asarray(res.path)
    assert np.hypot(*(driven[-1] - case.goal)) <= 0.1
    planned = np.asarray(res.planned_path)
    assert polyline_distance(driven, planned).max() <= TRACKING_TOLERANCE
    assert res.max_deviation_from_plan <= TRACKING_TOLERANCE
    assert res.sim_time_s <= case.time_limit


@pytest.mark.parametrize(("scn_name", "case_name"), DYNAMIC)
def test_dynamic_partial_and_unknown_cases_are_reached_without_contact(scn_name, case_name):
    scn = shared_scenario(scn_name)
    case = scn.case(case_name)
    res = run_episode(scn, case, "improved-apf-rs")
    assert res.success, res.reason
    _no_contact(res)
    assert res.n_plans == res.n_control_steps  # replanned every control step
    assert len(res.replan_times_ms) == res.n_control_steps
    # ended on the target's position at that time
    t = res.sim_time_s
    target = case.target_motion.position_at(t) if case.target_motion else case.goal
    assert np.hypot(*(np.asarray(res.path[-1]) - target)) <= 0.1 + 0.05  # last sample lags


def test_unknown_world_works_from_sensing_alone():
    """The unknown-world run is the same when the planner is handed no obstacles."""
    scn = shared_scenario("traps")
    case = scn.case("u-trap-unknown")
    blind = dataclasses.replace(scn, obstacles=())  # what a planner could know: nothing

    from apf_mujoco.planning.replanning import Replanner
    from apf_mujoco.planning.world import WorldView

    assert not WorldView.for_case(scn, case).has_geometry  # structurally nothing known
    assert not Replanner(scn, case).view(0.0, None).has_geometry
    a = run_episode(scn, case, "improved-apf-rs")
    # the simulated world keeps its obstacles: build the scene from the real scenario
    from apf_mujoco.sim.scene import build_scene

    scene = build_scene(scn, case)
    b = run_episode(blind, case, "improved-apf-rs", scene=scene)
    assert a.success and b.success
    assert a.path == b.path  # identical trajectories: obstacles were never used
    # and it had to go round the U (the straight line is blocked)
    driven = np.asarray(a.path)
    assert segment_cspace_clearance(case.start, case.goal, scn) < 0
    assert driven[:, 1].max() > 6.0 or driven[:, 1].min() < 2.0


def test_replanning_counts_time_steps_with_and_without_rs():
    scn = shared_scenario("dynamic")
    case = scn.case("d2")
    rs = run_episode(scn, case, "improved-apf-rs")
    plain = run_episode(scn, case, "improved-apf")
    assert rs.success and plain.success
    assert rs.n_control_steps < plain.n_control_steps  # RS reaches the moving target sooner


def test_episode_is_deterministic_under_a_seed():
    scn = shared_scenario("traps")
    case = scn.case("u-trap-unknown")
    a = run_episode(scn, case, seed=3)
    b = run_episode(scn, case, seed=3)
    assert a.path == b.path and a.wall_rules == b.wall_rules


def test_bad_inputs_to_the_episode_are_clear_errors():
    import dataclasses

    from apf_mujoco.planning.planners import PlannerError
    from apf_mujoco.planning.replanning import Replanner

    scn = shared_scenario("dynamic")
    case = scn.case("unknown-static")
    with pytest.raises(PlannerError, match="target: expected a finite"):
        Replanner(scn, case).update(0.0, (1.0, 1.0), (float("nan"), 2.0))
    with pytest.raises(ValueError, match="whole number of physics steps"):
        run_episode(scn, case, control_hz=7.0)
    static = shared_scenario("paper_like")
    bad = dataclasses.replace(static.cases[0], start=(float("inf"), 1.0))
    with pytest.raises(PlannerError, match="start: not finite"):
        run_episode(static, bad)
