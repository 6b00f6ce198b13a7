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
* at ``case.time_limit`` simulated seconds the episode ends with ``reason="timeout"``.

A plan that fails ends the episode before any simulation, with the planner's reason.

**Replanning** (paper Sections 4.4-4.6): when the target moves, obstacles move, or
the world is only partially known or unknown, the episode instead replans every
control step with :class:`apf_mujoco.planning.replanning.Replanner`, from the robot's
position to the target's current position, fed with the rangefinder scan
(:func:`scan_from_scene`). ``replan=True/False`` forces either mode.

The driven path is the robot position sampled every control step (plus the final
position). ``min_clearance`` is the smallest gap between the robot disc and any
obstacle or wall, evaluated every control step and, whenever the robot is near
something, every physics step (so small clearances are exact to a physics step).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from apf_mujoco.planning.perception import Scan
from apf_mujoco.planning.scenario import Case, Scenario
from apf_mujoco.sim.controller import PathTracker, polyline_distance
from apf_mujoco.sim.scene import Scene, build_scene

if TYPE_CHECKING:
    from apf_mujoco.planning.planners import PlanResult

__all__ = ["EpisodeContext", "EpisodeResult", "run_episode"]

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
    plan: Any  # the PlanResult currently being followed
    driven: list[list[float]]


ControlHook = Callable[[EpisodeContext], "np.ndarray | PlanResult | None"]


