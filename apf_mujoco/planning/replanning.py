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

With rules ``"ours"`` in partially known and unknown worlds the escape is
instead the way to the goal on the map seen so far
(:class:`~apf_mujoco.planning.seen_map.SeenMapEscape`): as soon as the APF
stops anywhere on that map (or the robot stalls) the robot takes the way,
kept while it stays clear, and hands back to the APF where the way is one
straight line to the goal; rules (a)-(d) drive only where the grid of that map
finds no way. ``--rules paper`` keeps rules (a)-(d) alone.

Three guards end an episode early (:data:`ENDS_EPISODE`): a robot that stays
within ``tuning.stalled_radius`` of one point for ``tuning.stalled_after_s``,
escapes notwithstanding (or gets ``tuning.stall_steps`` plans in a row that are
its own position alone), has ``stalled``; one that follows walls once round
the target without leaving them has made a ``wall_lap`` (both rule sets); and
with rules ``"ours"`` a goal the static map cuts off (partial worlds, and
replanned known ones) -- or the map seen so far, for
``tuning.unreachable_after_s`` -- is ``unreachable``.
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from apf_mujoco.planning import kernel_mode
from apf_mujoco.planning.apf import ApfOutcome, apf_point_sequence, default_step_budget
from apf_mujoco.planning.escape import Escape, EscapeState, follow_escape
from apf_mujoco.planning.geodesic import geodesic_way
from apf_mujoco.planning.geodesic_way import prepare_seen_map
from apf_mujoco.planning.moving_obstacles import MIN_HITS, MovingObstacles, evasion
from apf_mujoco.planning.narrow_passages import prepare_finer_grids
from apf_mujoco.planning.perception import (
    GROUP_LINK,
    ObstacleMemory,
    Scan,
    _grid_components,
    _grid_parents,
    scan_obstacles,
)
from apf_mujoco.planning.plan_result import PlannerError, PlanResult, finite_point
from apf_mujoco.planning.regression_search import regression_search
from apf_mujoco.planning.scenario import Case, Params, Scenario, Tuning
from apf_mujoco.planning.seen_map import SeenMapEscape, standing_still
from apf_mujoco.planning.spatial_index import _grid
from apf_mujoco.planning.tendency import MovingTendency
from apf_mujoco.planning.wall_following import (
    WallFollowResult,
    choose_side_sensed,
    follow_wall_known,
    follow_wall_sensed,
    shorter_side,
)
from apf_mujoco.planning.world import WorldView, merge_for, static_map

REPLANNERS = ("apf", "improved-apf", "improved-apf-rs")

#: Rules "ours": with a moving obstacle this close (m) and no way, the robot waits.
MOVER_WAIT_REACH = 3.0

#: The reasons of the plans that end a replanning episode at once
#: (:attr:`PlanResult.ends_episode`: the robot does not drive on).
ENDS_EPISODE = frozenset({"stalled", "unreachable", "wall_lap"})

