"""Moving cylinders across the cases' shortest ways (the ``movers`` option of every family).

``movers`` cylinders (radius :data:`MOVER_RADIUS`, :data:`MOVER_SPEED` m/s, back
and forth) cross the cases' ways -- the shortest way of case ``i % cases`` --
at a random point of its middle half, across it from wall to wall: across the
corridor, the door or the gap between trees that the way takes there. They are
drawn from their own random stream, so ``movers`` never changes the static
world or the cases.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from apf_mujoco.planning.world import WorldView

__all__ = ["MAX_MOVERS", "MOVER_RADIUS", "MOVER_REACH", "MOVER_SPEED", "movers"]

#: ``movers``: radius (m) and speed (m/s) of the moving cylinders ...
MOVER_RADIUS = 0.25
MOVER_SPEED = 0.4
#: ... the longest stretch (m) either side of the way each patrols, and the most of them.
MOVER_REACH = 3.0
MAX_MOVERS = 20


def movers(
    rng: np.random.Generator,
    world: WorldView,
    cases: Sequence[tuple[np.ndarray, np.ndarray]],
    n: int,
) -> list[dict[str, Any]]:
    """``n`` moving cylinders across the cases' shortest ways (module doc), as
    scenario-file entries (fewer where a way has no place to cross)."""
    if n == 0:
        return []
    from apf_mujoco.planning.geodesic import geodesic_way
    from apf_mujoco.planning.scenario import Params, Tuning

    out: list[dict[str, Any]] = []
    R, r = MOVER_RADIUS, world.robot_radius
    for i in range(n):
        s, g = cases[i % len(cases)]
        way = geodesic_way(world, s, g, Params(), Tuning())
        if way is None:
            continue
        crossing = _crossing(rng, way, s, g, 2.0 * (R + r) + 0.5)
        if crossing is None:
            continue
        p, tangent = crossing
        a, b = _patrol_ends(world, p, np.array([-tangent[1], tangent[0]]), R - r + 0.05)
        if float(np.hypot(*(a - b))) < 0.1:
            continue
        keep = 2.0 * (R + r) + 0.3  # never across a start or a goal
        if any(_segment_distance(np.asarray(x), a, b) < keep for c in cases for x in c):
            continue
        out.append(
            {
                "type": "cylinder",
                "radius": R,
                "path": [[float(a[0]), float(a[1])], [float(b[0]), float(b[1])]],
                "speed": MOVER_SPEED,
                "loop": True,
            }
        )
    return out


def _crossing(
    rng: np.random.Generator, way: np.ndarray, s: np.ndarray, g: np.ndarray, away: float
) -> tuple[np.ndarray, np.ndarray] | None:
    """A point of the middle half of ``way`` farther than ``away`` from start and goal,
    and the way's direction there (20 draws at most), or None."""
    seg = np.hypot(*np.diff(way, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    for _ in range(20):
        at = float(rng.uniform(0.25, 0.75)) * cum[-1]
        k = min(int(np.searchsorted(cum, at, side="right")) - 1, len(seg) - 1)
        tangent = (way[k + 1] - way[k]) / max(seg[k], 1e-12)
        p = way[k] + tangent * (at - cum[k])
        if min(np.hypot(*(p - s)), np.hypot(*(p - g))) > away:
            return p, tangent
    return None


def _patrol_ends(
    world: WorldView, p: np.ndarray, normal: np.ndarray, clearance: float
) -> tuple[np.ndarray, np.ndarray]:
    """The two ends of the patrol through ``p`` along ``normal``: out either way in
    0.05 m steps, at most :data:`MOVER_REACH`, while the clearance 0.05 m further
    exceeds ``clearance`` (the cylinder keeps 0.05 m off every wall)."""
    ends = []
    for sign in (1.0, -1.0):
        d = 0.0
        while d < MOVER_REACH and world.clearance(p + sign * (d + 0.05) * normal) > clearance:
            d += 0.05
        ends.append(p + sign * d * normal)
    return ends[0], ends[1]


def _segment_distance(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Distance from ``x`` to the segment ``a``-``b``."""
    ab = b - a
    t = float(np.clip(np.dot(x - a, ab) / max(float(np.dot(ab, ab)), 1e-18), 0.0, 1.0))
    return float(np.hypot(*(a + t * ab - x)))
