"""The expert of ``apf_mujoco/OmniNav-v0``: the improved APF-RS controller of ``apf-mujoco run``.

:class:`ApfPolicy` maps an observation of :class:`~apf_mujoco.envs.omni_nav.OmniNavEnv`
to the action :func:`~apf_mujoco.sim.episode.run_episode` would command in that state:

* a case with a static target in a known world is planned once (``plan_case``, the
  same planner), and the plan is driven without its loops and cusps
  (:func:`~apf_mujoco.sim.controller.simplify_path`);
* a moving target, moving obstacles, or a partially known / unknown world replan
  every control step with :class:`~apf_mujoco.planning.replanning.Replanner`, fed with
  the observation's rangefinder readings (a :class:`~apf_mujoco.planning.perception.Scan`);
* the command is that of :class:`~apf_mujoco.sim.episode.TrackingControl`, the code
  ``run_episode`` uses: :class:`~apf_mujoco.sim.controller.PathTracker` with the
  clearance filter on the obstacles the case's map gives the robot, and the
  rangefinder speed governor when replanning.

So the env driven by the policy gives the commands ``run_episode`` gives: the same
driven path, the same success (``tests/test_gym_env.py`` checks it).

What it reads: the robot position, the target and the rangefinder readings of the
observation, in float64 (the observation is float32: the policy takes these values
from the env's state, after checking that the observation's position is the robot's,
so it commands exactly what ``run_episode`` commands); from the env, what the robot knows beside
its sensors -- the scenario and the episode's case, the clock (``sim_time``), the
ray directions of the ring, and the gaps to the obstacles of the case's a-priori
map (all of them in a known world, moving ones where they are now; the static ones
in a partial world; none in an unknown world). It must therefore be called with the
latest observation of that env (it checks that the position matches).

A new episode (a reset of the env) is noticed by itself; :meth:`ApfPolicy.reset`
forgets the current one by hand (the next call plans again from where the robot is).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from apf_mujoco.envs.omni_nav import OmniNavEnv
from apf_mujoco.planning.perception import Scan
from apf_mujoco.planning.planners import PLANNERS, PlanResult
from apf_mujoco.sim.episode import (
    TrackingControl,
    known_obstacle_rows,
    needs_replanning,
)

__all__ = ["ApfPolicy"]


class ApfPolicy:
    """``action = policy(observation)``: the improved APF-RS expert of :class:`OmniNavEnv`.

    Parameters
    ----------
    env:
        The env (or a wrapper of it) whose observations the policy is given.
    planner:
        A planner of ``apf-mujoco run`` (:data:`~apf_mujoco.planning.planners.PLANNERS`;
        cases that replan accept ``apf``, ``improved-apf`` and ``improved-apf-rs``).
    seed:
        Seed of the replanner's random wall-following side (rule (d)); ``run --seed``.
    replan:
        Replan every control step (True), plan once (False), or as ``run_episode``
        decides (None: when the target or obstacles move or the map is not known).
    max_accel, clearance_filter, cut_loops:
        As for :func:`~apf_mujoco.sim.episode.run_episode`.
    """

    def __init__(
        self,
        env: Any,
        planner: str = "improved-apf-rs",
        *,
        seed: int = 0,
        replan: bool | None = None,
        max_accel: float = 2.0,
        clearance_filter: bool = True,
        cut_loops: bool = True,
    ) -> None:
        base = getattr(env, "unwrapped", env)
        if not isinstance(base, OmniNavEnv):
            raise TypeError(
                f"env: expected an OmniNavEnv (apf_mujoco/OmniNav-v0) or a wrapper of one, "
                f"got {type(base).__name__}"
            )
        if planner not in PLANNERS:
            raise ValueError(f"planner: unknown {planner!r}; choose one of: {', '.join(PLANNERS)}")
        if not (isinstance(max_accel, (int, float)) and max_accel > 0):
            raise ValueError(f"max_accel: must be a number > 0 (m/s^2), got {max_accel!r}")
        from apf_mujoco.planning.planners import warm_up  # lazy: compiles the kernels once

        warm_up()
        self.env: OmniNavEnv = base
        self.planner = planner
        self.seed = int(seed)
        self.replan = replan
        self.max_accel = float(max_accel)
        self.clearance_filter = bool(clearance_filter)
        self.cut_loops = bool(cut_loops)
        #: The plan being followed (the latest replan when replanning); None before a call.
        self.plan: PlanResult | None = None
        #: Plans made in the current episode.
        self.n_plans = 0
        self._episode: int | None = None
        self._step = -1
        self._action = np.zeros(2)
        self._control: TrackingControl | None = None
        self._replanner: Any = None
        self._stopped = False

    @property
    def replanning(self) -> bool:
        """Whether the current episode replans every control step."""
        return self._replanner is not None

    def reset(self) -> None:
        """Forget the current episode: the next call plans afresh from where the robot is.

        Not needed after ``env.reset()``, which the policy notices by itself."""
        self._episode = None
        self._step = -1
        self._control = None
        self._replanner = None
        self.plan = None
        self.n_plans = 0

    def __call__(self, observation: Any) -> np.ndarray:
        """The action (float64, shape (2,), in [-1, 1]) for the env's latest ``observation``.

        Calling it again on the same step returns the same action (the replanner
        advances once per control step)."""
        env = self.env
        scene = env.scene
        if scene is None:
            raise RuntimeError("reset the env before asking the policy for an action")
        obs = self._observation_vector(observation)
        # The observation is float32; its float64 values are the env's own state.
        position = scene.robot_xy()
        if not np.array_equal(obs[:2].astype(np.float32), position.astype(np.float32)):
            raise ValueError(
                "observation: its position is not where the env's robot is; pass the latest "
                "observation of the env the policy was made from, unchanged by wrappers"
            )
        target = scene.target_xy()
        if self._episode != env.episode:
            self.reset()
        elif self._step == env.elapsed_steps:
            return self._action.copy()

        # the rangefinder readings (the observation's, in float64): inf is nothing in range
        distances = scene.rangefinder_distances()
        distances[~(distances < env.sensing_range)] = np.inf
        directions = scene.ray_directions()
        scan = Scan(position.copy(), directions, distances, env.sensing_range)
        if self._episode is None:
            self._begin(position, target, scan)
        elif self._replanner is not None and not self._stopped:
            self._follow(self._replanner.update(env.sim_time, position, target, scan), position)

        if self._stopped:
            command = np.zeros(2)
        else:
            assert self._control is not None
            hit = np.isfinite(distances)
            hits = position + distances[hit, None] * directions[hit]
            command = self._control.command(
                position, scene.obstacle_gaps, lambda: hits, scene.robot_radius
            )
        self._step = env.elapsed_steps
        self._action = np.clip(np.asarray(command, dtype=np.float64) / env.max_speed, -1.0, 1.0)
        return self._action.copy()

    def _observation_vector(self, observation: Any) -> np.ndarray:
        if not isinstance(observation, dict) or "observation" not in observation:
            raise ValueError(
                "observation: expected the env's dict observation (keys observation, "
                f"achieved_goal, desired_goal), got {type(observation).__name__}"
            )
        obs = np.asarray(observation["observation"], dtype=np.float64).reshape(-1)
        expected = 5 + self.env.n_rays
        if obs.shape != (expected,):
            raise ValueError(
                f"observation['observation']: expected {expected} values "
                f"(x, y, yaw, vx, vy and {self.env.n_rays} ranges), got {obs.shape[0]}"
            )
        return obs

    def _begin(self, position: np.ndarray, target: np.ndarray, scan: Scan) -> None:
        """The first plan of an episode (or after :meth:`reset`), as ``run_episode`` makes it."""
        env = self.env
        scenario, case, scene = env.scenario, env.case, env.scene
        assert case is not None and scene is not None
        replanning = needs_replanning(scenario, case) if self.replan is None else self.replan
        if replanning:
            from apf_mujoco.planning.replanning import Replanner

            self._replanner = Replanner(scenario, case, self.planner, seed=self.seed)
            first = self._replanner.update(env.sim_time, position, target, scan)
        else:
            from apf_mujoco.planning.planners import plan_case

            self._replanner = None
            first = plan_case(scenario, case, self.planner, start=position, goal=target)
        rows = (
            known_obstacle_rows(scene, case.knowledge)
            if self.clearance_filter
            else np.zeros(0, dtype=int)
        )
        self._control = TrackingControl(
            scenario,
            case,
            first.path,
            control_dt=env.control_dt,
            goal_tol=env.goal_tol,
            max_accel=self.max_accel,
            response_time=scene.drive_time_constant,
            governed=replanning,
            rows=rows,
            cut_loops=self.cut_loops,
            start=position,
            sensed_filter=self.clearance_filter,
            ray_spacing=2.0 * math.pi / max(env.n_rays, 1),
        )
        self.plan, self.n_plans = first, 1
        # a failed one-shot plan is not driven (run_episode simulates nothing), nor
        # one that ends the episode (run_episode stops there: self.plan.reason says why)
        self._stopped = (not replanning and not first.success) or first.ends_episode
        self._episode = env.episode

    def _follow(self, plan: PlanResult, position: np.ndarray) -> None:
        assert self._control is not None
        self._control.follow(plan.path, position, plan.moving, plan.nearby)
        self.plan = plan
        self.n_plans += 1
        if plan.ends_episode:  # stalled, unreachable, wall_lap: run_episode ends here
            self._stopped = True
