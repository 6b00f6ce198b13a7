"""The moving tendency of the last five moves (Section 3.3, rule (c))."""

from __future__ import annotations

import numpy as np
import pytest

from apf_mujoco.planning.perception import simulate_scan
from apf_mujoco.planning.replanning import Replanner
from apf_mujoco.planning.scenario import Box, Tuning, scenario_from_dict
from apf_mujoco.planning.tendency import TENDENCY_STEPS, MovingTendency


def test_a_move_is_counted_once_the_robot_is_a_step_away():
    t = MovingTendency(0.1)
    assert len(t) == 0 and np.allclose(t.vector(), 0.0)  # not moved yet: no tendency
    for x in np.arange(0.0, 0.1, 0.02):  # creeping 2 cm per call: one move per 5 calls
        t.record((x, 0.0))
    assert len(t) == 0
    t.record((0.1, 0.0))
    assert len(t) == 1 and np.allclose(t.vector(), (0.1, 0.0))


def test_only_the_latest_five_moves_count():
    t = MovingTendency(0.1)
    for i in range(10):  # five moves east ...
        t.record((0.1 * min(i, 5), 0.1 * max(i - 5, 0)))
    # ... then four north: of the five latest moves, one east and four north
    assert TENDENCY_STEPS == 5 and len(t) == 5
    assert np.allclose(t.vector(), (0.1, 0.4))
    t.clear()
    assert len(t) == 0


@pytest.mark.parametrize(("step", "steps"), [(0.0, 5), (float("nan"), 5), (0.1, 0), (0.1, 2.5)])
def test_bad_settings_are_named(step, steps):
    with pytest.raises(ValueError, match="step"):
        MovingTendency(step, steps)


# ------------------------------------------------------------ rule (c) in the replanner

WALL = Box(center=(6.0, 5.0), size=(0.4, 60.0))  # no end within 3 m sensing anywhere here
GOAL = np.array([15.0, 5.0])


def _replanner(tuning: Tuning | None = None) -> Replanner:
    scn = scenario_from_dict(
        {
            "format": 1,
            "name": "long-wall",
            "world": {"size": [20.0, 20.0]},
            "cases": [
                {"name": "c", "start": [5.0, 3.0], "goal": [15.0, 5.0], "knowledge": "unknown"}
            ],
        }
    )
    # the paper's rule (c): with rules "ours" the escape is the way on the seen map
    tuning = Tuning(rules="paper") if tuning is None else tuning
    return Replanner(scn, scn.cases[0], "improved-apf", tuning=tuning)


def _approach_obliquely(rp: Replanner, sense: int):
    """Drive the robot at 45 degrees onto the wall (sense +1: heading north-east,
    -1: south-east) to where the goal is dead behind it, replanning every 7 cm."""
    res = None
    for i in range(21):
        q = np.array([4.2 + 0.05 * i, 5.0 - sense * (1.0 - 0.05 * i)])
        res = rp.update(0.0, q, GOAL, simulate_scan(q, [WALL], 3.0, 72))
    return res


@pytest.mark.parametrize("sense", [+1, -1])
def test_rule_c_keeps_the_direction_the_robot_was_moving(sense):
    """Stopped head-on at a wall whose ends are out of sight, the robot keeps
    going the way its last five moves went (Fig. 8(c)-(e)): its own moves, not
    the tail of a plan made at the stop."""
    rp = _replanner()
    res = _approach_obliquely(rp, sense)
    assert rp.rules_used == ["c"]
    assert rp.moves.vector()[1] * sense > 0.3
    first = res.apf_path[1:6]  # the wall-following plan from the stop
    assert np.all(np.diff(first[:, 1]) * sense > 0)  # it runs on the way the robot came


def test_without_the_tendency_the_side_is_drawn_at_random():
    rp = _replanner(Tuning(rules="paper", without=frozenset({"moving_tendency"})))
    _approach_obliquely(rp, +1)
    assert rp.rules_used == ["d"]


def test_the_replanner_judges_the_tendency_from_its_last_five_steps():
    """The replanner's tendency is that of the robot's latest five moves of one
    ``params.step`` each (Section 3.3, rule (c), Fig. 12(b)): not of more moves,
    nor of moves of another length. The robot reports every half step."""
    rp = _replanner(Tuning())
    step = rp.params.step
    assert step == pytest.approx(0.1)  # Table 1
    half = 0.5 * step
    east = [np.array([2.0 + half * i, 5.0]) for i in range(61)]  # 30 moves east ...
    north = [east[-1] + np.array([0.0, half * i]) for i in range(1, 11)]  # ... then 5 north
    track = east + north
    for i, q in enumerate(track):
        rp.update(0.1 * i, q, GOAL)
    # only north: with 50 moves it would be (3.0, 0.5); with moves of 1 m, (3.0, 0.0)
    assert rp.moves.vector() == pytest.approx((0.0, 5 * step), abs=1e-9)
    assert len(rp.moves) == TENDENCY_STEPS == 5