#: Unknown worlds: the remembered obstacle points within this half-side (m) of the
#: robot go with every plan (:attr:`PlanResult.nearby`), for the velocity commands.
#: The speed governor brakes for points within the stopping distance at full speed
#: (0.25 m at 1 m/s and 2 m/s^2) of the robot disc; the clearance filter looks 0.3 m out.
NEARBY_REACH = 1.0
#: ... minus those within the robot radius less this (m) of one of the robot's last
#: :data:`TRAIL_LENGTH` positions (a point the robot stood on is free).
TRAIL_TOLERANCE = 0.02
TRAIL_LENGTH = 40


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
        ours = self.tuning.rules == "ours" and planner != "apf"
        self.memory = (
            ObstacleMemory(evidence=ours and self.tuning.enabled("seen_map_escape"))
            if case.knowledge == "unknown"
            else None
        )
        self.rng = np.random.default_rng(seed)
        self.escape = EscapeState(self.params, self.tuning)
        self.wall: WallMode | None = None
        self.progress: deque[float] = deque(maxlen=self.tuning.stall_steps)
        #: The robot's latest five moves (rule (c) of Section 3.3).
        self.moves = MovingTendency(self.params.step)
        self.last_view: WorldView = self.static_view
        #: Rules "ours" in sensed worlds: the escape on the map seen so far.
        self.seen = (
            SeenMapEscape(self.params, self.tuning)
            if ours and self.knowledge != "known" and self.tuning.enabled("seen_map_escape")
            else None
        )
        #: Rules "ours", sensed worlds: the moving obstacles seen, and their sweep.
        self.movers = (
            MovingObstacles(scenario.world_size, wedge=self.tuning.enabled("moving_wedge"))
            if self.seen is not None and self.tuning.enabled("moving_prediction")
            else None
        )
        #: The points (and groups) of the view without the moving obstacles' sweep,
        #: and where an evasion heads.
        self._unswept: tuple[np.ndarray, np.ndarray] = (np.zeros((0, 2)), np.zeros(0, np.int64))
        self._evading: np.ndarray | None = None
        #: Rules "ours", a static target: whether the static map cuts it off (checked once).
        self._check_static_map = ours and case.target_motion is None and case.knowledge != "unknown"
        #: Following walls: the angle turned round the target so far, and its last bearing.
        self._lap = [0.0, 0.0]
        #: Plans in a row that were the robot's position alone.
        self._standing_plans = 0
        #: Where and when the robot last moved ``tuning.stalled_radius`` away.
        self._anchor: tuple[float, np.ndarray] | None = None
        #: The robot's last positions, a control step apart: free space.
        self._trail: deque[np.ndarray] = deque(maxlen=TRAIL_LENGTH)

    def prepare(self) -> float:
        """Build, before the first control step, what the replanning reuses step
        after step (rules ``"ours"``, sensed worlds: the seen map's search arrays
        and the static part of its grid,
        :func:`~apf_mujoco.planning.geodesic_way.prepare_seen_map`; in a
        partially known world also the static map's finer grids, where it has
        passages narrower than the cell,
        :func:`~apf_mujoco.planning.narrow_passages.prepare_finer_grids`); the
        milliseconds it took."""
        t0 = time.perf_counter()
        if self.seen is not None:
            prepare_seen_map(self.static_view, self.params, self.tuning)
            if self.knowledge == "partial":
                prepare_finer_grids(self.static_view, self.params, self.tuning)
        return (time.perf_counter() - t0) * 1e3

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
            groups = np.unique(groups, return_inverse=True)[1]
            if self.movers is not None:  # every unexplained hit moves
                self._unswept = (pts, groups)
                pts, groups = self._with_sweep(pts, groups, self.movers.update(pts, t))
            return self.static_view.with_points(pts, groups)
        assert self.memory is not None
        if self.movers is None:
            self.memory.update(scan)
            return self.static_view.with_points(self.memory.points, self.memory.groups())
        moving = self.movers.moving_hits(scan, t)
        rays = np.flatnonzero(scan.hit)
        keep = np.ones(len(scan.distances), dtype=bool)
        keep[rays[moving]] = False
        self.memory.update(scan, keep)  # the moving hits are not remembered ...
        now = scan.points[rays[moving]]  # ... but seen now, and predicted
        pts = np.vstack([self.memory.points, now])
        groups = np.concatenate([self.memory.groups(), np.zeros(len(now), dtype=np.int64)])
        if len(now):
            groups[len(self.memory) :] = groups[: len(self.memory)].max(initial=-1) + 1
        self._unswept = (pts, groups)
        pts, groups = self._with_sweep(pts, groups, self.movers.update(now, t, MIN_HITS))
        return self.static_view.with_points(pts, groups)

    @staticmethod
    def _with_sweep(pts: np.ndarray, groups: np.ndarray, sweep: np.ndarray):
        """``pts`` and ``groups`` plus the moving obstacles' ``sweep`` (new obstacle ids)."""
        if len(sweep) == 0:
            return pts, groups
        extra = _grid_components(sweep, 0.3) + (int(groups.max()) + 1 if len(groups) else 0)
        return np.vstack([pts, sweep]), np.concatenate([groups, extra])

    # ------------------------------------------------------------------ plan
    def update(self, t: float, q, target, scan: Scan | None = None) -> PlanResult:
        """A new plan from ``q`` to ``target`` (both (x, y)) at time ``t``.

        A plan that ends the episode has :attr:`PlanResult.ends_episode` set
        (:data:`ENDS_EPISODE`); so has the plan after ``tuning.stall_steps``
        plans in a row that were the robot's position alone (no way to drive)."""
        if kernel_mode.mode() == "interpreted":  # until the background compile is done
            kernel_mode.switch_when_ready()  # then loads them, before the step's clock
        t0 = time.perf_counter()
        here = finite_point("robot position", q)
        g = finite_point("target", target)
        res = self._update(t0, t, here, g, scan)
        if self.movers is not None and self.tuning.enabled("moving_clearance"):
            res = replace(res, moving=self.movers.seen_now(t))
        if self.memory is not None and self.tuning.enabled("seen_clearance"):
            self._trail.append(here.copy())
            res = replace(res, nearby=self.nearby(here))
        if res.ends_episode or res.reason in _NOT_STALLED or not standing_still(res.path, here):
            self._standing_plans = 0
            return res
        self._standing_plans += 1
        if self._standing_plans >= self.tuning.stall_steps:
            return self._end(t0, "stalled", here, self.last_view)
        return res

    def nearby(self, here: np.ndarray) -> np.ndarray:
        """The remembered obstacle points within :data:`NEARBY_REACH` of ``here``
        that no recent position of the robot's disc covers (its trail is free
        space: a point there is a stale reading, not an obstacle), (K, 2); empty
        without an obstacle memory (known and partial worlds)."""
        if self.memory is None:
            return np.zeros((0, 2))
        pts = self.memory.points_near(here, NEARBY_REACH)
        if len(pts) == 0 or not self._trail:
            return pts
        trail = np.array(self._trail)
        d2 = ((pts[:, None, :] - trail[None, :, :]) ** 2).sum(axis=2).min(axis=1)
        free = max(self.static_view.robot_radius - TRAIL_TOLERANCE, 0.0)
        return pts[d2 >= free * free]

    def _update(self, t0: float, t: float, here, g, scan: Scan | None) -> PlanResult:
        self.moves.record(here)
        view = self.view(t, scan)
        self.last_view = view
        dist = float(np.hypot(*(g - here)))
        stalled = self._stalled(dist)
        if self._standing(t, here):
            return self._end(t0, "stalled", here, view)
        if self._check_static_map:
            self._check_static_map = False
            known = static_map(self.scenario)
            inside = min(known.clearance(here), known.clearance(g)) > 1e-6
            if inside and not known.connected(here, g, merge=merge_for(self.tuning.rules)):
                return self._end(t0, "unreachable", here, view)
        if self.seen is not None:
            res = self._update_seen(t0, t, view, here, g, dist, stalled)
            if res is not None:
                return res
        if self.wall is None:
            ahead = self._apf(view, here, g)
            if self.planner == "apf" or not (self._stuck_here(ahead, here) or stalled):
                return self._result(t0, ahead.points, ahead.success, ahead.reason, view)
            self.wall = self._enter_wall(view, here, g, dist, scan)
            self.progress.clear()
            self._lap = [0.0, math.atan2(here[1] - g[1], here[0] - g[0])]
        if self._lapped(here, g):
            return self._end(t0, "wall_lap", here, view)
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

    def _update_seen(
        self, t0: float, t: float, view: WorldView, here, g, dist: float, stalled: bool
    ) -> PlanResult | None:
        """Rules "ours", sensed worlds: the APF while it reaches the goal on the
        map seen so far, else the way on that map (:mod:`~apf_mujoco.planning.seen_map`);
        ``None`` where that map's grid finds no way (rules (a)-(d) drive)."""
        seen = self.seen
        assert seen is not None
        if not seen.active:
            ahead = self._apf(view, here, g)
            if ahead.success and not stalled:
                return self._result(t0, ahead.points, True, "", view)
            esc = self.escape.begin(here, dist, view.clearance(here))
            self.escape.chose(esc, 0, "seen")
            seen.begin()
            self.progress.clear()
        elif stalled:  # on the way, but not getting on: make it anew from here
            seen.way = None
            self.progress.clear()
        movers_near = self.movers is not None and self.movers.near(here, t, MOVER_WAIT_REACH)
        if movers_near and view.clearance(here) < self.tuning.min_wall_offset:
            # in a moving obstacle's sweep: out of it first
            unswept = self.static_view.with_points(*self._unswept)
            out = evasion(view, unswept, here, self.params.step, self._evading)
            if out is not None:
                seen.way = None
                self._evading = out[-1]
                return self._result(t0, out, False, "evading", view)
        self._evading = None
        way = seen.way_from(view, here, g)
        if seen.pending:  # the way is still being searched: drive what is clear, or stand
            pts = here[None] if way is None else way
            return self._result(t0, pts, False, "searching", view)
        if way is None and movers_near:  # a moving obstacle closes the way: let it pass
            return self._result(t0, here[None], False, "waiting", view)
        if way is None and self.knowledge == "partial":  # a passage narrower than the
            # grid's cell? Searched on the static map, whose finer grids are built once
            way = seen.finer_way_from(self.static_view, view, here, g)
        if way is None:
            waited = seen.no_way(t)
            if waited >= self.tuning.unreachable_after_s and seen.cut_off(view, here, g):
                return self._end(t0, "unreachable", here, view)
            return None
        seen.found_way()
        self.wall = None  # rules (a)-(d) drove while there was no way
        if seen.may_leave(view, way, g, self.escape.avoid):
            seen.end()
            self.escape.left_at(here)
            ahead = self._apf(view, here, g)
            return self._result(t0, ahead.points, ahead.success, ahead.reason, view)
        return self._result(t0, way, True, "", view)

    def _lapped(self, here: np.ndarray, g: np.ndarray) -> bool:
        """Whether the robot, following walls since it last left one, has gone
        once round the (static) target: the wall it follows encloses the goal,
        and there was no leave point (Bug1's test of an unreachable goal)."""
        if self.case.target_motion is not None:
            return False
        a = math.atan2(here[1] - g[1], here[0] - g[0])
        turn = (a - self._lap[1] + math.pi) % (2.0 * math.pi) - math.pi
        self._lap = [self._lap[0] + turn, a]
        return abs(self._lap[0]) >= 2.0 * math.pi

    def _standing(self, t: float, here: np.ndarray) -> bool:
        """Whether the robot has stayed within ``tuning.stalled_radius`` of one
        point for ``tuning.stalled_after_s`` (its escapes notwithstanding)."""
        if self._anchor is None or float(np.hypot(*(here - self._anchor[1]))) > (
            self.tuning.stalled_radius
        ):
            self._anchor = (t, here.copy())
            return False
        return t - self._anchor[0] >= self.tuning.stalled_after_s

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

    def _end(self, t0: float, reason: str, here: np.ndarray, view: WorldView) -> PlanResult:
        """The plan that ends the episode, for ``reason`` (:data:`ENDS_EPISODE`)."""
        assert reason in ENDS_EPISODE, reason
        res = self._result(t0, here[None], False, reason, view)
        return replace(res, ends_episode=True)

    def _result(self, t0, pts, success, reason, view) -> PlanResult:
        pts = np.ascontiguousarray(pts, dtype=float)
        path = pts
        if self.planner == "improved-apf-rs" and len(pts) > 2:
            path = regression_search(pts, view, self.params.D0)
        ms = (time.perf_counter() - t0) * 1e3
        return PlanResult(self.planner, success, reason, path, pts, ms)


