"""Closed-loop episodes: plan a case, drive the plan in MuJoCo, report what happened.

:func:`run_episode` builds the scene of one case (:func:`~apf_mujoco.sim.scene.build_scene`),
plans once with :func:`apf_mujoco.planning.planners.plan_case` from the case's a-priori world view,
and tracks the planned path with :class:`~apf_mujoco.sim.controller.PathTracker`:

* every control step (``control_hz``): an optional ``control_hook`` may hand over a new
  path (replanning), then the tracker turns the robot position into a velocity command
  that goes to the actuators (the robot is never teleported);
* every physics step (``physics_dt``): the moving obstacles and the target are moved
  to where their motions say (:meth:`Scene.step` with ``animate=True``), and the episode
  ends at once if the robot touches any geom (``reason="collision"``) or its centre is
  within ``goal_tol`` of the current target position (success);
* at ``case.time_limit`` simulated seconds the episode ends with ``reason="timeout"``;
* a replanning episode ends as soon as a replan says the robot should not drive on
  (:attr:`~apf_mujoco.planning.planners.PlanResult.ends_episode`), with its reason:
  ``stalled``, ``unreachable`` or ``wall_lap``
  (:data:`apf_mujoco.planning.replanning.ENDS_EPISODE`).

Two safeguards sit between the plan and the drives (both on by default):

* a one-shot plan is driven without the loops and cusps of its APF sequence
  (:func:`~apf_mujoco.sim.controller.simplify_path`): a shortcut is taken only where
  it is at least as clear in the case's C-space
  (:meth:`~apf_mujoco.planning.world.WorldView.segment_clearance`) as the stretch it
  replaces, so the driven path stays collision-free; ``max_deviation_from_plan``
  is measured against this path;
* the tracker's clearance filter keeps the robot ``SAFETY_GAP`` off every obstacle of
  the map the case gives it (``known``: all, moving ones where they are now;
  ``partial``: walls and static obstacles; ``unknown``: none -- the rangefinder speed
  governor of replanning episodes remains), so a razor-thin plan is not driven into
  contact by the tracking error.

A one-shot plan that fails ends the episode before any simulation, with the planner's
reason (a replanning episode drives on: the next control step replans).

**Replanning** (paper Sections 4.4-4.6): when the target moves, obstacles move, or
the world is only partially known or unknown, the episode instead replans every
control step with :class:`apf_mujoco.planning.replanning.Replanner`, from the robot's
position to the target's current position, fed with the rangefinder scan
(:func:`scan_from_scene`). ``replan=True/False`` forces either mode.

The driven path is the robot position sampled every control step (plus the final
position). ``min_clearance`` is the smallest gap between the robot disc and any
obstacle or wall, evaluated every control step and, whenever the robot is near
something, every physics step (so small clearances are exact to a physics step).

Code layout: set-up (:func:`substeps_per_control`, :func:`_ready_scene`), the first
plan (:func:`_plan_once`, or :func:`_start_replanning` with its :class:`_ReplanHook`),
the command of a control step (:class:`~apf_mujoco.sim.tracking_control.TrackingControl`:
tracker, clearance filter, speed governor; shared with the Gymnasium expert
:class:`apf_mujoco.envs.expert.ApfPolicy`), the loop (:class:`_ClosedLoop`) and its
:class:`~apf_mujoco.sim.episode_result.EpisodeResult`; :func:`run_episode` strings them together.
"""

from __future__ import annotations

import contextlib
import dataclasses
import gc
import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from apf_mujoco.planning.geometry import polyline_length
from apf_mujoco.planning.perception import Scan
from apf_mujoco.planning.scenario import Case, Scenario
from apf_mujoco.sim.controller import PathTracker, polyline_distance
from apf_mujoco.sim.episode_result import EpisodeResult, _points, goal_winding_deg
from apf_mujoco.sim.scene import Scene, build_scene
from apf_mujoco.sim.tracking_control import TrackingControl, known_obstacle_rows

