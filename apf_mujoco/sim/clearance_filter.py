"""The tracker's clearance filter: velocity commands that cannot be driven into an
obstacle, however thin the plan's clearance.

Given the gaps and outward normals of the obstacles near the robot (the known map,
the rangefinder hits of an unknown world grouped by sector, or the moving obstacles
with their closing speeds), :func:`limit_approach` holds the speed *towards* each to
what can be braked :data:`SAFETY_GAP` short of it (:func:`approach_speed_limit`),
changing the command as little as it can. :class:`~apf_mujoco.sim.controller.PathTracker`
applies it as the last step of every command (see :mod:`apf_mujoco.sim.controller`
for why the filter, and what it was measured to do).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "SAFETY_GAP",
    "approach_speed_limit",
    "limit_approach",
    "moving_clearances",
    "sensed_clearances",
]


#: Gap (m) the clearance filter keeps between the robot disc and every obstacle it
#: is told about: the robot is never steered closer, whatever the path asks for.
SAFETY_GAP = 0.001


def approach_speed_limit(
    clearance: np.ndarray, gap: float, decel: float, delay: float
) -> np.ndarray:
    """Largest speed towards an obstacle at ``clearance`` that can still be stopped
    ``gap`` away from it: ``u`` with ``u * delay + u^2 / (2 decel) = clearance - gap``.

    ``delay`` is the travel before braking takes effect (the control period, half a
    period for braking in steps, and the drive's response time); 0 at ``gap`` or closer.
    """
    room = np.maximum(np.asarray(clearance, dtype=float) - gap, 0.0)
    return decel * (np.sqrt(delay * delay + 2.0 * room / decel) - delay)


def limit_approach(v: np.ndarray, normals: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """The velocity closest to ``v`` whose speed towards each obstacle ``i`` is at most
    ``limits[i]``: ``-normals[i] . v <= limits[i]`` (``normals`` are unit vectors away
    from the obstacles).

    An exact 2-D quadratic program: the optimum is ``v`` itself, its projection onto
    one constraint line, or a corner of two. With ``limits >= 0`` (static obstacles)
    ``0`` is always feasible and the result is never longer than ``v`` (projection
    onto a convex set that holds 0). A negative limit (an obstacle coming closer:
    the robot must move *away*, :func:`moving_clearances`) can make the constraints
    infeasible, squeezed between a wall and a moving obstacle: then the negative
    limits are taken as 0 (stand, rather than drive into the wall).
    """
    v = np.asarray(v, dtype=float)
    limits = np.asarray(limits, dtype=float)
    best = _nearest_admissible(v, normals, -limits)
    if best is None:  # infeasible (only with a negative limit): 0 is feasible
        best = _nearest_admissible(v, normals, -np.maximum(limits, 0.0))
    return np.zeros(2) if best is None else best


def _nearest_admissible(v: np.ndarray, normals: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    """The ``x`` nearest ``v`` with ``normals @ x >= b``; ``None`` if there is none."""
    slack = normals @ v - b
    if len(b) == 0 or slack.min() >= 0.0:
        return v
    cands = [np.zeros(2)] if b.max() <= 0.0 else []
    for i in np.flatnonzero(slack < 0.0):
        cands.append(v - slack[i] * normals[i])
    for i in range(len(b)):
        for j in range(i + 1, len(b)):
            m = np.array([normals[i], normals[j]])
            if abs(np.linalg.det(m)) > 1e-9:
                cands.append(np.linalg.solve(m, np.array([b[i], b[j]])))
    best, best_d = None, math.inf
    for x in cands:
        if np.all(normals @ x - b >= -1e-12):
            d = float((x - v) @ (x - v))
            if d < best_d:
                best, best_d = x, d
    return best


#: Sensed clearance filter: points within this gap (m) of the robot disc count ...
SENSED_FILTER_REACH = 0.3
#: ... the nearest one per sector of this many round the robot.
SENSED_FILTER_SECTORS = 8


def sensed_clearances(
    position: np.ndarray, points: np.ndarray, radius: float
) -> tuple[np.ndarray, np.ndarray]:
    """``(gaps, normals)`` of the clearance filter for sensed ``points`` (the
    rangefinder hits): the robot disc's gap to the nearest point in each of
    :data:`SENSED_FILTER_SECTORS` sectors round it, within
    :data:`SENSED_FILTER_REACH`, and the unit normals from those points to the
    robot. A wall corner between two rays is then still held off by the hits on
    either side of it."""
    p = np.asarray(position, dtype=float).reshape(2)
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    rel = p - pts
    d = np.hypot(rel[:, 0], rel[:, 1])
    near = (d - radius <= SENSED_FILTER_REACH) & (d > 1e-9)
    if not near.any():
        return np.zeros(0), np.zeros((0, 2))
    rel, d = rel[near], d[near]
    sector = (
        np.floor((np.arctan2(-rel[:, 1], -rel[:, 0]) + np.pi) / (2 * np.pi) * SENSED_FILTER_SECTORS)
        .astype(np.int64)
        .clip(0, SENSED_FILTER_SECTORS - 1)
    )
    order = np.lexsort((d, sector))
    first = np.concatenate([[True], sector[order][1:] != sector[order][:-1]])
    keep = order[first]
    return d[keep] - radius, rel[keep] / d[keep, None]


def moving_clearances(
    position: np.ndarray, moving: np.ndarray, radius: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(gaps, normals, closing)`` of the clearance filter for moving obstacles:
    ``moving`` (K, 5) holds hit points ``x, y``, their obstacle's velocity ``vx, vy``
    and its id (:meth:`apf_mujoco.planning.moving_obstacles.MovingObstacles.seen_now`).
    Per obstacle, its hit nearest the robot: the robot disc's gap to it, the unit
    normal from it to the robot, and ``closing``, the obstacle's speed towards the
    robot (``v . normal``; negative when it moves away). The filter then holds the
    *relative* approach speed to what can be braked (in the obstacle's frame the
    obstacle stands), so a robot in the way of one moves aside in time."""
    p = np.asarray(position, dtype=float).reshape(2)
    m = np.asarray(moving, dtype=float).reshape(-1, 5)
    if len(m) == 0:
        return np.zeros(0), np.zeros((0, 2)), np.zeros(0)
    rel = p - m[:, :2]
    d = np.hypot(rel[:, 0], rel[:, 1])
    order = np.lexsort((d, m[:, 4]))
    ids = m[order, 4]
    keep = order[np.concatenate([[True], ids[1:] != ids[:-1]])]
    keep = keep[d[keep] > 1e-9]
    normals = rel[keep] / d[keep, None]
    closing = (m[keep, 2:4] * normals).sum(axis=1)
    return d[keep] - radius, normals, closing
