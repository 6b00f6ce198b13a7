"""The world frame and the map frame: points and paths from one to the other (ours).

A scenario's world frame has its origin at the world's lower-left corner
(SCENARIO.md). The optional ``world.origin`` of a scenario file (our
extension, :attr:`~apf_mujoco.planning.scenario.Scenario.origin`) is where that
corner lies in a map frame -- an imported ROS map's ``map`` frame: a map-frame
point is the world point plus ``origin`` (no rotation, no scale). Without
``world.origin`` the two frames are the same.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from apf_mujoco.planning.scenario import Scenario

#: The frames points can be given and reported in.
FRAMES: tuple[str, ...] = ("world", "map")

__all__ = ["FRAMES", "check_frame", "from_frame", "to_frame"]


def check_frame(frame: str) -> str:
    """``frame`` when it is one of :data:`FRAMES`, else :class:`ValueError` naming it."""
    if not isinstance(frame, str) or frame not in FRAMES:
        raise ValueError(f"frame: must be one of {', '.join(FRAMES)}, got {frame!r}")
    return frame


def _origin(scenario: Scenario | Sequence[float]) -> np.ndarray:
    origin = scenario.origin if isinstance(scenario, Scenario) else scenario
    return np.asarray(origin, dtype=np.float64).reshape(2)


def _points(points: ArrayLike) -> np.ndarray:
    p = np.array(points, dtype=np.float64)
    if p.size == 0:
        return p.reshape(0, 2)
    if p.shape[-1] != 2:
        raise ValueError(f"points: expected [x, y] points, got an array of shape {p.shape}")
    return p


def to_frame(
    points: ArrayLike, scenario: Scenario | Sequence[float], frame: str = "map"
) -> np.ndarray:
    """World points (one ``[x, y]`` or a path ``(n, 2)``) in ``frame``: shifted by the
    scenario's ``world.origin`` (or the ``origin`` given) for ``"map"``, as they are
    for ``"world"``. A new float array of the same shape."""
    p = _points(points)
    return p + _origin(scenario) if check_frame(frame) == "map" else p


def from_frame(
    points: ArrayLike, scenario: Scenario | Sequence[float], frame: str = "map"
) -> np.ndarray:
    """Points given in ``frame`` as world points: the inverse of :func:`to_frame`."""
    p = _points(points)
    return p - _origin(scenario) if check_frame(frame) == "map" else p
