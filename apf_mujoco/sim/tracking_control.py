"""The command side of a control step: the planned path turned into velocity
commands, as the episode loop and the Gymnasium expert both drive it.

:class:`TrackingControl` holds a :class:`~apf_mujoco.sim.controller.PathTracker`
on the path to drive (a one-shot plan without the loops and cusps of its APF
sequence, :func:`~apf_mujoco.sim.controller.simplify_path`), the clearance filter
on what the robot knows of the map (:func:`known_obstacle_rows`) or, without a
map, on the rangefinder hits, and the relative clearance to the moving obstacles
the latest plan saw (paper Section 4.5).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from apf_mujoco.planning.scenario import Case, Scenario
from apf_mujoco.sim.clearance_filter import moving_clearances, sensed_clearances
from apf_mujoco.sim.controller import PathTracker, simplify_path
from apf_mujoco.sim.scene import Scene

__all__ = ["TrackingControl", "known_obstacle_rows"]


def _drive_path(plan_path: np.ndarray, start: np.ndarray) -> np.ndarray:
    """The path to track: ``plan_path``, starting exactly at ``start`` (the robot)."""
    path = np.asarray(plan_path, dtype=float).reshape(-1, 2)
    if len(path) == 0 or np.linalg.norm(path[0] - start) > 1e-9:
        path = np.vstack([start, path])
    return path


def _simplified(path: np.ndarray, scenario: Scenario, case: Case) -> np.ndarray:
    """``path`` without the loops and cusps an APF sequence leaves (back and forth
    between two points, circling back), cut only where the shortcut is at least as
    clear in the case's a-priori C-space as what it replaces (:func:`simplify_path`)."""
    from apf_mujoco.planning.world import WorldView  # lazy: the planner is heavy

    world = WorldView.for_case(scenario, case)
    return simplify_path(path, world.segment_clearance, 0.5 * scenario.params.step)


def known_obstacle_rows(scene: Scene, knowledge: str) -> np.ndarray:
    """Rows of ``scene.obstacle_geom_ids`` the tracker's clearance filter may use: what
    the robot knows of the map (``known``: everything, moving obstacles where they are
    now; ``partial``: walls and static obstacles; ``unknown``: nothing)."""
    ids = scene.obstacle_geom_ids
    if knowledge == "known":
        return np.arange(len(ids))
    if knowledge == "partial":
        mapped = np.concatenate([scene.wall_geom_ids, scene.static_obstacle_geom_ids])
        return np.flatnonzero(np.isin(ids, mapped))
    return np.zeros(0, dtype=int)