if TYPE_CHECKING:
    from apf_mujoco.planning.planners import PlanResult
    from apf_mujoco.planning.replanning import Replanner

__all__ = [
    "EpisodeContext",
    "EpisodeResult",
    "TrackingControl",
    "full_collections_deferred",
    "goal_winding_deg",
    "known_obstacle_rows",
    "needs_replanning",
    "run_episode",
    "scan_from_scene",
    "substeps_per_control",
]

#: Below this clearance (m, plus what can change in one control period) the
#: clearance is evaluated at every physics step instead of every control step.
DENSE_CLEARANCE_BELOW = 0.05


@dataclass
class EpisodeContext:
    """What a control hook sees each control step (before the command is computed).

    The hook returns ``None`` to keep going, or a new path to follow: an (N, 2) array
    or a ``PlanResult`` (whose ``plan_time_ms`` is then added to the episode's).
    """

    scenario: Scenario
    case: Case
    scene: Scene
    tracker: PathTracker
    time: float
    step: int
    position: np.ndarray
    target: np.ndarray
    plan: PlanResult  # the plan currently being followed
    driven: list[list[float]]


ControlHook = Callable[[EpisodeContext], "np.ndarray | PlanResult | None"]


def needs_replanning(scenario: Scenario, case: Case) -> bool:
    """Whether a case needs replanning every control step (moving or sensed things)."""
    return (
        case.target_motion is not None
        or case.knowledge != "known"
        or bool(scenario.moving_obstacles)
    )


def scan_from_scene(scene: Scene) -> Scan:
    """The rangefinder ring's current reading as a planning-core :class:`Scan`."""
    return Scan(
        scene.robot_xy(),
        scene.ray_directions(),
        scene.rangefinder_distances(),
        scene.sensing_range,
    )


#: ``observer(scene, plan)``: called at the start and after every physics step.
Observer = Callable[[Scene, "PlanResult"], None]


# ----------------------------------------------------------------------------- set-up


def substeps_per_control(physics_dt: float, control_hz: float, goal_tol: float) -> int:
    """Check the episode's timing and tolerance; physics steps per control step."""
    if not (physics_dt > 0 and control_hz > 0 and goal_tol > 0):
        raise ValueError("physics_dt, control_hz and goal_tol must be > 0")
    substeps = round(1.0 / (control_hz * physics_dt))
    if substeps < 1 or abs(substeps * physics_dt * control_hz - 1.0) > 1e-6:
        raise ValueError(
            f"control period 1/{control_hz:g} s is not a whole number of physics steps "
            f"of {physics_dt:g} s"
        )
    return substeps


def _ready_scene(
    scenario: Scenario,
    case: Case,
    scene: Scene | None,
    robot_xml: str | None,
    physics_dt: float,
) -> Scene:
    """A new scene of ``case``, or the caller's ``scene`` reset with ``physics_dt``."""
    if scene is None:
        return build_scene(scenario, case, robot_xml=robot_xml, timestep=physics_dt)
    scene.model.opt.timestep = physics_dt
    scene.reset()
    return scene


def _warm_up() -> None:
    """One-time JIT compilation of every planning kernel (one-shot and sensed),
    charged neither to ``plan_time_ms`` nor ``wall_time_s``."""
    from apf_mujoco.planning.planners import warm_up  # lazy: the planner is heavy

    warm_up()


# ------------------------------------------------------------------------ first plan


class _ReplanHook:
    """The control hook of a replanning episode: a :class:`Replanner` update per step.

    :meth:`plan` makes the first plan before the loop starts; the hook's call at
    control step 0 therefore keeps it. ``times_ms`` holds every plan's time.
    """

    def __init__(self, replanner: Replanner) -> None:
        self.replanner = replanner
        self.times_ms: list[float] = []

    def plan(self, t: float, position: Any, target: Any, scene: Scene) -> PlanResult:
        """A new plan from ``position`` to ``target`` at time ``t``, fed with ``scene``'s scan."""
        res = self.replanner.update(t, position, target, scan_from_scene(scene))
        self.times_ms.append(res.plan_time_ms)
        return res

    def __call__(self, ctx: EpisodeContext) -> PlanResult | None:
        if ctx.step == 0:
            return None  # the first plan was made before the loop
        return self.plan(ctx.time, ctx.position, ctx.target, ctx.scene)


