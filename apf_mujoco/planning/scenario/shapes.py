"""The obstacles of a scenario and how the moving ones move.

A :class:`Box` (full side lengths, rotated by ``yaw``) or a :class:`Cylinder`
(a disc); a :class:`PathMotion` is constant-speed motion along a polyline, and a
:class:`MovingObstacle` is a shape that follows one. Lengths in metres, angles
in radians, speeds in m/s.
"""

from __future__ import annotations

import bisect
import dataclasses
import math
from dataclasses import dataclass
from functools import cached_property
from itertools import pairwise
from typing import Literal

Point = tuple[float, float]


@dataclass(frozen=True)
class Box:
    """A rectangle with full side lengths ``size`` rotated by ``yaw`` about its center."""

    center: Point
    size: Point
    yaw: float = 0.0

    @property
    def kind(self) -> Literal["box"]:
        return "box"

    def corners(self) -> tuple[Point, Point, Point, Point]:
        """The four corners, counter-clockwise, starting at local (-x, -y)."""
        hx, hy = self.size[0] / 2.0, self.size[1] / 2.0
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        cx, cy = self.center
        local = ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))
        p0, p1, p2, p3 = ((cx + c * x - s * y, cy + s * x + c * y) for x, y in local)
        return (p0, p1, p2, p3)


@dataclass(frozen=True)
class Cylinder:
    """A disc (a vertical cylinder in MuJoCo) of ``radius`` around ``center``."""

    center: Point
    radius: float

    @property
    def kind(self) -> Literal["cylinder"]:
        return "cylinder"


Obstacle = Box | Cylinder


def _distance_to(shape: Obstacle, p: Point) -> tuple[float, bool]:
    """Exact Euclidean distance from ``p`` to ``shape`` and whether ``p`` is in it.

    Points on the boundary count as inside (distance 0).
    """
    dx, dy = p[0] - shape.center[0], p[1] - shape.center[1]
    if isinstance(shape, Cylinder):
        dist = math.hypot(dx, dy) - shape.radius
        return max(dist, 0.0), dist <= 0.0
    c, s = math.cos(shape.yaw), math.sin(shape.yaw)
    lx, ly = c * dx + s * dy, -s * dx + c * dy  # p in the box frame
    ox = abs(lx) - shape.size[0] / 2.0
    oy = abs(ly) - shape.size[1] / 2.0
    inside = ox <= 0.0 and oy <= 0.0
    return math.hypot(max(ox, 0.0), max(oy, 0.0)), inside


# ----------------------------------------------------------------------------- motion


@dataclass(frozen=True)
class PathMotion:
    """Constant-speed motion along a polyline, starting at ``path[0]`` at t = 0.

    ``loop=True`` goes back and forth along the path forever (ping-pong);
    ``loop=False`` stops at the last point.
    """

    path: tuple[Point, ...]
    speed: float
    loop: bool

    @cached_property
    def _cumulative(self) -> tuple[float, ...]:
        acc = [0.0]
        for a, b in pairwise(self.path):
            acc.append(acc[-1] + math.dist(a, b))
        return tuple(acc)

    @property
    def length(self) -> float:
        """Total length of the polyline in metres."""
        return self._cumulative[-1]

    def position_at(self, t: float) -> Point:
        """Position at time ``t`` seconds; ``path[0]`` for t <= 0."""
        total = self.length
        travelled = self.speed * t
        if not travelled > 0.0 or total <= 0.0:  # also catches NaN
            return self.path[0]
        if self.loop:
            if not math.isfinite(travelled):
                return self.path[0]
            travelled = math.fmod(travelled, 2.0 * total)
            if travelled > total:
                travelled = 2.0 * total - travelled
        elif travelled >= total:
            return self.path[-1]
        return self._point_at_distance(travelled)

    def _point_at_distance(self, s: float) -> Point:
        cum = self._cumulative
        i = min(max(bisect.bisect_right(cum, s) - 1, 0), len(self.path) - 2)
        seg = cum[i + 1] - cum[i]
        (ax, ay), (bx, by) = self.path[i], self.path[i + 1]
        if seg <= 0.0:
            return (bx, by)
        f = min(max((s - cum[i]) / seg, 0.0), 1.0)
        return (ax + f * (bx - ax), ay + f * (by - ay))


@dataclass(frozen=True)
class MovingObstacle:
    """An obstacle ``shape`` (centered at ``motion.path[0]``) that follows ``motion``."""

    shape: Box | Cylinder
    motion: PathMotion

    def shape_at(self, t: float) -> Box | Cylinder:
        """A copy of ``shape`` centered where the obstacle is at time ``t``."""
        return dataclasses.replace(self.shape, center=self.motion.position_at(t))
