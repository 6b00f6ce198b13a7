"""The ``rooms`` family: an office floor, a grid of rooms with a door in every wall.

Square rooms (``room_size``, 5.0, stretched to fill the world) separated by thin
walls (``wall_thickness``, 0.15); every wall between two rooms has a door
(``door_width``, default 3 robot diameters) at a random place; up to
``furniture`` (2) boxes per room, kept at least ``2 (robot_radius + margin) +
0.2`` from the walls, so they never block a door nor cut a room in two. Its
free C-space is one component: never redrawn.
"""

from __future__ import annotations

import math

import numpy as np

from apf_mujoco.bench.families.family import CANDIDATES, Common, Family, random_points
from apf_mujoco.bench.families.options import integer, number
from apf_mujoco.bench.world_generation import GenerationError
from apf_mujoco.planning.scenario import Box, Obstacle

__all__ = ["FAMILY", "build"]


def build(
    rng: np.random.Generator,
    common: Common,
    room_size: float = 5.0,
    door_width: float | None = None,
    wall_thickness: float = 0.15,
    furniture: int = 2,
) -> tuple[list[Obstacle], np.ndarray]:
    """The floor's walls and furniture, and uniform candidate points."""
    size, r, m = common.size, common.robot_radius, common.margin
    t = number("wall_thickness", wall_thickness, 0.0, 1.0, lo_open=True)
    dw = 6.0 * r if door_width is None else door_width
    dw = number("door_width", dw, 2.0 * (r + m), size, lo_open=True)
    room = number("room_size", room_size, 0.0, size, lo_open=True)
    k_max = integer("furniture", furniture, 0, 20)
    n = max(1, round(size / room))
    pitch = size / n
    post = max(t, 0.3)  # wall left beside each end of a door
    if n > 1 and pitch < dw + t + 2.0 * post:
        raise GenerationError(
            f"door_width {dw:g} m does not fit the walls of rooms {pitch:g} m wide; "
            "use a smaller door_width or a larger room_size"
        )
    obstacles = _walls(rng, size, n, t, dw, post)
    keep = 2.0 * (r + m) + 0.2  # free strip along every wall: doors stay connected
    obstacles += _furniture(rng, n, pitch, t, keep, k_max)
    return obstacles, random_points(rng, size, r, CANDIDATES)


def _walls(
    rng: np.random.Generator, size: float, n: int, t: float, dw: float, post: float
) -> list[Obstacle]:
    """The inner walls of ``n`` x ``n`` rooms, a door of width ``dw`` in each room's wall."""
    pitch = size / n
    obstacles: list[Obstacle] = []
    for k in range(1, n):
        line = k * pitch
        for vertical in (True, False):
            lo = t / 2.0 + post + dw / 2.0  # door centre within its segment
            doors = [
                a * pitch + float(rng.uniform(lo, pitch - lo)) for a in range(n)
            ]  # one door per room-to-room wall
            edges = [0.0]
            for d in doors:
                edges.extend((d - dw / 2.0, d + dw / 2.0))
            edges.append(size)
            for a, b in zip(edges[::2], edges[1::2], strict=True):
                c, length = (a + b) / 2.0, b - a
                if vertical:
                    obstacles.append(Box((line, c), (t, length), 0.0))
                else:
                    obstacles.append(Box((c, line), (length, t), 0.0))
    return obstacles


def _furniture(
    rng: np.random.Generator, n: int, pitch: float, t: float, keep: float, k_max: int
) -> list[Obstacle]:
    """Up to ``k_max`` boxes per room, ``keep`` off its walls."""
    obstacles: list[Obstacle] = []
    for i in range(n):
        for j in range(n):
            x0, y0 = i * pitch + t / 2.0 + keep, j * pitch + t / 2.0 + keep
            inner = pitch - t - 2.0 * keep
            if inner <= 0.4 or k_max == 0:
                continue
            for _ in range(int(rng.integers(k_max + 1))):
                sx, sy = rng.uniform(0.4, min(1.6, inner), size=2)
                yaw = float(rng.uniform(-math.pi / 2, math.pi / 2))
                c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
                hx, hy = (c * sx + s * sy) / 2.0, (s * sx + c * sy) / 2.0
                if 2.0 * hx > inner or 2.0 * hy > inner:
                    continue
                cx = x0 + float(rng.uniform(hx, inner - hx))
                cy = y0 + float(rng.uniform(hy, inner - hy))
                obstacles.append(Box((cx, cy), (float(sx), float(sy)), yaw))
    return obstacles


FAMILY = Family("rooms", build, connected=True, obstacle_range=(8.0, 14.0))