#: Reasons of plans that stand on purpose (not counted as stalling).
_NOT_STALLED = ("waiting", "searching")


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
    # the seen map's search: in A*'s order (big grids; this one is small) and plain
    geodesic_way(world, (3.3, 3.0), (6.0, 3.0), Params(), Tuning(seen_map_focus_cells=1))
    geodesic_way(world, (3.3, 3.0), (6.0, 3.0), Params(), Tuning())
    # a seen map's way made on one view, then moved on to the next (grid patched)
    moved = world.with_points(pts + 0.05, groups)
    for cells in (1, 100_000):
        seen = SeenMapEscape(Params(), Tuning(seen_map_focus_cells=cells))
        for view in (world, moved):
            seen.way = None
            seen.way_from(view, np.array([2.5, 1.0]), np.array([6.0, 3.0]))
    movers = MovingObstacles((8.0, 6.0))  # the moving-hit test needs a few scans of history
    for k in range(6):
        movers.moving_hits(
            simulate_scan((2.0 + 0.05 * k, 3.0), [Box((3.0, 3.0), (0.4, 3.0))], 3.0, 36), 0.05 * k
        )
    movers.update(pts[:5], 0.3)
    for evidence in (False, True):
        memory = ObstacleMemory(evidence=evidence)
        memory.update(scan)
        memory.update(simulate_scan((2.2, 3.1), [Box((4.0, 3.0), (0.4, 3.0))], 3.0, 36))
        memory.groups()
    # kernels a long drive calls straight from Python, which the drive above does
    # not reach: the partial map's filter of the hits (the clearances of points),
    # the memory's groups made anew after a point is forgotten, and the point
    # index of a view of many points
    static = WorldView((8.0, 6.0), 0.2, boxes=(Box((1.0, 1.0), (0.5, 0.5)),))
    hits = np.ascontiguousarray(pts)
    for view in (world, static):
        view.clearances(hits)
    _grid_parents(hits, float(GROUP_LINK))
    _grid(hits, hits, 0.1)