def _start_replanning(
    scenario: Scenario,
    case: Case,
    planner: str,
    scene: Scene | None,
    *,
    robot_xml: str | None,
    physics_dt: float,
    seed: int,
) -> tuple[Scene, _ReplanHook, PlanResult]:
    """Scene (obstacles at t = 0), replanning hook and first plan of a replanning episode."""
    from apf_mujoco.planning.replanning import Replanner

    _warm_up()
    scene = _ready_scene(scenario, case, scene, robot_xml, physics_dt)
    scene.set_moving_obstacles(0.0)
    replanner = Replanner(scenario, case, planner, seed=seed)
    prepare_ms = replanner.prepare()
    hook = _ReplanHook(replanner)
    first = hook.plan(0.0, np.array(case.start, dtype=float), case.goal, scene)
    return scene, hook, dataclasses.replace(first, prepare_ms=first.prepare_ms + prepare_ms)


def _plan_once(
    scenario: Scenario, case: Case, planner: str, plan: PlanResult | None
) -> tuple[PlanResult, float]:
    """The plan to follow (``plan``, else :func:`plan_case`) and the wall clock before it."""
    if plan is not None:
        return plan, time.perf_counter()
    from apf_mujoco.planning.planners import plan_case

    _warm_up()
    wall0 = time.perf_counter()
    return plan_case(scenario, case, planner), wall0


def _first_plan_fields(
    scenario: Scenario, case: Case, planner: str, plan: PlanResult
) -> dict[str, Any]:
    """The :class:`EpisodeResult` fields fixed by the case and the first plan."""
    return dict(
        scenario=scenario.name,
        case=case.name,
        planner=planner,
        knowledge=case.knowledge,
        planned_path=_points(np.asarray(plan.path, dtype=float)),
        apf_path=_points(plan.apf_path),
    )


def _plan_failed(
    case: Case, plan: PlanResult, fields: dict[str, Any], wall0: float
) -> EpisodeResult:
    """The result of an episode whose (one-shot) plan failed: nothing was simulated."""
    start = np.array(case.start, dtype=float)
    return EpisodeResult(
        **fields,
        n_plans=1,
        success=False,
        collided=False,
        path_length=0.0,
        plan_time_ms=float(plan.plan_time_ms),
        prepare_ms=float(plan.prepare_ms),
        sim_time_s=0.0,
        reason=plan.reason or "plan_failed",
        path=_points(start),
        final_distance=float(np.linalg.norm(np.array(case.goal, dtype=float) - start)),
        wall_time_s=time.perf_counter() - wall0,
    )


# ------------------------------------------------------------------------------ loop


