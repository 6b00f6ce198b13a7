"""Replanning every control step: moving targets, moving obstacles, local sensing
(paper Sections 4.4-4.6; the sensed wall-following of Section 3.3).

:class:`Replanner` is the reactive form of the planner. Each control step it
gets the robot position, the target's current position and (when the robot
senses) a rangefinder :class:`~apf_mujoco.planning.perception.Scan`, builds the
world view the case's knowledge level allows, and returns a fresh plan from the
robot to the target:

* **known**: every static obstacle and the moving ones at the current time;
* **partial**: the static map plus the scan's hits that the map does not
  explain (moving obstacles are seen only this way);
* **unknown**: only what the rangefinders have seen (remembered in an
  :class:`~apf_mujoco.planning.perception.ObstacleMemory`, plus the current
  scan). The view holds no obstacle geometry at all.

Across steps it keeps the wall-following mode and the same
:class:`~apf_mujoco.planning.escape.EscapeState` the one-shot planner uses:
once the APF is stuck at the robot's position (or the robot stalls for
``tuning.stall_steps`` control steps), the robot follows the wall (known world:
the shorter side, Fig. 7; partial/unknown: rules (a)-(d) of Section 3.3, from
the scan and the moving tendency of the robot's own last five moves,
:class:`~apf_mujoco.planning.tendency.MovingTendency`) until leaving is
safe and brings it closer to the target than at any earlier stop; back at an
earlier stop it keeps that stop's direction, and it never leaves again near an
earlier leave point. While the APF is stuck further ahead, the plan leads to
that point first.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from apf_mujoco.planning.apf import ApfOutcome, apf_point_sequence, default_step_budget
from apf_mujoco.planning.escape import Escape, EscapeState, follow_escape
from apf_mujoco.planning.perception import ObstacleMemory, Scan, scan_obstacles
from apf_mujoco.planning.planners import PlannerError, PlanResult, finite_point
from apf_mujoco.planning.regression_search import regression_search
from apf_mujoco.planning.scenario import Case, Params, Scenario, Tuning
from apf_mujoco.planning.tendency import MovingTendency
from apf_mujoco.planning.wall_following import (
    WallFollowResult,
    choose_side_sensed,
    follow_wall_known,
    follow_wall_sensed,
    shorter_side,
)
from apf_mujoco.planning.world import WorldView

REPLANNERS = ("apf", "improved-apf", "improved-apf-rs")


@dataclass(frozen=True)
class WallMode:
    """The wall being followed: the escape it began with, its direction and side rule."""

    escape: Escape
    direction: int
    rule: str


class Replanner:
    """Plans from the robot to the target every control step (see module doc)."""

    def __init__(
        self,
        scenario: Scenario,
        case: Case,
        planner: str = "improved-apf-rs",
        seed: int = 0,
        tuning: Tuning | None = None,
    ) -> None:
        """``tuning`` replaces the scenario's (``scenario.tuning``) when given."""
        if planner not in REPLANNERS:
            raise PlannerError(
                f"planner {planner!r} cannot replan every step; choose one of: "
                + ", ".join(REPLANNERS)
            )
        self.scenario = scenario
        self.case = case
        self.planner = planner
        self.params = scenario.params
        if tuning is not None and not isinstance(tuning, Tuning):
            raise PlannerError(f"tuning: expected a Tuning, got {type(tuning).__name__}")
        self.tuning = scenario.tuning if tuning is None else tuning
        self.knowledge = case.knowledge
        self.static_view = WorldView.for_case(scenario, case)
        self.memory = ObstacleMemory() if case.knowledge == "unknown" else None
        self.rng = np.random.default_rng(seed)
        self.escape = EscapeState(self.params, self.tuning)
        self.wall: WallMode | None = None
        self.progress: deque[float] = deque(maxlen=self.tuning.stall_steps)
        #: The robot's latest five moves (rule (c) of Section 3.3).
        self.moves = MovingTendency(self.params.step)
        self.last_view: WorldView = self.static_view

    @property
    def rules_used(self) -> list[str]:
        """The wall-following side rule of every escape so far ("shorter", "a"-"d")."""
        return self.escape.rules

    # ----------------------------------------------------------------- views
    def view(self, t: float, scan: Scan | None) -> WorldView:
        """The world view allowed by the knowledge level at time ``t``."""
        if self.knowledge == "known":
            return WorldView.for_case(self.scenario, self.case, t)
        if scan is None:
            return self.static_view
        if self.knowledge == "partial":
            pts, groups = scan_obstacles(scan)
            if len(pts):  # keep only what the static map does not explain
                gap = self.static_view.clearances(pts) + self.static_view.robot_radius
                unexplained = gap > self.tuning.partial_map_tolerance
                pts, groups = pts[unexplained], groups[unexplained]
            return self.static_view.with_points(pts, np.unique(groups, return_inverse=True)[1])
        assert self.memory is not None
        self.memory.update(scan)
        return self.static_view.with_points(self.memory.points, self.memory.groups())

    # ------------------------------------------------------------------ plan
    def update(self, t: float, q, target, scan: Scan | None = None) -> PlanResult:
        """A new plan from ``q`` to ``target`` (both (x, y)) at time ``t``."""
        t0 = time.perf_counter()
        here = finite_point("robot position", q)
        g = finite_point("target", target)
        self.moves.record(here)
        view = self.view(t, scan)
        self.last_view = view
        dist = float(np.hypot(*(g - here)))
        stalled = self._stalled(dist)
        if self.wall is None:
            ahead = self._apf(view, here, g)
            if self.planner == "apf" or not (self._stuck_here(ahead, here) or stalled):
                return self._result(t0, ahead.points, ahead.success, ahead.reason, view)
            self.wall = self._enter_wall(view, here, g, dist, scan)
            self.progress.clear()
        wf = self._follow(view, here, g)
        if not wf.left:
            pts = np.vstack([here[None], wf.points])
            return self._result(t0, pts, False, wf.reason or "wall_following", view)
        if len(wf.points) <= 1:  # the leave point is where the robot is
            self.escape.left_at(here)
            self.wall = None
        leave = wf.points[-1] if len(wf.points) else here
        rest = self._apf(view, leave, g)
        pts = np.vstack([here[None], wf.points, rest.points[1:]])
        return self._result(t0, pts, rest.success, rest.reason, view)

    def _stalled(self, dist: float) -> bool:
        """No ``tuning.progress_min`` of progress over the last ``tuning.stall_steps``."""
        self.progress.append(dist)
        full = len(self.progress) == self.tuning.stall_steps
        return full and self.progress[0] - min(self.progress) < self.tuning.progress_min

    def _stuck_here(self, ahead: ApfOutcome, here: np.ndarray) -> bool:
        """The APF stops (without reaching) where the robot is."""
        reach = self.tuning.stuck_here_steps * self.params.step
        return not ahead.success and float(np.hypot(*(ahead.points[-1] - here))) <= reach

    def _apf(self, view: WorldView, q, g) -> ApfOutcome:
        return apf_point_sequence(
            view,
            q,
            g,
            self.params,
            improved=self.planner != "apf",
            escape=False,
            tuning=self.tuning,
            max_steps=default_step_budget(
                view, self.params.step, self.tuning, self.tuning.replan_budget_perimeters
            ),
        )

    # --------------------------------------------------------------- helpers
    def _enter_wall(self, view: WorldView, q, g, dist: float, scan) -> WallMode:
        esc = self.escape.begin(q, dist, view.clearance(q))
        direction, rule = self._choose_side(view, q, g, scan, esc.offset)
        if esc.direction:
            # back where wall-following started before: keep circulating the
            # same way, or the robot could swing between two sides for ever
            direction = esc.direction
        self.escape.chose(esc, direction, rule)
        return WallMode(esc, direction, rule)

    def _choose_side(self, view: WorldView, q, g, scan, offset: float) -> tuple[int, str]:
        if self.knowledge == "known" or scan is None:
            return shorter_side(view, q, g, offset, self.params.step, self.tuning), "shorter"
        choice = choose_side_sensed(view, scan, q, g, self.moves.vector(), self.rng, self.tuning)
        return choice.direction, choice.rule

    def _follow(self, view: WorldView, q, g) -> WallFollowResult:
        assert self.wall is not None
        wall = self.wall

        def follow(offset: float) -> WallFollowResult:
            kw = dict(
                direction=wall.direction,
                step=self.params.step,
                offset=offset,
                leave_below=wall.escape.leave_below,
                tuning=self.tuning,
                avoid=self.escape.avoid,
            )
            if wall.rule == "shorter":
                return follow_wall_known(view, q, g, **kw)
            return follow_wall_sensed(view, q, g, **kw)

        return follow_escape(wall.escape, follow)

    def _result(self, t0, pts, success, reason, view) -> PlanResult:
        pts = np.ascontiguousarray(pts, dtype=float)
        path = pts
        if self.planner == "improved-apf-rs" and len(pts) > 2:
            path = regression_search(pts, view, self.params.D0)
        ms = (time.perf_counter() - t0) * 1e3
        return PlanResult(self.planner, success, reason, path, pts, ms)


def warm_up_sensed() -> None:
    """Compile the sensed-world kernels once (contour following, point features).

    Called by :func:`apf_mujoco.planning.planners.warm_up`, which runs it once."""
    from apf_mujoco.planning.perception import simulate_scan
    from apf_mujoco.planning.scenario import Box

    scan = simulate_scan((2.0, 3.0), [Box((4.0, 3.0), (0.4, 3.0))], 3.0, 36)
    pts, groups = scan_obstacles(scan)
    world = WorldView(
        (8.0, 6.0), 0.2, boxes=(Box((1.0, 1.0), (0.5, 0.5)),), points=pts, groups=groups
    )
    follow_wall_sensed(
        world, (3.3, 3.0), (6.0, 3.0), direction=1, step=0.1, offset=0.2, leave_below=3.0
    )
    apf_point_sequence(world, (3.3, 3.0), (6.0, 3.0), Params(), escape=False)
    regression_search(np.array([[3.3, 3.0], [3.3, 4.0], [4.0, 5.0]]), world, 0.2)
    memory = ObstacleMemory()
    memory.update(scan)
    memory.groups()
