"""The plan result, and the checks of a planner's inputs.

:class:`PlanResult` is what every planner returns -- the one-shot planners of
:mod:`apf_mujoco.planning.planners` and the replanner of
:mod:`apf_mujoco.planning.replanning` -- and :class:`PlannerError` what they
raise for bad arguments; both sides import them from here.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from apf_mujoco.planning.geometry import polyline_length
from apf_mujoco.planning.scenario import Params
from apf_mujoco.planning.world import WorldView


class PlannerError(ValueError):
    """Bad planner name or arguments."""


@dataclass(frozen=True)
class PlanResult:
    """What a planner returns.

    ``path`` is the path to drive (the RS path for ``*-rs`` planners, otherwise
    the APF points); ``apf_path`` the improved/traditional APF point sequence it
    came from. ``plan_time_ms`` is the wall time of this call. ``direction`` is
    ``"backward"`` when the bidirectional planner kept the goal->start plan.
    """

    planner: str
    success: bool
    reason: str
    path: np.ndarray
    apf_path: np.ndarray
    plan_time_ms: float
    wall_follows: int = 0
    direction: str = "forward"
    #: Replanning: the robot should not drive on (``reason`` says why: the goal is
    #: ``unreachable``, the wall round it was lapped, the robot ``stalled``).
    ends_episode: bool = False
    #: Replanning, rules "ours" in sensed worlds: the moving obstacles seen now,
    #: (K, 5) rows ``x, y, vx, vy, id`` (:meth:`MovingObstacles.seen_now`), for the
    #: velocity commands' clearance filter; ``None`` where nothing is tracked.
    moving: np.ndarray | None = None
    #: Replanning in unknown worlds: the remembered obstacle points near the robot
    #: (within :data:`~apf_mujoco.planning.replanning.NEARBY_REACH`, the robot's own
    #: recent positions taken as free), (K, 2), so that the velocity commands keep
    #: off what was seen before as off the current rays (``seen_clearance``);
    #: ``None`` where nothing is remembered.
    nearby: np.ndarray | None = None
    #: Wall time (ms) this call spent preparing the map (:func:`prepare`), apart
    #: from ``plan_time_ms``: 0 when the view was prepared before.
    prepare_ms: float = 0.0

    @property
    def path_length(self) -> float:
        return polyline_length(self.path)

    @property
    def apf_length(self) -> float:
        return polyline_length(self.apf_path)

    def min_clearance(self, world: WorldView) -> float:
        """Least C-space clearance along the returned path."""
        if len(self.path) < 2:
            return world.clearance(self.path[0]) if len(self.path) else float("nan")
        return float(world.path_clearances(self.path).min())


def finite_point(name: str, p: Sequence[float]) -> np.ndarray:
    """``p`` as a finite (x, y) array, or :class:`PlannerError` naming ``name``."""
    try:
        a = np.asarray(p, dtype=np.float64)
    except (TypeError, ValueError):
        raise PlannerError(f"{name}: expected (x, y) numbers, got {p!r}") from None
    if a.shape != (2,):
        raise PlannerError(f"{name}: expected (x, y), got shape {a.shape}")
    if not np.isfinite(a).all():
        raise PlannerError(f"{name}: not finite: ({a[0]}, {a[1]})")
    return a


def check_point(name: str, p: Sequence[float], world: WorldView) -> np.ndarray:
    """``p`` as a finite (x, y) inside the world and outside every known obstacle."""
    a = finite_point(name, p)
    W, H = world.size
    if world.border and not (0.0 <= a[0] <= W and 0.0 <= a[1] <= H):
        raise PlannerError(
            f"{name} ({a[0]:g}, {a[1]:g}) is outside the world [0, {W:g}] x [0, {H:g}]"
        )
    c = world.clearance(a)
    if c < -1e-9:
        raise PlannerError(
            f"{name} ({a[0]:g}, {a[1]:g}) is inside an obstacle or closer than the robot radius "
            f"to one (C-space clearance {c:.3f} m)"
        )
    return a


def check_params(params: Params) -> Params:
    """Every Table 1 parameter finite and > 0."""
    for f in dataclasses.fields(params):
        v = getattr(params, f.name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            raise PlannerError(f"params.{f.name}: must be a finite number > 0, got {v!r}")
    return params