class _ClosedLoop:
    """One episode's closed loop: its state, the control step, the physics steps.

    Construction checks the initial state (already at the target, already in
    contact); :meth:`run` drives until success, collision or timeout.
    """

    def __init__(
        self,
        scenario: Scenario,
        case: Case,
        scene: Scene,
        plan: PlanResult,
        *,
        substeps: int,
        physics_dt: float,
        goal_tol: float,
        max_accel: float,
        governed: bool,
        hook: ControlHook | None,
        observer: Observer | None,
        record_rangefinders: bool,
        clearance_filter: bool = True,
        cut_loops: bool = True,
    ) -> None:
        control_dt = substeps * physics_dt
        self.case, self.scene, self.plan = case, scene, plan
        self.prepare_ms = float(plan.prepare_ms)
        self.substeps, self.goal_tol = substeps, goal_tol
        self.hook, self.observer = hook, observer
        self.context = dict(scenario=scenario, case=case, scene=scene)
        self.plan_time_ms = float(plan.plan_time_ms)
        self.n_plans = 1
        self.control = TrackingControl(
            scenario,
            case,
            plan.path,
            control_dt=control_dt,
            goal_tol=goal_tol,
            max_accel=max_accel,
            response_time=scene.drive_time_constant,
            governed=governed,  # plans change under the robot: govern its speed by what it sees
            rows=(
                known_obstacle_rows(scene, case.knowledge)
                if clearance_filter
                else np.zeros(0, dtype=int)
            ),
            cut_loops=cut_loops,
            sensed_filter=clearance_filter,
            ray_spacing=2.0 * math.pi / max(scene.n_rays, 1),
        )
        self.tracker = self.control.tracker
        vmax_obstacles = max((m.motion.speed for m in scenario.moving_obstacles), default=0.0)
        self.dense_below = (
            DENSE_CLEARANCE_BELOW + (scenario.robot.max_speed + vmax_obstacles) * control_dt
        )
        self.max_steps = math.ceil(case.time_limit / physics_dt - 1e-9)
        self.rf_log: list[list[float]] | None = [] if record_rangefinders else None
        # scalar views for target_distance, which runs every physics step
        self._qpos, self._mocap_pos = scene.data.qpos, scene.data.mocap_pos
        self._qx, self._qy = (int(a) for a in scene.robot_qpos_adr[:2])
        self._ox, self._oy = (float(o) for o in scene.robot_origin)
        self._tid = scene.target_mocap_id

        self.driven: list[list[float]] = [_points(scene.robot_xy())[0]]
        #: (index into driven where a path took over, that path): deviation is measured
        #: against the path that was being followed when each position was driven.
        self.followed: list[tuple[int, np.ndarray]] = [(0, self.tracker.path)]
        self.clear_now = scene.min_clearance()  # the clearance at the current state
        self.min_clear = self.clear_now
        self.steps = 0
        self.n_control = 0
        self.collided = False
        self.success = self.target_distance() <= goal_tol
        self.reason = ""
        if not self.success and scene.in_collision():
            self.collided, self.reason = True, "collision"

    def target_distance(self) -> float:
        """Distance from the robot centre to the target now (scalar arithmetic: fast)."""
        qpos, mocap, tid = self._qpos, self._mocap_pos, self._tid
        return math.hypot(
            self._ox + qpos[self._qx] - mocap[tid, 0], self._oy + qpos[self._qy] - mocap[tid, 1]
        )

    def target_at(self, t: float) -> tuple[float, float]:
        """Where the target is at time ``t`` (its motion, else the goal)."""
        motion = self.case.target_motion
        return motion.position_at(t) if motion is not None else self.case.goal

    def run(self) -> None:
        """Drive until the target is reached, the robot touches something or time is up,
        or a replan ends the episode (:attr:`PlanResult.ends_episode`)."""
        if self.observer is not None:
            self.observer(self.scene, self.plan)
        self._check_ended(self.plan)
        while not self.success and not self.collided and not self.reason:
            if self.steps >= self.max_steps:
                self.reason = "timeout"
                break
            self.control_step()

    def control_step(self) -> None:
        """Hook (maybe a new path), velocity command, then one control period of physics."""
        scene = self.scene
        pos = scene.robot_xy()
        if self.hook is not None:
            self._consult_hook(self.hook, pos)
            if self.reason:  # the replan ended the episode
                return
        if self.rf_log is not None:
            self.rf_log.append(scene.rangefinder_distances().tolist())
        cmd = self.control.command(
            pos, scene.obstacle_gaps, scene.rangefinder_hits, scene.robot_radius
        )
        scene.set_command(*cmd)
        self._physics_steps(dense=self.clear_now < self.dense_below)
        self.n_control += 1
        self.clear_now = scene.min_clearance()
        self.min_clear = min(self.min_clear, self.clear_now)
        self.driven.append(_points(scene.robot_xy())[0])

    def _consult_hook(self, hook: ControlHook, pos: np.ndarray) -> None:
        """Call the control hook; follow the path it returns, if any."""
        t = self.scene.time
        ctx = EpisodeContext(
            **self.context,
            tracker=self.tracker,
            time=t,
            step=self.n_control,
            position=pos,
            target=np.array(self.target_at(t)),
            plan=self.plan,
            driven=self.driven,
        )
        new = hook(ctx)
        if new is None:
            return
        moving = nearby = None
        if hasattr(new, "path"):
            self.plan = new
            self.plan_time_ms += float(new.plan_time_ms)
            self.n_plans += 1
            if self._check_ended(new):
                return
            new, moving, nearby = new.path, new.moving, new.nearby
        self.control.follow(new, pos, moving, nearby)
        self.followed.append((len(self.driven) - 1, self.tracker.path))

    def _check_ended(self, plan: PlanResult) -> bool:
        """Whether ``plan`` ends the episode (:attr:`PlanResult.ends_episode`); sets the reason."""
        if getattr(plan, "ends_episode", False) and not plan.success:
            self.reason = plan.reason or "stalled"
            return True
        return False

    def _physics_steps(self, *, dense: bool) -> None:
        """One control period of physics; stops early on contact or at the target.

        ``dense``: the robot is near something, so the clearance is taken every step.
        """
        scene, observer = self.scene, self.observer
        n_sub = min(self.substeps, self.max_steps - self.steps)
        for k in range(n_sub):
            # ray casting only where the next control step reads it
            scene.step(animate=True, sense=k == n_sub - 1)
            self.steps += 1
            if observer is not None:
                observer(scene, self.plan)
            if scene.data.ncon and scene.in_collision():
                self.collided, self.reason = True, "collision"
                return
            if dense:
                self.min_clear = min(self.min_clear, scene.min_clearance())
            if self.target_distance() <= self.goal_tol:
                self.success = True
                return

    # -------------------------------------------------------------------- result
    def max_deviation(self) -> float:
        """Largest distance of a driven position from the path followed when it was driven."""
        driven = np.asarray(self.driven)
        deviation = 0.0
        bounds = [i for i, _ in self.followed[1:]] + [len(driven) - 1]
        for (first, path), last in zip(self.followed, bounds, strict=True):
            if len(path):
                dev = polyline_distance(driven[first : last + 1], path)
                deviation = max(deviation, float(dev.max()))
        return deviation

    def result(
        self, fields: dict[str, Any], wall0: float, replan_hook: _ReplanHook | None
    ) -> EpisodeResult:
        """The :class:`EpisodeResult`; ``fields`` from :func:`_first_plan_fields`."""
        scene = self.scene
        deviation = self.max_deviation()
        return EpisodeResult(
            **fields,
            n_plans=self.n_plans,
            success=self.success,
            collided=self.collided,
            path_length=polyline_length(np.asarray(self.driven)),
            plan_time_ms=self.plan_time_ms,
            prepare_ms=self.prepare_ms,
            sim_time_s=scene.time,
            reason="" if self.success else self.reason,
            path=self.driven,
            min_clearance=self.min_clear,
            n_control_steps=self.n_control,
            max_deviation_from_plan=float(deviation),
            final_distance=self.target_distance(),
            contacts=scene.robot_contacts() if self.collided else [],
            wall_time_s=time.perf_counter() - wall0,
            rangefinder_log=self.rf_log,
            replan_times_ms=replan_hook.times_ms if replan_hook is not None else [],
            wall_rules=list(replan_hook.replanner.rules_used) if replan_hook is not None else [],
            goal_winding_deg=goal_winding_deg(np.asarray(self.driven), self.case.goal),
        )


