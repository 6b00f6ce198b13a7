"""``apf_mujoco/OmniNav-v0``: the omni base of ``run_episode`` as a Gymnasium environment.

The robot, world and physics of :func:`~apf_mujoco.sim.episode.run_episode`, as a
goal-conditioned environment with the conventions of Gymnasium-Robotics' PointMaze.

An episode is one case of a scenario file (SCENARIO.md), simulated exactly as
``apf-mujoco run`` simulates it: physics at ``physics_dt`` (0.002 s), one action per
control period (20 Hz), the moving obstacles and the target animated at every physics
step, contact checked at every physics step.

* **Observation** (``spaces.Dict``, float32 as PointMaze's): ``observation`` =
  ``[x, y, yaw, vx, vy, r_0 ... r_{n-1}]`` (world frame, m, rad, m/s; ``r_i`` the
  rangefinder reading of ray ``i``, at world angle ``yaw + 2 pi i / n``, measured
  from the robot centre; a ray that hits nothing within the sensing range reads the
  sensing range);
  ``achieved_goal`` = the robot's ``(x, y)``; ``desired_goal`` = the target's current
  ``(x, y)`` (it moves in cases with a target motion).
* **Action**: ``Box(-1, 1, (2,), float32)``, the world-frame velocity set-points of the x and
  y drives in units of ``robot.max_speed`` (clipped to [-1, 1]; each drive is limited
  on its own, as the robot model's are).
* **Reward** (``reward_type``): PointMaze's conventions, of the goals alone
  (:meth:`OmniNavEnv.compute_reward`, vectorised as GoalEnv's, for HER):
  ``"sparse"``: 1 when the robot centre is within ``goal_tol`` of the target, else 0;
  ``"dense"``: ``exp(-distance)`` (near 0 beyond a few metres). Neither penalises a
  collision (PointMaze has none), and ``"shaped"``, for learning from scratch, does:

  ``"shaped"`` = ``d_before - d_after`` (m: the progress of this step along the
  geodesic distance ``d`` to the target on the scenario's static map,
  :class:`~apf_mujoco.envs.geodesic_reward.GeodesicDistance`; both measured to the
  target where it is now, so a moving target gives no reward by itself; in straight
  lines where the grid does not connect the robot to it), plus ``goal_bonus`` on the
  step that reaches the target, minus ``collision_penalty`` on the step that collides.
  Driving a whole episode to the target thus returns about the geodesic distance
  from the start plus ``goal_bonus``; a collision ends it with ``-collision_penalty``.
* **Termination**: the target reached (within ``goal_tol``, checked at every physics
  step as in ``run_episode``) or any contact (:meth:`Scene.in_collision`); both end the
  control period at once. **Truncation**: the case's ``time_limit``, by the env itself
  (:attr:`OmniNavEnv.max_episode_steps` control steps at most). ``gymnasium.make``
  also wraps it in a ``TimeLimit`` of :func:`max_episode_steps` for the scenario and
  case it is made with (the longest case's when ``case`` is None; computed by the
  entry point :func:`make_env`, since one number in the registration would cut
  scenarios with longer limits short), so ``env.spec.max_episode_steps`` is right.

The scenario and case are constructor arguments, and every :meth:`~OmniNavEnv.reset`
may override them for that episode (``options={"scenario": ..., "case": ...}``). The
observation space is fixed when the env is made: a scenario with another number of
rays or another sensing range is refused with a :class:`ValueError`.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import os
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from apf_mujoco.extras import require

gym = require("gymnasium", "rl", "the Gymnasium environment apf_mujoco/OmniNav-v0")
spaces = gym.spaces

from apf_mujoco.output import check_frame_size  # noqa: E402  (after the extra's check)
from apf_mujoco.planning.scenario import (  # noqa: E402
    Case,
    Scenario,
    ScenarioError,
    load_scenario,
)
from apf_mujoco.sim.episode import substeps_per_control  # noqa: E402
from apf_mujoco.sim.scene import Scene, build_scene  # noqa: E402

__all__ = [
    "JITTER_CLEARANCE",
    "OPTION_KEYS",
    "POSE_FIELDS",
    "REWARD_TYPES",
    "OmniNavEnv",
    "make_env",
    "max_episode_steps",
]

#: Reward types of :class:`OmniNavEnv`.
REWARD_TYPES = ("sparse", "dense", "shaped")
#: Keys :meth:`OmniNavEnv.reset` accepts in ``options``.
OPTION_KEYS = ("scenario", "case", "jitter")
#: The first entries of ``observation["observation"]``; the rangefinder readings follow.
POSE_FIELDS = ("x", "y", "yaw", "vx", "vy")
#: A jittered start or goal keeps at least this C-space clearance (m) from every
#: obstacle, wall and moving obstacle (at t = 0).
JITTER_CLEARANCE = 0.01
#: Draws of a jittered start and goal before the case's own ones are kept.
JITTER_TRIES = 100
#: Cameras of the rgb_array frames (those of :mod:`apf_mujoco.sim.render`).
CAMERAS = ("top_down", "tracking")


def _load(value: Any, field: str) -> Scenario:
    """``value`` (a Scenario, a scenario file or a packaged name) as a Scenario."""
    if isinstance(value, Scenario):
        return value
    if not isinstance(value, (str, os.PathLike)):
        raise ValueError(
            f"{field}: expected a scenario file, a packaged scenario name (e.g. 'paper_like') "
            f"or a Scenario, got {type(value).__name__}"
        )
    try:
        return load_scenario(value)
    except ScenarioError as err:
        raise ValueError(f"{field}: {err}") from None


def _amount(value: Any, field: str) -> float:
    """A reward amount: a finite number >= 0."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{field}: expected a number >= 0, got {value!r}")
    if not (math.isfinite(value) and value >= 0.0):
        raise ValueError(f"{field}: must be a finite number >= 0, got {value!r}")
    return float(value)


