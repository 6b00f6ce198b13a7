"""Bidirectional improved APF (paper Section 5.2, Figs. 25-26).

Section 5.2 plans start->goal and goal->start with the improved APF, compares
the two paths' lengths and keeps the shorter: the planner
``bidirectional-apf``. Ours, ``bidirectional-apf-rs``, shortens both with
regression search first and compares the RS paths, since RS is what the robot
drives; the direction with the longer APF path often has the shorter RS path.
The reverse plan is turned round, so the result always runs start->goal. An
APF that reaches a local minimum from one side often flows freely from the
other, so this both shortens paths and raises the success rate. It costs
two plans; the paper's Fig. 26 reports ten times the one-way time.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from apf_mujoco.planning.geometry import polyline_length


@dataclass(frozen=True)
class OneWayPlan:
    """The plan of one direction: APF points, the path to drive, success and reason."""

    apf_path: np.ndarray
    path: np.ndarray
    success: bool
    reason: str
    wall_follows: int = 0


def pick_shorter(forward: OneWayPlan, backward: OneWayPlan) -> tuple[OneWayPlan, str]:
    """The better of the two plans (a success beats a failure; then the shorter ``path``:
    the RS path, or the APF path when RS is not used), with ``"forward"`` or
    ``"backward"`` naming the one kept. The backward plan is returned reversed so it
    runs start->goal. When both fail the forward attempt is returned (a failed backward
    plan does not start at the start)."""
    back = dataclasses.replace(
        backward, apf_path=backward.apf_path[::-1].copy(), path=backward.path[::-1].copy()
    )
    if forward.success != back.success:
        return (forward, "forward") if forward.success else (back, "backward")
    if not forward.success:  # both failed: report the forward attempt, which starts at start
        return forward, "forward"
    if polyline_length(back.path) < polyline_length(forward.path):
        return back, "backward"
    return forward, "forward"


def bidirectional(plan_one: Callable[[np.ndarray, np.ndarray], OneWayPlan], start, goal):
    """Run ``plan_one`` both ways and keep the better (see :func:`pick_shorter`)."""
    s = np.asarray(start, dtype=float)
    g = np.asarray(goal, dtype=float)
    return pick_shorter(plan_one(s, g), plan_one(g, s))
