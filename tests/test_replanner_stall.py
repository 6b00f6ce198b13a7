"""The replanner's stall path: a robot that makes no progress for
``tuning.stall_steps`` updates follows the wall although the APF is not stuck.

The robot at (5, 5) has a clear way to the goal at (15, 5) -- every APF plan
reaches it -- and a box just above it. It does not move (held, say): after
``stall_steps`` updates without ``progress_min`` of progress the replanner must
enter wall-following on the box (the shorter side, a known world).
"""

from __future__ import annotations

import numpy as np
import pytest

from apf_mujoco.planning.replanning import Replanner
from apf_mujoco.planning.scenario import Tuning, scenario_from_dict

STALL = 5

SCN = scenario_from_dict(
    {
        "format": 1,
        "name": "stall",
        "world": {"size": [20.0, 20.0]},
        "obstacles": [{"type": "box", "center": [6.0, 5.6], "size": [3.0, 0.4]}],
        "cases": [{"name": "c", "start": [5.0, 5.0], "goal": [15.0, 5.0]}],
    }
)
CASE = SCN.cases[0]
START, GOAL = np.array(CASE.start), np.array(CASE.goal)


def _replanner(stall_steps: int = STALL, planner: str = "improved-apf") -> Replanner:
    return Replanner(SCN, CASE, planner, tuning=Tuning(stall_steps=stall_steps))


def _reaches_goal(plan) -> bool:
    return plan.success and plan.reason == "" and np.array_equal(plan.apf_path[-1], GOAL)


def test_a_held_robot_enters_wall_following_after_stall_steps():
    rp = _replanner()
    plans = [rp.update(0.05 * i, START, GOAL) for i in range(STALL + 2)]
    apf_plan = plans[0]
    # the APF is not stuck: it leads from the robot straight to the goal
    assert _reaches_goal(apf_plan)
    assert not rp._stuck_here(rp._apf(rp.last_view, START, GOAL), START)
    for p in plans[: STALL - 1]:  # not yet stalled: the same APF plan each time
        np.testing.assert_array_equal(p.apf_path, apf_plan.apf_path)
    # the STALL-th update without progress: wall-following
    assert rp.wall is not None and rp.wall.rule == "shorter"
    assert rp.rules_used == ["shorter"]
    np.testing.assert_array_equal(rp.wall.escape.stop, START)
    wall_plan = plans[STALL - 1]
    assert _reaches_goal(wall_plan)  # (it leaves the wall at once, closer to the goal)
    # ... but first to the box: the APF heads down and away, the plan up to the wall
    assert apf_plan.apf_path[1, 1] < START[1]
    first = wall_plan.apf_path[1]
    assert first[1] > START[1]
    offset = rp.wall.escape.offset
    assert rp.last_view.clearance(first) == pytest.approx(offset, abs=1e-6)
    # still one escape: the stalled updates after it follow the same wall
    assert rp.rules_used == ["shorter"]
    np.testing.assert_array_equal(plans[-1].apf_path, wall_plan.apf_path)


def test_no_wall_following_before_stall_steps():
    rp = _replanner(stall_steps=STALL + 10)  # the stall test is what triggers it
    for i in range(STALL + 2):
        plan = rp.update(0.05 * i, START, GOAL)
        assert _reaches_goal(plan)
    assert rp.wall is None and rp.rules_used == []


@pytest.mark.parametrize(("per_update", "stalls"), [(0.05, False), (0.02, True)])
def test_stall_means_less_than_progress_min_over_the_window(per_update, stalls):
    # moving towards the goal: 4 * 0.05 = 0.2 m (>= progress_min 0.1) over the
    # 5-update window is progress; 4 * 0.02 = 0.08 m is not
    rp = _replanner()
    for i in range(STALL):
        rp.update(0.05 * i, START + np.array([per_update * i, 0.0]), GOAL)
    assert (rp.rules_used == ["shorter"]) == stalls


def test_the_traditional_apf_never_follows_a_wall():
    rp = _replanner(planner="apf")
    for i in range(STALL + 2):
        plan = rp.update(0.05 * i, START, GOAL)
    assert rp.wall is None and rp.rules_used == []
    assert plan.success