class TrackingControl:
    """The command side of one control step of :func:`run_episode`.

    It drives ``path`` (the first plan, from ``start``: default ``case.start``) with a
    :class:`~apf_mujoco.sim.controller.PathTracker`: a one-shot plan (``governed``
    false) without its loops and cusps when ``cut_loops`` (:func:`simplify_path`),
    the clearance filter on the obstacle rows ``rows`` (:func:`known_obstacle_rows`),
    and, when ``governed`` (plans change under the robot), the rangefinder speed
    governor. :meth:`follow` hands over a new path (a replan), :meth:`command` turns
    the robot position into the velocity command of this control step.

    The episode loop and the Gymnasium expert (:class:`apf_mujoco.envs.expert.ApfPolicy`)
    both use it, so that they command the robot alike.
    """

    def __init__(
        self,
        scenario: Scenario,
        case: Case,
        path: np.ndarray,
        *,
        control_dt: float,
        goal_tol: float,
        max_accel: float,
        response_time: float,
        governed: bool,
        rows: np.ndarray,
        cut_loops: bool = True,
        start: np.ndarray | None = None,
        sensed_filter: bool = True,
        ray_spacing: float = 0.0,
    ) -> None:
        planned = np.asarray(path, dtype=float).reshape(-1, 2)
        first = np.array(case.start if start is None else start, dtype=float)
        drive = _drive_path(planned, first)
        if cut_loops and not governed:  # a one-shot plan in the case's own map
            drive = _simplified(drive, scenario, case)
        self.tracker = PathTracker(
            drive,
            scenario.robot.max_speed,
            max_accel,
            goal_tol,
            control_dt=control_dt,
            response_time=response_time,
        )
        self.governed = governed
        self.rows = np.asarray(rows, dtype=int)
        #: Governed without a map (unknown worlds): the clearance filter holds the
        #: robot off the rangefinder hits instead (:func:`sensed_clearances`).
        self.sensed_filter = sensed_filter
        #: The rays' angle apart (radians): the sensed filter allows for a corner
        #: between two rays (:func:`~apf_mujoco.sim.clearance_filter.between_rays_factor`).
        #: Off with the mechanism ``seen_clearance`` (as the obstacle memory's points).
        self.ray_spacing = float(ray_spacing) if scenario.tuning.enabled("seen_clearance") else 0.0
        #: The moving obstacles of the latest plan (:meth:`follow`): the clearance
        #: filter holds the robot's approach *relative* to each (:func:`moving_clearances`).
        self.moving: np.ndarray | None = None
        #: What the latest plan remembered of the obstacles near the robot
        #: (:attr:`PlanResult.nearby`): the speed governor and the sensed filter
        #: keep off it as off the current hits.
        self.nearby: np.ndarray | None = None

    def follow(
        self,
        path: np.ndarray,
        position: np.ndarray,
        moving: np.ndarray | None = None,
        nearby: np.ndarray | None = None,
    ) -> None:
        """Track ``path`` from now on, starting at the robot's ``position``;
        ``moving``: the moving obstacles the plan saw (:attr:`PlanResult.moving`);
        ``nearby``: the remembered obstacle points near the robot
        (:attr:`PlanResult.nearby`)."""
        self.tracker.reset(_drive_path(np.asarray(path, float), position))
        self.moving = moving
        self.nearby = nearby

    def command(
        self,
        position: np.ndarray,
        obstacle_gaps: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
        hits: Callable[[], np.ndarray],
        radius: float,
    ) -> np.ndarray:
        """The velocity command (vx, vy) for the robot at ``position``.

        ``obstacle_gaps(position)``: the gaps and normals of every obstacle row
        (:meth:`Scene.obstacle_gaps`; read only when the filter has rows);
        ``hits()``: the rangefinder hit points (:meth:`Scene.rangefinder_hits`; read
        only when ``governed``); ``radius``: the robot radius.
        """
        clearances = None
        if len(self.rows):
            gaps, normals = obstacle_gaps(position)
            clearances = (gaps[self.rows], normals[self.rows])
        if self.governed:
            seen = hits()
            if self.nearby is not None and len(self.nearby):  # and what was seen before
                seen = np.vstack([np.asarray(seen, dtype=float).reshape(-1, 2), self.nearby])
            if clearances is None and self.sensed_filter:  # no map: the filter on the hits
                clearances = sensed_clearances(position, seen, radius, self.ray_spacing)
            if self.moving is not None and len(self.moving):
                clearances = _with_moving(
                    clearances, moving_clearances(position, self.moving, radius)
                )
            return self.tracker.command(position, seen, radius, clearances=clearances)
        return self.tracker.command(position, clearances=clearances)


def _with_moving(
    clearances: tuple[np.ndarray, ...] | None, moving: tuple[np.ndarray, np.ndarray, np.ndarray]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The clearance filter's static ``clearances`` (closing speed 0) and ``moving`` ones."""
    if clearances is None:
        return moving
    gaps, normals = clearances[0], clearances[1]
    return (
        np.concatenate([gaps, moving[0]]),
        np.vstack([normals, moving[1]]),
        np.concatenate([np.zeros(len(gaps)), moving[2]]),
    )