def _jitter(value: Any, field: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{field}: expected a number of metres >= 0, got {value!r}")
    if not (math.isfinite(value) and value >= 0.0):
        raise ValueError(f"{field}: must be a finite number of metres >= 0, got {value!r}")
    return float(value)


def _action_array(action: Any) -> np.ndarray:
    """``action`` as two finite float64 numbers ``(vx, vy)``: real numbers only (integers
    or floats; not booleans, complex numbers, strings or other objects), else a
    ValueError naming the action and what was expected."""
    try:
        raw = np.asarray(action)
    except (TypeError, ValueError):  # a ragged list
        raise ValueError(
            f"action: expected two real numbers (vx, vy), got {_shown_action(action)}"
        ) from None
    if raw.dtype.kind == "O":  # Python objects: numbers too large for int64, or anything
        if not all(
            isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_)) for v in raw.flat
        ):
            raise ValueError(
                f"action: expected two real numbers (vx, vy), got {_shown_action(action)}"
            )
        raw = np.array([_real(v) for v in raw.flat], dtype=np.float64).reshape(raw.shape)
    elif raw.dtype.kind not in "iuf":
        what = {"b": "booleans", "c": "complex numbers", "U": "strings", "S": "bytes"}.get(
            raw.dtype.kind, f"values of type {raw.dtype}"
        )
        raise ValueError(
            f"action: expected two real numbers (vx, vy), got {what}: {_shown_action(action)}"
        )
    if raw.shape != (2,):
        raise ValueError(f"action: expected shape (2,) (vx, vy), got shape {raw.shape}")
    a = raw.astype(np.float64)
    if not np.isfinite(a).all():
        raise ValueError(f"action: must be finite, got {a.tolist()}")
    return a


def _real(v: numbers.Real) -> float:
    """``v`` as a float; an integer too large for one is infinite (of its sign)."""
    try:
        return float(v)
    except OverflowError:
        return math.inf if v > 0 else -math.inf


def _shown_action(action: Any) -> str:
    text = repr(action)
    return text if len(text) <= 60 else text[:57] + "..."


