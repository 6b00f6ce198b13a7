"""Closed-loop episodes: plan, drive in MuJoCo, end on goal/collision/timeout.

(issue: MuJoCo closed loop)
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from conftest import RESULT_FIELDS, example_scenario

from apf_mujoco.planning.planners import PlanResult
from apf_mujoco.planning.scenario import scenario_from_dict
from apf_mujoco.sim.controller import polyline_distance
from apf_mujoco.sim.episode import run_episode


def _fake_plan(path) -> PlanResult:
    path = np.asarray(path, float)
    return PlanResult("improved-apf-rs", True, "", path, path, 0.0)


def _world(moving=(), time_limit=60.0, start=(1.0, 2.0), goal=(9.0, 2.0)):
    return scenario_from_dict(
        {
            "format": 1,
            "name": "box-world",
            "world": {"size": [10.0, 6.0]},
            "obstacles": [{"type": "box", "center": [5.0, 4.0], "size": [1.0, 1.0]}],
            "moving_obstacles": list(moving),
            "cases": [
                {"name": "c", "start": list(start), "goal": list(goal), "time_limit": time_limit}
            ],
        }
    )


def test_known_case_reaches_the_goal():
    scn = example_scenario("paper_like")
    case = scn.case("c3")
    res = run_episode(scn, case)
    assert res.success and not res.collided and res.reason == ""
    assert res.path[0] == list(case.start)
    assert math.dist(res.path[-1], case.goal) <= 0.1
    assert res.final_distance <= 0.1
    assert res.max_deviation_from_plan < 0.05
    assert res.max_deviation_from_plan == pytest.approx(
        polyline_distance(np.array(res.path), np.array(res.planned_path)).max()
    )
    assert res.min_clearance > 0.0
    assert res.path_length == pytest.approx(
        float(np.sum(np.linalg.norm(np.diff(np.array(res.path), axis=0), axis=1)))
    )
    assert res.path_length >= math.dist(case.start, case.goal) - 0.1
    assert len(res.path) == res.n_control_steps + 1
    assert 0.0 < res.sim_time_s < case.time_limit
    out = res.to_json_dict()
    assert set(out) >= RESULT_FIELDS
    assert out["scenario"] == "paper-like" and out["case"] == "c3"
    assert out["planner"] == "improved-apf-rs"
    json.dumps(out, allow_nan=False)


def test_unreachable_case_fails_without_driving():
    scn = example_scenario("unreachable")
    res = run_episode(scn, scn.cases[0])
    assert not res.success and not res.collided
    assert res.reason == "unreachable"
    assert res.sim_time_s == 0.0 and res.n_control_steps == 0
    assert res.path == [list(scn.cases[0].start)]
    json.dumps(res.to_json_dict(), allow_nan=False)


def test_driving_into_an_obstacle_is_a_collision():
    scn = _world(start=(5.0, 2.0), goal=(5.0, 5.5))
    plan = _fake_plan([[5.0, 2.0], [5.0, 5.5]])  # straight through the box
    # the tracker alone: without its clearance filter it drives where the path says
    res = run_episode(scn, scn.cases[0], plan=plan, clearance_filter=False)
    assert res.collided and not res.success
    assert res.reason == "collision"
    assert res.contacts == [("robot/disc", "obstacle_0")]
    # stopped at the first touching physics step: the disc barely overlaps the box
    y = res.path[-1][1]
    assert 3.5 - 0.2 - 0.01 < y < 3.5 - 0.2 + 0.01
    assert res.min_clearance <= 0.0


def test_clearance_filter_stops_short_of_an_obstacle_the_path_runs_into():
    # the same path through the box, with the clearance filter (the default): the robot
    # brakes to a stop SAFETY_GAP short of the box and waits there until the time is up
    from apf_mujoco.sim.controller import SAFETY_GAP

    scn = _world(start=(5.0, 2.0), goal=(5.0, 5.5), time_limit=6.0)
    res = run_episode(scn, scn.cases[0], plan=_fake_plan([[5.0, 2.0], [5.0, 5.5]]))
    assert not res.collided and res.contacts == [] and res.reason == "timeout"
    assert SAFETY_GAP - 1e-4 < res.min_clearance <= SAFETY_GAP + 1e-3, res.min_clearance
    assert res.path[-1][1] == pytest.approx(3.5 - 0.2 - SAFETY_GAP, abs=1e-3)


def test_timeout():
    scn = _world(time_limit=2.0)
    res = run_episode(scn, scn.cases[0], plan=_fake_plan([[1.0, 2.0], [9.0, 2.0]]))
    assert not res.success and not res.collided
    assert res.reason == "timeout"
    assert res.sim_time_s == pytest.approx(2.0)
    assert res.n_control_steps == 40


def test_moving_obstacle_hits_a_waiting_robot():
    sweeper = {"type": "cylinder", "radius": 0.4, "path": [[1.0, 5.0], [1.0, 0.5]], "speed": 1.0}
    scn = _world(moving=[sweeper], goal=(3.0, 5.0))
    # a "plan" that holds the robot at its start (1, 2)
    res = run_episode(scn, scn.cases[0], plan=_fake_plan([[1.0, 2.0], [1.0, 2.0]]))
    assert res.collided and res.reason == "collision"
    assert res.contacts == [("robot/disc", "moving_obstacle_0")]
    # first touch when the centres are 0.2 + 0.4 m apart: y = 2.6, after 2.4 s
    assert res.sim_time_s == pytest.approx(2.4, abs=0.003)
    np.testing.assert_allclose(res.path[-1], [1.0, 2.0], atol=1e-3)


def test_moving_target_and_obstacles_follow_their_motions():
    scn = example_scenario("dynamic")
    case = dataclasses.replace(scn.case("d1"), time_limit=3.0)
    seen = []

    def hook(ctx):
        seen.append((ctx.time, ctx.target.copy(), ctx.scene.target_xy()))
        return None

    res = run_episode(scn, case, control_hook=hook, record_rangefinders=True)
    assert res.reason == "timeout" and res.n_control_steps == 60
    assert len(seen) == 60
    for t, target, marker in seen:
        np.testing.assert_allclose(target, case.target_motion.position_at(t))
        np.testing.assert_allclose(marker, target, atol=1e-12)
    assert len(res.rangefinder_log) == 60
    assert all(len(row) == scn.sensing.rays for row in res.rangefinder_log)
    out = res.to_json_dict()
    json.dumps(out, allow_nan=False)  # inf readings are written as null
    assert None in out["rangefinder_log"][0]


def test_control_hook_can_replan():
    scn = _world(goal=(9.0, 2.0))
    calls = []

    def hook(ctx):
        calls.append(ctx.step)
        if ctx.step == 10:  # swap in a detour via (5, 1)
            detour = np.array([ctx.position, [5.0, 1.0], [9.0, 2.0]])
            return PlanResult("x", True, "", detour, np.zeros((0, 2)), 2.5)
        return None

    straight = _fake_plan([[1.0, 2.0], [9.0, 2.0]])
    res = run_episode(scn, scn.cases[0], plan=straight, control_hook=hook)
    assert res.success and res.n_plans == 2
    assert res.plan_time_ms == pytest.approx(2.5)
    assert calls == list(range(res.n_control_steps))
    assert min(y for _, y in res.path) < 1.1  # it took the detour


def test_episodes_are_deterministic_and_checked():
    scn = example_scenario("traps")
    case = scn.case("vertex")
    a = run_episode(scn, case)
    b = run_episode(scn, case)
    assert a.path == b.path and a.sim_time_s == b.sim_time_s
    assert a.min_clearance == b.min_clearance
    with pytest.raises(ValueError, match="whole number"):
        run_episode(scn, case, physics_dt=0.003, control_hz=20.0)


def test_replanning_episode_reports_its_step_times():
    """A run that replans every control step reports the median, 95th
    percentile and maximum of its per-step planning times in its JSON."""
    scn = example_scenario("dynamic")
    case = next(c for c in scn.cases if c.knowledge == "unknown")
    res = run_episode(scn, dataclasses.replace(case, time_limit=3.0))
    t = np.asarray(res.replan_times_ms)
    assert len(t) == res.n_control_steps > 10
    stats = res.to_json_dict()["replan_ms"]
    assert stats["median"] == pytest.approx(float(np.median(t)))
    assert stats["p95"] == pytest.approx(float(np.percentile(t, 95)))
    assert stats["max"] == pytest.approx(float(t.max()))
    assert stats["median"] <= stats["p95"] <= stats["max"]


def test_full_collections_are_deferred_while_the_loop_runs_and_only_then():
    """``full_collections_deferred``: every control step runs with the garbage
    collector's oldest threshold out of reach (no full pass), the young ones as
    they were, and the thresholds are put back after the loop, also when the
    process had set its own."""
    import gc

    from apf_mujoco.sim.episode import _NO_FULL_PASS

    scn = _world()
    seen: list[tuple[int, int, int]] = []

    def hook(ctx):
        seen.append(gc.get_threshold())
        return None

    before = gc.get_threshold()
    assert before[2] < _NO_FULL_PASS
    ep = run_episode(scn, scn.cases[0], control_hook=hook)
    assert ep.success and len(seen) > 10
    assert set(seen) == {(before[0], before[1], _NO_FULL_PASS)}
    assert gc.get_threshold() == before
    gc.set_threshold(500, 7, 3)
    try:
        seen.clear()
        run_episode(scn, scn.cases[0], control_hook=hook)
        assert set(seen) == {(500, 7, _NO_FULL_PASS)}
        assert gc.get_threshold() == (500, 7, 3)
    finally:
        gc.set_threshold(*before)
