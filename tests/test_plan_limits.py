"""The planner at the edges of valid input: boundary points, bounded memory and time."""

from __future__ import annotations

import numpy as np
import pytest

from apf_mujoco.planning import apf
from apf_mujoco.planning.geometry import polyline_length
from apf_mujoco.planning.planners import plan
from apf_mujoco.planning.scenario import Params, Tuning
from apf_mujoco.planning.world import WorldView

EMPTY = WorldView.from_shapes((10.0, 10.0), 0.2, [])


@pytest.mark.parametrize(
    ("start", "goal"),
    [
        ((5.0, 9.8), (5.0, 2.0)),  # start touching the top border (clearance exactly 0)
        ((0.2, 5.0), (8.0, 5.0)),  # start touching the left border
        ((2.0, 5.0), (9.8, 5.0)),  # goal touching the right border
        ((0.2, 0.2), (9.8, 9.8)),  # corner to corner
    ],
)
@pytest.mark.parametrize("planner", ["improved-apf", "improved-apf-rs", "bidirectional-apf-rs"])
def test_points_on_the_boundary_that_the_checker_accepts_are_planned(start, goal, planner):
    """SCENARIO.md allows a start or goal exactly ``robot.radius`` from the border;
    the planner must use them, not stop ``blocked`` at the first step."""
    assert EMPTY.clearance(start) == pytest.approx(0.0, abs=1e-12) or EMPTY.clearance(
        goal
    ) == pytest.approx(0.0, abs=1e-12)
    res = plan(EMPTY, start, goal, Params(), planner)
    assert res.success, res.reason
    assert np.allclose(res.path[0], start) and np.allclose(res.path[-1], goal)
    assert EMPTY.path_clearances(res.path).min() >= -1e-9  # never beyond the boundary
    straight = float(np.hypot(*np.subtract(goal, start)))
    assert polyline_length(res.path) <= 1.01 * straight or planner == "improved-apf"


def test_the_traditional_apf_still_cannot_reach_a_goal_in_a_corner():
    """The boundary rule does not help the baseline past Fig. 1(c)."""
    res = plan(EMPTY, (0.2, 0.2), (9.8, 9.8), Params(), "apf")
    assert not res.success and res.reason == "non_reachable_target"


def test_a_plan_that_spends_its_time_budget_fails_with_that_reason():
    res = plan(
        EMPTY, (1.0, 1.0), (9.0, 9.0), Params(), "improved-apf", Tuning(plan_time_budget_s=1e-9)
    )
    assert not res.success and res.reason == "time_budget"


def test_stepping_in_small_buffers_gives_the_same_straight_plan(monkeypatch):
    """Memory does not grow with the step budget: points are stepped in buffers
    of ``CHUNK_STEPS``; a plan longer than one buffer continues seamlessly."""
    whole = plan(EMPTY, (1.0, 5.0), (9.0, 5.0), Params(), "improved-apf")
    monkeypatch.setattr(apf, "CHUNK_STEPS", 7)
    chunked = plan(EMPTY, (1.0, 5.0), (9.0, 5.0), Params(), "improved-apf")
    assert chunked.success and len(chunked.apf_path) == len(whole.apf_path) > 70
    assert np.allclose(chunked.apf_path, whole.apf_path)


def test_both_directions_share_one_time_budget(monkeypatch):
    """The bidirectional planners spend one budget for both plans, not one each."""
    seen = []
    real = apf.apf_point_sequence

    def spy(*args, **kwargs):
        seen.append(kwargs["deadline"])
        return real(*args, **kwargs)

    monkeypatch.setattr("apf_mujoco.planning.planners.apf_point_sequence", spy)
    res = plan(EMPTY, (1.0, 1.0), (9.0, 9.0), Params(), "bidirectional-apf-rs")
    assert res.success and len(seen) == 2 and seen[0] == seen[1]
    late = plan(
        EMPTY,
        (1.0, 1.0),
        (9.0, 9.0),
        Params(),
        "bidirectional-apf",
        Tuning(plan_time_budget_s=1e-9),
    )
    assert not late.success and late.reason == "time_budget"


def test_the_step_budget_is_capped_whatever_the_step():
    """A tiny step must not ask for billions of points: the budget stops at
    MAX_BUDGET_STEPS (the plan then ends with ``max_steps``)."""
    assert apf.default_step_budget(EMPTY, 0.1) == 10_000  # 25 perimeters of 40 m, 0.1 m steps
    assert apf.default_step_budget(EMPTY, 1e-5) == apf.MAX_BUDGET_STEPS