class OmniNavEnv(gym.Env):
    """Drive the omni base of a scenario case to its (possibly moving) target.

    Parameters
    ----------
    scenario:
        A scenario file (YAML/JSON, SCENARIO.md), the name of a packaged one
        (``"paper_like"``, ``"dynamic"``, ...) or a loaded :class:`Scenario`. It fixes
        the observation space (its ``sensing.rays`` and ``sensing.range``).
    case:
        The case to run; ``None`` draws one of the scenario's cases at random (with
        :attr:`np_random`) at every reset.
    reward_type:
        ``"sparse"`` (0/1), ``"dense"`` (``exp(-distance)``) or ``"shaped"`` (geodesic
        progress, ``goal_bonus``, ``-collision_penalty``; see the module's docstring).
    goal_bonus, collision_penalty:
        The ``"shaped"`` reward's amounts (finite numbers >= 0; defaults 10 and 10).
    jitter:
        Start and goal offsets (m): each coordinate is moved by a uniform draw from
        ``[-jitter, jitter]`` (:attr:`np_random`), both redrawn until each keeps
        :data:`JITTER_CLEARANCE` from everything (moving obstacles at t = 0), they are
        more than ``goal_tol`` apart and, if the case's own goal is reachable from its
        start on the static map, so is the new one (after :data:`JITTER_TRIES` draws
        the case's own start and goal are kept). The goal of a case whose target
        moves is not jittered. Default 0.
    goal_tol:
        Distance (m) from the target at which the episode succeeds (``run_episode``'s).
    physics_dt, control_hz:
        The physics step (s) and the action rate (Hz); ``1 / control_hz`` must be a
        whole number of physics steps. Defaults: those of ``run_episode``.
    render_mode:
        ``None`` or ``"rgb_array"`` (:meth:`render` returns an (height, width, 3)
        uint8 frame through :class:`~apf_mujoco.sim.render.EpisodeRenderer`).
    width, height, camera, show_rays:
        The frames: even sizes in 16..4096, camera ``"top_down"`` or ``"tracking"``,
        and whether to draw the rangefinder rays.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        scenario: str | os.PathLike[str] | Scenario = "paper_like",
        case: str | None = None,
        *,
        reward_type: str = "sparse",
        goal_bonus: float = 10.0,
        collision_penalty: float = 10.0,
        jitter: float = 0.0,
        goal_tol: float = 0.1,
        physics_dt: float = 0.002,
        control_hz: float = 20.0,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera: str = "top_down",
        show_rays: bool = False,
    ) -> None:
        if reward_type not in REWARD_TYPES:
            raise ValueError(
                f"reward_type: must be one of {', '.join(map(repr, REWARD_TYPES))}, "
                f"got {reward_type!r}"
            )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: must be None or 'rgb_array', got {render_mode!r}")
        for name, v in (("goal_tol", goal_tol), ("physics_dt", physics_dt)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
                raise ValueError(f"{name}: must be a number > 0, got {v!r}")
        if isinstance(control_hz, bool) or not isinstance(control_hz, (int, float)):
            raise ValueError(f"control_hz: must be a number > 0, got {control_hz!r}")
        try:
            self._substeps = substeps_per_control(physics_dt, control_hz, goal_tol)
        except ValueError as err:
            raise ValueError(f"physics_dt, control_hz: {err}") from None
        if camera not in CAMERAS:
            raise ValueError(f"camera: must be one of {', '.join(CAMERAS)}, got {camera!r}")
        if render_mode is not None:
            check_frame_size(width, height, "render")
        self.reward_type = reward_type
        self.goal_bonus = _amount(goal_bonus, "goal_bonus")
        self.collision_penalty = _amount(collision_penalty, "collision_penalty")
        self.render_mode = render_mode
        self.goal_tol = float(goal_tol)
        self.physics_dt = float(physics_dt)
        #: The control period (s): ``run_episode``'s, a whole number of physics steps.
        self.control_dt = self._substeps * self.physics_dt
        self.metadata = {**self.metadata, "render_fps": round(control_hz)}
        self._width, self._height = width, height
        self._camera, self._show_rays = camera, bool(show_rays)

        self._base_scenario = _load(scenario, "scenario")
        if case is not None:
            self._case_in(self._base_scenario, case, "case")
        self._base_case = case
        self._base_jitter = _jitter(jitter, "jitter")
        sensing = self._base_scenario.sensing
        self._n_rays, self._range = int(sensing.rays), float(sensing.range)

        self.observation_space = self._observation_space()
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)

        self._scenario: Scenario = self._base_scenario
        self._case: Case | None = None
        self._scene: Scene | None = None
        self._renderer: Any = None
        self._episode = 0
        self._physics_steps = 0
        self._control_steps = 0
        self._max_steps = 0
        self._done = False
        self._collided = False
        self._reached = False
        self._jitter_views: tuple[Scenario, Any, Any] | None = None
        self._geodesic: Any = None  # GeodesicDistance of the scenario ("shaped")
        self._distance_to_go = math.inf  # its value at the robot after the last step
        self._progress = 0.0  # d_before - d_after of the last step (m)

    def _observation_space(self) -> Any:
        """float32 boxes: unbounded pose and goals, readings in [0, sensing range]."""
        n = len(POSE_FIELDS) + self._n_rays
        low = np.full(n, -np.inf, dtype=np.float32)
        high = np.full(n, np.inf, dtype=np.float32)
        low[len(POSE_FIELDS) :] = 0.0
        high[len(POSE_FIELDS) :] = self._range
        return spaces.Dict(
            {
                "observation": spaces.Box(low, high, dtype=np.float32),
                "achieved_goal": spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float32),
                "desired_goal": spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float32),
            }
        )

    # ------------------------------------------------------------------ state
    @property
    def scenario(self) -> Scenario:
        """The scenario of the current episode (the constructor's before the first reset)."""
        return self._scenario

    @property
    def case(self) -> Case | None:
        """The case of the current episode, with its jittered start and goal (None before
        the first reset)."""
        return self._case

    @property
    def scene(self) -> Scene | None:
        """The MuJoCo scene of the current episode (None before the first reset)."""
        return self._scene

    @property
    def episode(self) -> int:
        """How many episodes have begun: 1 after the first reset, 2 after the next, ..."""
        return self._episode

    @property
    def elapsed_steps(self) -> int:
        """Control steps (actions) taken in the current episode."""
        return self._control_steps

    @property
    def sim_time(self) -> float:
        """Simulated time (s) of the current episode."""
        return self._scene.time if self._scene is not None else 0.0

    @property
    def max_speed(self) -> float:
        """The speed (m/s) an action of 1 commands: the scenario's ``robot.max_speed``."""
        return float(self._scenario.robot.max_speed)

    @property
    def max_episode_steps(self) -> int:
        """Control steps the env allows at most: those of the longest time limit among
        the constructor's case (or the scenario's cases, when ``case`` is None)."""
        return max_episode_steps(
            self._base_scenario, self._base_case, self.control_dt, self.physics_dt
        )

    @property
    def n_rays(self) -> int:
        """Rangefinder rays in the observation."""
        return self._n_rays

    @property
    def sensing_range(self) -> float:
        """The rangefinders' range (m): what a ray that hits nothing reads."""
        return self._range

    # ------------------------------------------------------------------ reset
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode; ``options`` may set ``scenario``, ``case`` and ``jitter``
        for this episode only (the constructor's settings otherwise)."""
        super().reset(seed=seed)
        opts = self._check_options(options)
        if "scenario" in opts:
            scenario = _load(opts["scenario"], "options['scenario']")
            self._check_sensing(scenario)
        else:
            scenario = self._base_scenario
        if "case" in opts:
            case = self._case_in(scenario, opts["case"], "options['case']")
        elif self._base_case is not None:
            case = self._case_in(
                scenario,
                self._base_case,
                "case (set when the env was made; pass options={'case': ...} for this scenario)",
            )
        else:
            case = scenario.cases[int(self.np_random.integers(len(scenario.cases)))]
        jitter = _jitter(opts["jitter"], "options['jitter']") if "jitter" in opts else None
        jitter = self._base_jitter if jitter is None else jitter
        if jitter > 0.0:
            case = self._jittered(scenario, case, jitter)

        if (
            self._scene is not None
            and self._scene.scenario is scenario
            and self._scene.case == case
            and self._scene.model.opt.timestep == self.physics_dt
        ):
            self._scene.reset()
        else:
            self._scene = build_scene(scenario, case, timestep=self.physics_dt)
        self._close_renderer()  # a new episode gets fresh overlays
        self._scenario, self._case = scenario, case
        self._episode += 1
        self._physics_steps = self._control_steps = 0
        self._max_steps = math.ceil(case.time_limit / self.physics_dt - 1e-9)
        self._done = self._collided = self._reached = False
        if self.reward_type == "shaped":
            self._distance_to_go = self._geodesic_distance(self._scene.robot_xy())
            self._progress = 0.0
        return self._observation(), self._info()

    def _check_options(self, options: Any) -> Mapping[str, Any]:
        if options is None:
            return {}
        if not isinstance(options, Mapping):
            raise ValueError(
                f"options: expected a dict with keys among {', '.join(OPTION_KEYS)}, "
                f"got {type(options).__name__}"
            )
        for key in options:
            if key not in OPTION_KEYS:
                raise ValueError(f"options: unknown key {key!r}; allowed: {', '.join(OPTION_KEYS)}")
        return options

    def _check_sensing(self, scenario: Scenario) -> None:
        """A reset scenario must fit the observation space made at construction."""
        made = f"this env's observation space was made from {self._base_scenario.name!r}"
        fix = "make a new env with scenario=... for it instead"
        if scenario.sensing.rays != self._n_rays:
            raise ValueError(
                f"options['scenario']: {scenario.name!r} has sensing.rays = "
                f"{scenario.sensing.rays}, but {made} with {self._n_rays} rays; {fix}"
            )
        if float(scenario.sensing.range) != self._range:
            raise ValueError(
                f"options['scenario']: {scenario.name!r} has sensing.range = "
                f"{scenario.sensing.range:g} m, but {made} with a range of {self._range:g} m "
                f"(the bound of the rangefinder readings); {fix}"
            )

    @staticmethod
    def _case_in(scenario: Scenario, name: Any, field: str) -> Case:
        if not isinstance(name, str):
            raise ValueError(f"{field}: expected a case name (str), got {type(name).__name__}")
        for c in scenario.cases:
            if c.name == name:
                return c
        shown = [c.name for c in scenario.cases[:20]]
        more = f", ... ({len(scenario.cases) - 20} more)" if len(scenario.cases) > 20 else ""
        raise ValueError(
            f"{field}: scenario {scenario.name!r} has no case named {name!r}; "
            f"choose one of: {', '.join(shown)}{more}"
        )

    def _views(self, scenario: Scenario) -> tuple[Any, Any]:
        """Everything in the world at t = 0 (what a jittered point must clear) and the
        static map (whose free space tells whether start and goal are connected)."""
        hit = self._jitter_views
        if hit is not None and hit[0] is scenario:
            return hit[1], hit[2]
        from apf_mujoco.planning.world import WorldView  # lazy: compiled kernels

        size, radius = scenario.world_size, scenario.robot.radius
        moving = [m.shape_at(0.0) for m in scenario.moving_obstacles]
        full = WorldView.from_shapes(size, radius, [*scenario.obstacles, *moving])
        static = WorldView.from_shapes(size, radius, scenario.obstacles)
        self._jitter_views = (scenario, full, static)
        return full, static

    def _jittered(self, scenario: Scenario, case: Case, jitter: float) -> Case:
        """``case`` with its start (and a static goal) moved by up to ``jitter`` (m)."""
        full, static = self._views(scenario)
        w, h = scenario.world_size

        def draw(p: tuple[float, float]) -> tuple[float, float] | None:
            dx, dy = self.np_random.uniform(-jitter, jitter, size=2)
            q = (float(p[0] + dx), float(p[1] + dy))
            inside = 0.0 <= q[0] <= w and 0.0 <= q[1] <= h
            return q if inside and full.clearance(q) >= JITTER_CLEARANCE else None

        connected = static.connected(case.start, case.goal)
        for _ in range(JITTER_TRIES):
            start = draw(case.start)
            goal = case.goal if case.target_motion is not None else draw(case.goal)
            if start is None or goal is None or math.dist(start, goal) <= self.goal_tol:
                continue
            if connected and not static.connected(start, goal):
                continue  # a goal the case's own start reaches stays reachable
            return dataclasses.replace(case, start=start, goal=goal)
        return case

    # ------------------------------------------------------------------- step
    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Hold the velocity set-points ``action * max_speed`` for one control period."""
        scene = self._scene
        if scene is None:
            raise RuntimeError("call reset() before step()")
        if self._done:
            raise RuntimeError("the episode has ended (terminated or truncated); call reset()")
        a = _action_array(action)
        before = scene.robot_xy()
        cmd = np.clip(a, -1.0, 1.0) * self.max_speed
        scene.set_command(cmd[0], cmd[1])
        self._physics()
        self._control_steps += 1
        terminated = self._collided or self._reached
        truncated = not terminated and self._physics_steps >= self._max_steps
        self._done = terminated or truncated
        obs = self._observation()
        if self.reward_type == "shaped":
            reward = self._shaped_reward(before)
            info = self._info()
        else:
            info = self._info()
            reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))
        return obs, reward, terminated, truncated, info

    def _geodesic_distance(self, xy: np.ndarray, target: np.ndarray | None = None) -> float:
        """The geodesic distance (m) from ``xy`` to the target (where it is now)."""
        from apf_mujoco.envs.geodesic_reward import GeodesicDistance  # lazy: kernels

        scene = self._scene
        assert scene is not None
        if self._geodesic is None or self._geodesic.scenario is not self._scenario:
            self._geodesic = GeodesicDistance(self._scenario)
        return self._geodesic.distance(xy, scene.target_xy() if target is None else target)

    def _shaped_reward(self, before: np.ndarray) -> float:
        """The ``"shaped"`` reward of the step that started at ``before``."""
        scene = self._scene
        assert scene is not None
        now, target = scene.robot_xy(), scene.target_xy()
        d_before = self._geodesic_distance(before, target)
        d_now = self._geodesic_distance(now, target)
        if not (math.isfinite(d_before) and math.isfinite(d_now)):  # not on the grid
            d_before, d_now = math.dist(before, target), math.dist(now, target)
        self._distance_to_go = d_now
        self._progress = d_before - d_now
        reward = self._progress
        if self._reached:
            reward += self.goal_bonus
        if self._collided:
            reward -= self.collision_penalty
        return float(reward)

    def _physics(self) -> None:
        """One control period of physics, as ``run_episode`` steps it: stops at once on
        contact or at the target (the sensors are then refreshed for the observation)."""
        scene = self._scene
        assert scene is not None
        n_sub = min(self._substeps, self._max_steps - self._physics_steps)
        for k in range(n_sub):
            # ray casting only where the next control step reads it
            scene.step(animate=True, sense=k == n_sub - 1)
            self._physics_steps += 1
            if scene.data.ncon and scene.in_collision():
                self._collided = True
            elif self._target_distance() <= self.goal_tol:
                self._reached = True
            if self._collided or self._reached:
                if k < n_sub - 1:
                    scene.forward()  # no time passes: the readings of this state
                return

    def _target_distance(self) -> float:
        """Robot centre to target, computed as ``run_episode`` computes it."""
        scene = self._scene
        assert scene is not None
        qpos, mocap = scene.data.qpos, scene.data.mocap_pos
        qx, qy = (int(i) for i in scene.robot_qpos_adr[:2])
        ox, oy = (float(o) for o in scene.robot_origin)
        tid = scene.target_mocap_id
        return math.hypot(ox + qpos[qx] - mocap[tid, 0], oy + qpos[qy] - mocap[tid, 1])

    # ------------------------------------------------------------ observation
    def _observation(self) -> dict[str, np.ndarray]:
        scene = self._scene
        assert scene is not None
        xy = scene.robot_xy()
        ranges = scene.rangefinder_distances()
        ranges[~np.isfinite(ranges)] = self._range  # nothing in range reads the range
        vec = np.concatenate([xy, [scene.robot_yaw()], scene.robot_velocity(), ranges])
        return {
            "observation": vec.astype(np.float32),
            "achieved_goal": xy.astype(np.float32),
            "desired_goal": scene.target_xy().astype(np.float32),
        }

    def _info(self) -> dict[str, Any]:
        scene, case = self._scene, self._case
        assert scene is not None and case is not None
        contacts = [list(p) for p in scene.robot_contacts()] if self._collided else []
        return {
            "is_success": bool(self._reached),
            "collision": bool(self._collided),
            "contacts": contacts,
            "distance": self._target_distance(),
            "sim_time": scene.time,
            "time_limit": float(case.time_limit),
            "elapsed_steps": self._control_steps,
            "scenario": self._scenario.name,
            "case": case.name,
            "knowledge": case.knowledge,
            **(
                {"geodesic_distance": self._distance_to_go, "progress": self._progress}
                if self.reward_type == "shaped"
                else {}
            ),
        }

    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any = None) -> np.ndarray:
        """The reward for reaching ``desired_goal`` from ``achieved_goal`` (both (..., 2)).

        Vectorised (GoalEnv's signature; ``info`` is not used): ``"sparse"`` gives 1.0
        within ``goal_tol`` and 0.0 beyond, ``"dense"`` ``exp(-distance)``. The
        ``"shaped"`` reward is a step's progress, not a function of the goals: it is
        read from ``info`` (``progress``, ``is_success``, ``collision``; a dict or an
        array of them), the goals are ignored (relabelling, as HER does, needs the
        other two).
        """
        if self.reward_type == "shaped":
            return self._shaped_from_info(info)
        a = np.asarray(achieved_goal, dtype=np.float64)
        d = np.asarray(desired_goal, dtype=np.float64)
        if a.shape[-1:] != (2,) or d.shape[-1:] != (2,):
            raise ValueError(
                f"achieved_goal, desired_goal: expected (..., 2) arrays, got shapes "
                f"{a.shape} and {d.shape}"
            )
        distance = np.linalg.norm(a - d, axis=-1)
        if self.reward_type == "sparse":
            return (distance <= self.goal_tol).astype(np.float64)
        return np.exp(-distance)

    def _shaped_from_info(self, info: Any) -> np.ndarray:
        """The ``"shaped"`` reward of the step(s) whose ``info`` (dict or array of) is given."""
        infos = np.asarray(info, dtype=object)
        flat = [infos.item()] if infos.ndim == 0 else list(infos.flat)
        if not all(isinstance(i, Mapping) and "progress" in i for i in flat):
            raise ValueError(
                "compute_reward: the 'shaped' reward is read from the info of step() "
                "(its 'progress'); pass that info (or an array of them)"
            )
        rewards = [
            i["progress"]
            + self.goal_bonus * bool(i["is_success"])
            - self.collision_penalty * bool(i["collision"])
            for i in flat
        ]
        return np.asarray(rewards, dtype=np.float64).reshape(infos.shape)

    # ---------------------------------------------------------------- render
    def render(self) -> np.ndarray | None:
        """With ``render_mode="rgb_array"``: the current frame, (height, width, 3) uint8."""
        if self.render_mode is None:
            gym.logger.warn(
                "render() was called without a render_mode; make the env with "
                "render_mode='rgb_array'"
            )
            return None
        if self._scene is None:
            raise RuntimeError("call reset() before render()")
        if self._renderer is None:
            from apf_mujoco.sim.render import EpisodeRenderer  # lazy: OpenGL

            self._renderer = EpisodeRenderer(
                self._scene,
                width=self._width,
                height=self._height,
                camera=self._camera,
                show_rays=self._show_rays,
            )
        return self._renderer.render()

    def _close_renderer(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def close(self) -> None:
        """Close the renderer (the env may still be reset and used afterwards)."""
        self._close_renderer()


def max_episode_steps(
    scenario: str | os.PathLike[str] | Scenario = "paper_like",
    case: str | None = None,
    control_dt: float = 0.05,
    physics_dt: float = 0.002,
) -> int:
    """Control steps of ``case``'s time limit (the longest case's when ``case`` is None)
    at a control period ``control_dt`` (s) of whole physics steps ``physics_dt`` (s):
    the step at which :class:`OmniNavEnv` truncates an episode of it."""
    scn = _load(scenario, "scenario")
    cases = [OmniNavEnv._case_in(scn, case, "case")] if case is not None else scn.cases
    substeps = round(control_dt / physics_dt)
    physics = max(math.ceil(c.time_limit / physics_dt - 1e-9) for c in cases)
    return math.ceil(physics / substeps)


def make_env(**kwargs: Any) -> gym.Wrapper:
    """The entry point of ``apf_mujoco/OmniNav-v0``: an :class:`OmniNavEnv` in a
    ``TimeLimit`` of its own :attr:`~OmniNavEnv.max_episode_steps` (so that
    ``env.spec.max_episode_steps`` is that of the scenario and case asked for)."""
    env = OmniNavEnv(**kwargs)
    return gym.wrappers.TimeLimit(env, env.max_episode_steps)