# --------------------------------------------------------------------------- episode


def run_episode(
    scenario: Scenario,
    case: Case,
    planner: str = "improved-apf-rs",
    *,
    physics_dt: float = 0.002,
    control_hz: float = 20.0,
    goal_tol: float = 0.1,
    max_accel: float = 2.0,
    record_rangefinders: bool = False,
    control_hook: ControlHook | None = None,
    robot_xml: str | None = None,
    scene: Scene | None = None,
    plan: PlanResult | None = None,
    replan: bool | None = None,
    seed: int = 0,
    observer: Observer | None = None,
    clearance_filter: bool = True,
    cut_loops: bool = True,
) -> EpisodeResult:
    """Plan ``case`` with ``planner`` and drive the plan in MuJoCo until it ends.

    ``control_hz`` must divide the physics rate (``1 / physics_dt``) into a whole
    number of physics steps per control step. ``scene`` may be a freshly built scene
    of this case (to reuse or inspect it; it is reset first); ``plan`` a plan to use
    instead of calling the planner. ``control_hook`` is called every control step
    (see :class:`EpisodeContext`) and may return a new path (replanning).

    ``replan``: replan every control step with the sensing the case's knowledge
    allows (default: when :func:`needs_replanning`); ``seed`` seeds its random
    side choice (wall-following rule (d)). It takes effect only when neither
    ``plan`` nor ``control_hook`` is given; either way it turns on the tracker's
    speed governor (rangefinder hits). ``observer(scene, plan)`` is called once at
    the start and after every physics step (videos use it).

    ``clearance_filter``: the tracker holds the robot's speed towards every obstacle
    of the map the case gives it (``known``: all, ``partial``: the static ones) to
    what it can brake ``SAFETY_GAP`` short of it, so that a plan that grazes an
    obstacle more closely than the tracking error is still driven without contact.
    ``cut_loops``: a one-shot plan is driven without the loops and cusps of its APF
    sequence, where the shortcut is at least as clear (:func:`simplify_path`).
    Both are on by default; switch them off only to measure the tracker without them.
    """
    substeps = substeps_per_control(physics_dt, control_hz, goal_tol)
    governed = needs_replanning(scenario, case) if replan is None else replan
    replan_hook: _ReplanHook | None = None
    if governed and plan is None and control_hook is None:
        scene, replan_hook, plan = _start_replanning(
            scenario, case, planner, scene, robot_xml=robot_xml, physics_dt=physics_dt, seed=seed
        )
        wall0 = time.perf_counter()  # the first replan is not charged to wall_time_s
        fields = _first_plan_fields(scenario, case, planner, plan)
    else:
        plan, wall0 = _plan_once(scenario, case, planner, plan)
        fields = _first_plan_fields(scenario, case, planner, plan)
        if not plan.success:
            return _plan_failed(case, plan, fields, wall0)
        scene = _ready_scene(scenario, case, scene, robot_xml, physics_dt)
    loop = _ClosedLoop(
        scenario,
        case,
        scene,
        plan,
        substeps=substeps,
        physics_dt=physics_dt,
        goal_tol=goal_tol,
        max_accel=max_accel,
        governed=governed,
        hook=replan_hook if replan_hook is not None else control_hook,
        observer=observer,
        record_rangefinders=record_rangefinders,
        clearance_filter=clearance_filter,
        cut_loops=cut_loops,
    )
    with full_collections_deferred():
        loop.run()
    return loop.result(fields, wall0, replan_hook)


#: The oldest generation's threshold while a loop runs: never reached.
_NO_FULL_PASS = 2**31 - 1


@contextlib.contextmanager
def full_collections_deferred() -> Iterator[None]:
    """Defer the garbage collector's full passes while the control loop runs:
    its oldest generation's threshold is raised for the loop and put back after
    (:func:`gc.set_threshold`); the young generations are collected as always.

    A full pass reads every object the process holds: 75-95 ms in a benchmark
    process of some 180 000, which landed in control steps (85 ms of one of the
    200 m forest). After the loop the next full pass runs as it would have."""
    young, middle, old = gc.get_threshold()
    gc.set_threshold(young, middle, _NO_FULL_PASS)
    try:
        yield
    finally:
        gc.set_threshold(young, middle, old)
