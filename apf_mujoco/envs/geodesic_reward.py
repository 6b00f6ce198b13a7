"""The geodesic distance to the target behind :class:`~apf_mujoco.envs.omni_nav.OmniNavEnv`'s
``"shaped"`` reward.

:class:`GeodesicDistance` measures the shortest way from a point to the target that
keeps the robot's C-space clearance, on the scenario's static obstacles, with the
planner's own geodesic fields (:func:`apf_mujoco.planning.geodesic.geodesic_field`:
Dijkstra from the goal over a grid of the planner's cell size, with its wall-clearance
cost), so the distance goes round walls instead of through them. A field is made for
the target where it is; a moving target gets a new field when it has moved more than
one grid cell from the last one (the fields are memoised on the map).

A point the grid does not connect to the target (behind a passage narrower than its
cells, or with no free cell that sees it) has an infinite distance; the env then
measures that step's progress in straight lines instead.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from apf_mujoco.planning.geodesic import geodesic_field
from apf_mujoco.planning.geodesic_field import GeodesicField
from apf_mujoco.planning.scenario import Scenario
from apf_mujoco.planning.world import WorldView

__all__ = ["GeodesicDistance"]


class GeodesicDistance:
    """``distance(point, target)``: the geodesic distance (m) on ``scenario``'s static map."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self._world = WorldView.from_shapes(
            scenario.world_size, scenario.robot.radius, scenario.obstacles
        )
        self._field: GeodesicField | None = None
        self._target: np.ndarray | None = None

    def _field_to(self, target: np.ndarray) -> GeodesicField | None:
        """The field of ``target``, or of a target within one cell of it (a moving one)."""
        last = self._target
        if last is not None:
            cell = self._field.h if self._field is not None else 0.0
            if float(np.hypot(*(target - last))) <= cell:
                return self._field
        scn = self.scenario
        self._field = geodesic_field(self._world, target, scn.params, scn.tuning)
        self._target = target.copy()
        return self._field

    def distance(self, point: Sequence[float], target: Sequence[float]) -> float:
        """The geodesic distance (m) from ``point`` to ``target``; ``inf`` where the
        grid does not connect them."""
        q = np.asarray(point, dtype=np.float64)
        g = np.asarray(target, dtype=np.float64)
        field = self._field_to(g)
        if field is None:
            return math.inf
        cell = field.entry(self._world, q)
        if cell < 0:
            return math.inf
        centre = field.centres(np.array([cell]))[0]
        return float(np.hypot(*(q - centre)) + field.distances(np.array([cell]))[0])
