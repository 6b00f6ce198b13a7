"""Closed loop in MuJoCo on the packaged example scenarios (issues: MuJoCo loop,
dynamic worlds). The contract files of ``../shared`` are driven in ``test_contract.py``.

Each case is driven with ``improved-apf-rs``: the simulated robot must reach the
target with zero robot-obstacle contacts (checked by MuJoCo at every physics
step). For the static known-world cases it plans once and the driven path must
stay within ``TRACKING_TOLERANCE`` of the planned RS path; the other cases
replan every control step from the rangefinders.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from checks import segment_cspace_clearance
from conftest import example_scenario, known_cases

from apf_mujoco.sim.controller import polyline_distance
from apf_mujoco.sim.episode import run_episode

#: Largest allowed distance (m) of the driven robot centre from the planned path.
TRACKING_TOLERANCE = 0.05

STATIC = known_cases("paper_like") + known_cases("traps")
DYNAMIC = [("dynamic", c.name) for c in example_scenario("dynamic").cases] + [
    ("traps", "u-trap-unknown")
]


def _no_contact(res) -> None:
    assert not res.collided, res.contacts
    assert res.contacts == []
    assert res.min_clearance > 0.0


@pytest.mark.parametrize(("scn_name", "case_name"), STATIC)
def test_static_known_cases_are_driven_without_contact(scn_name, case_name):
    scn = example_scenario(scn_name)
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
    scn = example_scenario(scn_name)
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
    if scn.moving_obstacles and case.knowledge != "known":
        # the route meets a moving obstacle the planner knows only from its rangefinders
        assert _closest_approach(scn, res) < scn.sensing.range


def _closest_approach(scn, res) -> float:
    """Least workspace gap (shapely) between the robot disc and a moving obstacle."""
    from checks import workspace_distance
    from shapely.geometry import Point

    dt = res.sim_time_s / res.n_control_steps
    return min(
        workspace_distance(Point(q), m.shape_at(k * dt)) - scn.robot.radius
        for k, q in enumerate(res.path)
        for m in scn.moving_obstacles
    )


def test_unknown_world_works_from_sensing_alone():
    """The unknown-world run is the same when the planner is handed no obstacles."""
    scn = example_scenario("traps")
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
    # and it had to go round the U (the straight line is blocked): beyond the far
    # end, measured across the line, of an obstacle that blocks it
    driven = np.asarray(a.path)
    assert segment_cspace_clearance(case.start, case.goal, scn) < 0
    lo, hi = _blocking_extent(scn, case)
    offsets = _across(driven, case)
    assert offsets.max() > hi + scn.robot.radius or offsets.min() < lo - scn.robot.radius


def _across(points, case) -> np.ndarray:
    """Signed distances of ``points`` from the straight start-goal line."""
    s, g = np.asarray(case.start, float), np.asarray(case.goal, float)
    u = (g - s) / np.hypot(*(g - s))
    return (np.asarray(points, float) - s) @ np.array([-u[1], u[0]])


def _blocking_extent(scn, case) -> tuple[float, float]:
    """Across-the-line extent (least low, greatest high) of the obstacles that the
    straight start-goal segment runs into: going round means passing beyond it."""
    from checks import workspace_distance
    from shapely.geometry import LineString

    from apf_mujoco.planning.scenario import Box

    seg = LineString([case.start, case.goal])
    lo, hi = math.inf, -math.inf
    for shape in scn.obstacles:
        if workspace_distance(seg, shape) >= scn.robot.radius:
            continue  # the robot passes this one on the straight line
        if isinstance(shape, Box):
            off = _across(Box.corners(shape), case)
            a, b = off.min(), off.max()
        else:  # a cylinder: its centre +- radius across the line
            off = _across([shape.center], case)[0]
            a, b = off - shape.radius, off + shape.radius
        lo, hi = min(lo, a), max(hi, b)
    assert hi > lo, "nothing blocks the straight line"
    return lo, hi


def test_replanning_counts_time_steps_with_and_without_rs():
    scn = example_scenario("dynamic")
    case = scn.case("d2")
    rs = run_episode(scn, case, "improved-apf-rs")
    plain = run_episode(scn, case, "improved-apf")
    assert rs.success and plain.success
    assert rs.n_control_steps < plain.n_control_steps  # RS reaches the moving target sooner


def test_episode_is_deterministic_under_a_seed():
    scn = example_scenario("traps")
    case = scn.case("u-trap-unknown")
    a = run_episode(scn, case, seed=3)
    b = run_episode(scn, case, seed=3)
    assert a.path == b.path and a.wall_rules == b.wall_rules


def test_bad_inputs_to_the_episode_are_clear_errors():
    import dataclasses

    from apf_mujoco.planning.planners import PlannerError
    from apf_mujoco.planning.replanning import Replanner

    scn = example_scenario("dynamic")
    case = scn.case("unknown-static")
    with pytest.raises(PlannerError, match=r"target: .*finite"):
        Replanner(scn, case).update(0.0, (1.0, 1.0), (float("nan"), 2.0))
    with pytest.raises(ValueError, match="whole number of physics steps"):
        run_episode(scn, case, control_hz=7.0)
    static = example_scenario("paper_like")
    bad = dataclasses.replace(static.cases[0], start=(float("inf"), 1.0))
    with pytest.raises(PlannerError, match="start: not finite"):
        run_episode(static, bad)