def _json_float(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _points(a: np.ndarray | list[list[float]]) -> list[list[float]]:
    return [[float(x), float(y)] for x, y in np.asarray(a, dtype=float).reshape(-1, 2)]


@dataclass
class EpisodeResult:
    """Outcome of one simulated case (the SCENARIO.md result fields plus extras)."""

    scenario: str
    case: str
    planner: str
    success: bool
    collided: bool
    #: Length (m) of the driven path (robot positions sampled each control step).
    path_length: float
    plan_time_ms: float
    sim_time_s: float
    #: "" on success; else the planner's reason, "collision" or "timeout".
    reason: str
    #: Driven path: the robot position at every control step, [x, y] each.
    path: list[list[float]]
    knowledge: str = "known"
    min_clearance: float = math.inf
    n_control_steps: int = 0
    #: The first plan's path (replanned paths are not kept here).
    planned_path: list[list[float]] = field(default_factory=list)
    apf_path: list[list[float]] = field(default_factory=list)
    #: Largest distance (m) of a driven position from the path being followed when it
    #: was driven (the plan; after a replan, the new path).
    max_deviation_from_plan: float = 0.0
    #: Distance (m) from the robot centre to the target when the episode ended.
    final_distance: float = math.nan
    #: Geom pairs (robot geom, other geom) in contact when a collision ended the episode.
    contacts: list[tuple[str, str]] = field(default_factory=list)
    wall_time_s: float = 0.0
    n_plans: int = 0
    #: Per control step: rangefinder distances from the robot centre (inf = no hit).
    rangefinder_log: list[list[float]] | None = None
    #: Replanning runs: the planning time of every control step (ms).
    replan_times_ms: list[float] = field(default_factory=list)
    #: Replanning runs: the wall-following rule chosen at each stop ("shorter", "a"-"d").
    wall_rules: list[str] = field(default_factory=list)

    def to_json_dict(self) -> dict[str, Any]:
        """JSON-ready dict: the SCENARIO.md fields first, then the extras.

        Non-finite numbers (e.g. an ``inf`` rangefinder reading) become ``null``.
        """
        out: dict[str, Any] = {
            "scenario": self.scenario,
            "case": self.case,
            "planner": self.planner,
            "success": bool(self.success),
            "collided": bool(self.collided),
            "path_length": _json_float(self.path_length),
            "plan_time_ms": _json_float(self.plan_time_ms),
            "sim_time_s": _json_float(self.sim_time_s),
            "reason": self.reason,
            "path": self.path,
            "knowledge": self.knowledge,
            "min_clearance": _json_float(self.min_clearance),
            "n_control_steps": self.n_control_steps,
            "planned_path": self.planned_path,
            "apf_path": self.apf_path,
            "max_deviation_from_plan": _json_float(self.max_deviation_from_plan),
            "final_distance": _json_float(self.final_distance),
            "contacts": [list(c) for c in self.contacts],
            "wall_time_s": _json_float(self.wall_time_s),
            "n_plans": self.n_plans,
            "wall_rules": list(self.wall_rules),
        }
        if self.replan_times_ms:
            t = np.asarray(self.replan_times_ms)
            out["replan_ms_median"] = float(np.median(t))
            out["replan_ms_max"] = float(t.max())
        if self.rangefinder_log is not None:
            out["rangefinder_log"] = [[_json_float(v) for v in row] for row in self.rangefinder_log]
        return out


def _path_length(points: np.ndarray) -> float:
    if len(points) < 2:
        return 0.0
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


def _drive_path(plan_path: np.ndarray, start: np.ndarray) -> np.ndarray:
    """The path to track: the plan, starting exactly at the robot's start."""
    path = np.asarray(plan_path, dtype=float).reshape(-1, 2)
    if len(path) == 0 or np.linalg.norm(path[0] - start) > 1e-9:
        path = np.vstack([start, path])
    return path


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


Observer = Callable[[Scene, Any], None]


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
) -> EpisodeResult:
    """Plan ``case`` with ``planner`` and drive the plan in MuJoCo until it ends.

    ``control_hz`` must divide the physics rate (``1 / physics_dt``) into a whole
    number of physics steps per control step. ``scene`` may be a freshly built scene
    of this case (to reuse or inspect it; it is reset first); ``plan`` a plan to use
    instead of calling the planner. ``control_hook`` is called every control step
    (see :class:`EpisodeContext`) and may return a new path (replanning).

    ``replan``: replan every control step with the sensing the case's knowledge
    allows (default: when :func:`needs_replanning`); ``seed`` seeds its random
    side choice (wall-following rule (d)). ``observer(scene, plan)`` is called
    once at the start and after every physics step (videos use it).
    """
    if not (physics_dt > 0 and control_hz > 0 and goal_tol > 0):
        raise ValueError("physics_dt, control_hz and goal_tol must be > 0")
    substeps = round(1.0 / (control_hz * physics_dt))
    if substeps < 1 or abs(substeps * physics_dt * control_hz - 1.0) > 1e-6:
        raise ValueError(
            f"control period 1/{control_hz:g} s is not a whole number of physics steps "
            f"of {physics_dt:g} s"
        )
    control_dt = substeps * physics_dt

    start = np.array(case.start, dtype=float)
    replanning = needs_replanning(scenario, case) if replan is None else replan
    replan_times: list[float] = []
    replanner = None
    if replanning and plan is None and control_hook is None:
        from apf_mujoco.planning.planners import warm_up
        from apf_mujoco.planning.replanning import Replanner
        from apf_mujoco.planning.replanning import warm_up as warm_up_sensed

        warm_up()
        warm_up_sensed()
        if scene is None:
            scene = build_scene(scenario, case, robot_xml=robot_xml, timestep=physics_dt)
        else:
            scene.model.opt.timestep = physics_dt
            scene.reset()
        scene.set_moving_obstacles(0.0)
        replanner = Replanner(scenario, case, planner, seed=seed)
        wall0 = time.perf_counter()
        plan = replanner.update(0.0, start, case.goal, scan_from_scene(scene))
        replan_times.append(plan.plan_time_ms)

        def control_hook(ctx: EpisodeContext):
            if ctx.step == 0:
                return None  # the first plan was made just above
            res = replanner.update(ctx.time, ctx.position, ctx.target, scan_from_scene(ctx.scene))
            replan_times.append(res.plan_time_ms)
            return res

    if plan is None:
        from apf_mujoco.planning.planners import plan_case, warm_up  # lazy: the planner is heavy

        warm_up()  # one-time JIT compilation, charged neither to plan_time_ms nor wall_time_s
        wall0 = time.perf_counter()
        plan = plan_case(scenario, case, planner)
    else:
        wall0 = time.perf_counter()
    plan_time_ms = float(plan.plan_time_ms)
    planned = np.asarray(plan.path, dtype=float).reshape(-1, 2)
    base = dict(
        scenario=scenario.name,
        case=case.name,
        planner=planner,
        knowledge=case.knowledge,
        planned_path=_points(planned),
        apf_path=_points(plan.apf_path),
        n_plans=1,
    )
    goal0 = np.array(case.goal, dtype=float)
    if not plan.success and replanner is None:
        return EpisodeResult(
            **base,
            success=False,
            collided=False,
            path_length=0.0,
            plan_time_ms=plan_time_ms,
            sim_time_s=0.0,
            reason=plan.reason or "plan_failed",
            path=_points(start),
            final_distance=float(np.linalg.norm(goal0 - start)),
            wall_time_s=time.perf_counter() - wall0,
        )

    if replanner is not None:
        pass  # the scene was built (and reset) before the first plan
    elif scene is None:
        scene = build_scene(scenario, case, robot_xml=robot_xml, timestep=physics_dt)
    else:
        scene.model.opt.timestep = physics_dt
        scene.reset()
    tracker = PathTracker(
        _drive_path(planned, start),
        scenario.robot.max_speed,
        max_accel,
        goal_tol,
        control_dt=control_dt,
    )
    motion = case.target_motion
    vmax_obstacles = max((m.motion.speed for m in scenario.moving_obstacles), default=0.0)
    dense_below = DENSE_CLEARANCE_BELOW + (scenario.robot.max_speed + vmax_obstacles) * control_dt
    max_steps = math.ceil(case.time_limit / physics_dt - 1e-9)
    rf_log: list[list[float]] | None = [] if record_rangefinders else None

    def target_at(t: float) -> tuple[float, float]:
        return motion.position_at(t) if motion is not None else case.goal

    qpos, mocap_pos = scene.data.qpos, scene.data.mocap_pos
    qx, qy = (int(a) for a in scene.robot_qpos_adr[:2])
    ox, oy = (float(o) for o in scene.robot_origin)
    tid = scene.target_mocap_id

    def target_distance() -> float:  # scalar arithmetic: this runs every physics step
        return math.hypot(ox + qpos[qx] - mocap_pos[tid, 0], oy + qpos[qy] - mocap_pos[tid, 1])

    driven: list[list[float]] = [_points(scene.robot_xy())[0]]
    # (index into driven where a path took over, that path): deviation is measured
    # against the path that was being followed when each position was driven
    followed: list[tuple[int, np.ndarray]] = [(0, planned)]
    clear_now = scene.min_clearance()  # the clearance at the current state
    min_clear = clear_now
    steps = 0
    n_control = 0
    collided = False
    success = target_distance() <= goal_tol
    reason = ""
    if not success and scene.in_collision():
        collided, reason = True, "collision"
    if observer is not None:
        observer(scene, plan)

    while not success and not collided:
        if steps >= max_steps:
            reason = "timeout"
            break
        pos = scene.robot_xy()
        if control_hook is not None:
            ctx = EpisodeContext(
                scenario=scenario,
                case=case,
                scene=scene,
                tracker=tracker,
                time=scene.time,
                step=n_control,
                position=pos,
                target=np.array(target_at(scene.time)),
                plan=plan,
                driven=driven,
            )
            new = control_hook(ctx)
            if new is not None:
                if hasattr(new, "path"):
                    plan = new
                    plan_time_ms += float(new.plan_time_ms)
                    base["n_plans"] += 1
                    new = new.path
                tracker.reset(_drive_path(np.asarray(new, float), pos))
                followed.append((len(driven) - 1, tracker.path))
        if rf_log is not None:
            rf_log.append(scene.rangefinder_distances().tolist())
        if replanning:  # plans change under the robot: govern speed by what it sees
            cmd = tracker.command(pos, scene.rangefinder_hits(), scene.robot_radius)
        else:
            cmd = tracker.command(pos)
        scene.set_command(*cmd)
        dense = clear_now < dense_below
        n_sub = min(substeps, max_steps - steps)
        for k in range(n_sub):
            # ray casting only where the next control step reads it
            scene.step(animate=True, sense=k == n_sub - 1)
            steps += 1
            if observer is not None:
                observer(scene, plan)
            if scene.data.ncon and scene.in_collision():
                collided, reason = True, "collision"
                break
            if dense:
                min_clear = min(min_clear, scene.min_clearance())
            if target_distance() <= goal_tol:
                success = True
                break
        n_control += 1
        clear_now = scene.min_clearance()
        min_clear = min(min_clear, clear_now)
        driven.append(_points(scene.robot_xy())[0])

    driven_arr = np.asarray(driven)
    deviation = 0.0
    bounds = [i for i, _ in followed[1:]] + [len(driven_arr) - 1]
    for (first, path), last in zip(followed, bounds, strict=True):
        if len(path):
            dev = polyline_distance(driven_arr[first : last + 1], path)
            deviation = max(deviation, float(dev.max()))
    return EpisodeResult(
        **base,
        success=success,
        collided=collided,
        path_length=_path_length(driven_arr),
        plan_time_ms=plan_time_ms,
        sim_time_s=scene.time,
        reason="" if success else reason,
        path=driven,
        min_clearance=min_clear,
        n_control_steps=n_control,
        max_deviation_from_plan=float(deviation),
        final_distance=target_distance(),
        contacts=scene.robot_contacts() if collided else [],
        wall_time_s=time.perf_counter() - wall0,
        rangefinder_log=rf_log,
        replan_times_ms=replan_times,
        wall_rules=list(replanner.rules_used) if replanner is not None else [],
    )
