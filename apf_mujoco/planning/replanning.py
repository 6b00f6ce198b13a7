"""Replanning every control step: moving targets, moving obstacles, local sensing
(paper Sections 4.4-4.6).

:class:`Replanner` is the reactive form of the planner. Each control step it
gets the robot position, the target's current position and (when the robot
senses) a rangefinder :class:`~apf_mujoco.planning.perception.Scan`, builds the world
view the case's knowledge level allows, and returns a fresh plan from the
robot to the target:

* **known**: every static obstacle and the moving ones at the current time;
* **partial**: the static map plus the scan's hits that the map does not
  explain (moving obstacles are seen only this way);
* **unknown**: only what the rangefinders have seen (remembered in an
  :class:`~apf_mujoco.planning.perception.ObstacleMemory`, plus the current scan). The
  view holds no obstacle geometry at all.

It keeps one piece of state across steps, the wall-following mode: once the
APF is stuck at the robot's position, the robot follows the wall (known world:
the shorter side, Fig. 7; partial/unknown: rules (a)-(d) of Section 4.4, from
the scan and the moving tendency of the last five APF steps) until leaving is
safe and brings it closer to the target than any earlier stop; back at an
earlier stop, it keeps that stop's direction (no swinging between sides). While the APF
is stuck further ahead, the plan leads to that point first.
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from apf_mujoco.planning.apf import apf_point_sequence
from apf_mujoco.planning.perception import ObstacleMemory, Scan, scan_obstacles
from apf_mujoco.planning.planners import PlannerError, PlanResult
from apf_mujoco.planning.regression_search import regression_search
from apf_mujoco.planning.scenario import Case, Params, Scenario
from apf_mujoco.planning.wall_following import (
    choose_side_sensed,
    follow_wall_known,
    follow_wall_sensed,
    shorter_side,
)
from apf_mujoco.planning.world import WorldView

REPLANNERS = ("apf", "improved-apf", "improved-apf-rs")

#: A stop within this distance (m) of an earlier one keeps that one's wall direction.
REPEAT_STOP_RADIUS = 0.5

#: Control steps without 0.1 m of progress towards the target that force wall-following.
STALL_STEPS = 60


@dataclass
class WallMode:
    direction: int
    rule: str
    best: float  # best distance to the target at any stop so far


class Replanner:
    """Plans from the robot to the target every control step (see module doc)."""

    def __init__(
        self, scenario: Scenario, case: Case, planner: str = "improved-apf-rs", seed: int = 0
    ) -> None:
        if planner not in REPLANNERS:
            raise PlannerError(
                f"planner {planner!r} cannot replan every step; choose one of: "
                + ", ".join(REPLANNERS)
            )
        self.scenario = scenario
        self.case = case
        self.planner = planner
        self.params = scenario.params
        self.knowledge = case.knowledge
        self.static_view = WorldView.for_case(scenario, case)
        self.memory = ObstacleMemory() if case.knowledge == "unknown" else None
        self.rng = np.random.default_rng(seed)
        self.wall: WallMode | None = None
        self.best_stop = math.inf
        self.progress: deque[float] = deque(maxlen=STALL_STEPS)
        self.rules_used: list[str] = []
        self.stops: list[tuple[np.ndarray, int]] = []
        self.last_view: WorldView = self.static_view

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
                unexplained = (
                    self.static_view.clearances(pts) + self.static_view.robot_radius > 0.05
                )
                pts, groups = pts[unexplained], groups[unexplained]
            return self.static_view.with_points(pts, np.unique(groups, return_inverse=True)[1])
        assert self.memory is not None
        self.memory.update(scan)
        return self.static_view.with_points(self.memory.points, self.memory.groups())

    # ------------------------------------------------------------------ plan
    def update(self, t: float, q, target, scan: Scan | None = None) -> PlanResult:
        """A new plan from ``q`` to ``target`` (both (x, y)) at time ``t``."""
        t0 = time.perf_counter()
        qv = _finite_point("robot position", q)
        g = _finite_point("target", target)
        view = self.view(t, scan)
        self.last_view = view
        p = self.params
        improved = self.planner != "apf"
        dist = float(np.hypot(*(g - qv)))
        self.progress.append(dist)
        stalled = len(self.progress) == STALL_STEPS and self.progress[0] - min(self.progress) < 0.1

        pieces = [qv[None]]
        here = qv
        if self.wall is None and improved:
            ahead = self._apf(view, here, g)
            stuck_here = not ahead.success and np.hypot(*(ahead.points[-1] - here)) <= 2 * p.step
            if not (stuck_here or stalled):
                return self._result(t0, ahead.points, ahead.success, ahead.reason, view)
            # the APF is stuck where the robot is: wall-following starts here
            self.best_stop = min(self.best_stop, dist)
            self.wall = self._enter_wall(view, here, g, ahead.points, scan)
            self.rules_used.append(self.wall.rule)
            self.progress.clear()
        elif self.wall is None:  # traditional APF: no escape
            ahead = self._apf(view, here, g)
            return self._result(t0, ahead.points, ahead.success, ahead.reason, view)

        wf = self._follow(view, here, g)
        if not wf.left:
            pts = np.vstack([here[None], wf.points])
            return self._result(t0, pts, False, wf.reason or "wall_following", view)
        if len(wf.points) <= 1:
            self.wall = None  # the leave point is where the robot is
        pieces.append(wf.points)
        here = wf.points[-1] if len(wf.points) else here
        rest = self._apf(view, here, g)
        pieces.append(rest.points[1:])
        return self._result(t0, np.vstack(pieces), rest.success, rest.reason, view)

    def _apf(self, view: WorldView, q, g):
        return apf_point_sequence(
            view,
            q,
            g,
            self.params,
            improved=self.planner != "apf",
            escape=False,
            max_steps=int(4 * sum(view.size) / self.params.step),
        )

    # --------------------------------------------------------------- helpers
    def _enter_wall(self, view: WorldView, q, g, pts, scan) -> WallMode:
        mode = self._choose_wall(view, q, g, pts, scan)
        for stop, direction in self.stops:
            if float(np.hypot(*(stop - q))) <= REPEAT_STOP_RADIUS:
                # back where wall-following started before: keep circulating the
                # same way, or the robot could swing between two sides for ever
                mode = WallMode(direction, mode.rule, mode.best)
                break
        self.stops.append((np.asarray(q, dtype=float).copy(), mode.direction))
        return mode

    def _choose_wall(self, view: WorldView, q, g, pts, scan) -> WallMode:
        if self.knowledge == "known" or scan is None:
            side = shorter_side(view, q, g, self.params.D0)
            return WallMode(side, "shorter", self.best_stop)
        tail = pts[-6:] if len(pts) >= 6 else pts
        tendency = tail[-1] - tail[0]
        choice = choose_side_sensed(view, scan, q, g, tendency, self.rng)
        return WallMode(choice.direction, choice.rule, self.best_stop)

    def _follow(self, view: WorldView, q, g):
        assert self.wall is not None
        p = self.params
        leave = self.best_stop - p.step
        # The wall is followed at clearance D0 whatever the robot's clearance now:
        # a robot closer than that is steered back out (never spirals inwards).
        for offset in (p.D0, 0.5 * p.D0):
            if self.wall.rule == "shorter":
                wf = follow_wall_known(
                    view,
                    q,
                    g,
                    step=p.step,
                    offset=offset,
                    leave_distance=leave,
                    direction=self.wall.direction,
                )
            else:
                wf = follow_wall_sensed(
                    view,
                    q,
                    g,
                    direction=self.wall.direction,
                    step=p.step,
                    offset=offset,
                    leave_distance=leave,
                )
            if wf.reason != "blocked":
                break
        return wf

    def _result(self, t0, pts, success, reason, view) -> PlanResult:
        pts = np.ascontiguousarray(pts, dtype=float)
        path = pts
        if self.planner == "improved-apf-rs" and len(pts) > 2:
            path = regression_search(pts, view, self.params.D0)
        ms = (time.perf_counter() - t0) * 1e3
        extras = {
            "mode": "wall" if self.wall else "apf",
            "rule": self.wall.rule if self.wall else "",
        }
        return PlanResult(self.planner, success, reason, path, pts, ms, extras=extras)


def _finite_point(name: str, p) -> np.ndarray:
    a = np.asarray(p, dtype=float)
    if a.shape != (2,) or not np.isfinite(a).all():
        raise PlannerError(f"{name}: expected a finite (x, y), got {p!r}")
    return a


def warm_up() -> None:
    """Compile the sensed-world kernels once (contour following, point features)."""
    if _warm:
        return
    from apf_mujoco.planning.perception import simulate_scan
    from apf_mujoco.planning.scenario import Box
    from apf_mujoco.planning.wall_following import follow_wall_sensed

    scan = simulate_scan((2.0, 3.0), [Box((4.0, 3.0), (0.4, 3.0))], 3.0, 36)
    pts, groups = scan_obstacles(scan)
    world = WorldView(
        (8.0, 6.0), 0.2, boxes=(Box((1.0, 1.0), (0.5, 0.5)),), points=pts, groups=groups
    )
    follow_wall_sensed(
        world, (3.3, 3.0), (6.0, 3.0), direction=1, step=0.1, offset=0.2, leave_distance=3.0
    )
    apf_point_sequence(world, (3.3, 3.0), (6.0, 3.0), Params(), escape=False)
    regression_search(np.array([[3.3, 3.0], [3.3, 4.0], [4.0, 5.0]]), world, 0.2)
    memory = ObstacleMemory()
    memory.update(scan)
    memory.groups()  # loads scipy's spatial index once
    _warm.append(True)


_warm: list[bool] = []
