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
    "between_rays_factor",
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


#: :func:`limit_approach` with ``max_speed``: the speed disc as a polygon of this
#: many sides (inscribed: every velocity it admits is at most ``max_speed``).
SPEED_POLYGON_SIDES = 16


def limit_approach(
    v: np.ndarray, normals: np.ndarray, limits: np.ndarray, max_speed: float | None = None
) -> np.ndarray:
    """The velocity closest to ``v`` whose speed towards each obstacle ``i`` is at most
    ``limits[i]``: ``-normals[i] . v <= limits[i]`` (``normals`` are unit vectors away
    from the obstacles).

    An exact 2-D quadratic program: the optimum is ``v`` itself, its projection onto
    one constraint line, or a corner of two. With ``limits >= 0`` (static obstacles)
    ``0`` is always feasible and the result is never longer than ``v`` (projection
    onto a convex set that holds 0). A negative limit (an obstacle coming closer:
    the robot must move *away*, :func:`moving_clearances`) can ask for more than the
    drive can do: with ``max_speed`` the result also keeps within it (the speed disc
    as an inscribed polygon of :data:`SPEED_POLYGON_SIDES` sides), so that the
    drive's own limits never bend the command into an obstacle. Where no velocity
    obeys everything -- squeezed between a wall and a moving obstacle -- the
    negative limits are taken as 0 (stand, rather than drive into the wall).
    """
    v = np.asarray(v, dtype=float)
    normals = np.asarray(normals, dtype=float).reshape(-1, 2)
    limits = np.asarray(limits, dtype=float).reshape(-1)
    if max_speed is not None and len(limits) and limits.min() < 0.0:
        a = 2.0 * np.pi * np.arange(SPEED_POLYGON_SIDES) / SPEED_POLYGON_SIDES
        side = max_speed * math.cos(math.pi / SPEED_POLYGON_SIDES)
        normals = np.vstack([normals, -np.c_[np.cos(a), np.sin(a)]])
        limits = np.concatenate([limits, np.full(SPEED_POLYGON_SIDES, side)])
    best = _nearest_admissible(v, normals, -limits)
    if best is None:  # infeasible (only with a negative limit): 0 is feasible
        best = _nearest_admissible(v, normals, -np.maximum(limits, 0.0))
    return np.zeros(2) if best is None else best


def _nearest_admissible(v: np.ndarray, normals: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    """The ``x`` nearest ``v`` with ``normals @ x >= b``; ``None`` if there is none.

    The candidates -- ``v``, ``0`` (when feasible), ``v`` projected onto each
    violated constraint line and every corner of two lines -- are made and checked
    at once (vectorised: a sensed filter has tens of constraints)."""
    slack = normals @ v - b
    if len(b) == 0 or slack.min() >= 0.0:
        return v
    viol = np.flatnonzero(slack < 0.0)
    parts = [np.zeros((1 if b.max() <= 0.0 else 0, 2))]
    parts.append(v[None, :] - slack[viol, None] * normals[viol])
    i, j = np.triu_indices(len(b), 1)
    if len(i):  # corners: normals[i] . x = b[i] and normals[j] . x = b[j] (Cramer's rule)
        a1, a2 = normals[i], normals[j]
        det = a1[:, 0] * a2[:, 1] - a1[:, 1] * a2[:, 0]
        ok = np.abs(det) > 1e-9
        if ok.any():
            b1, b2, a1, a2, det = b[i][ok], b[j][ok], a1[ok], a2[ok], det[ok]
            x = (b1 * a2[:, 1] - b2 * a1[:, 1]) / det
            y = (a1[:, 0] * b2 - a2[:, 0] * b1) / det
            parts.append(np.c_[x, y])
    cands = np.vstack(parts)
    feasible = np.all(cands @ normals.T - b >= -1e-12, axis=1)
    if not feasible.any():
        return None
    cands = cands[feasible]
    d = ((cands - v) ** 2).sum(axis=1)
    return cands[int(np.argmin(d))].copy()


#: Sensed clearance filter: points within this gap (m) of the robot disc count ...
SENSED_FILTER_REACH = 0.3
#: ... the nearest one per sector of this many round the robot.
SENSED_FILTER_SECTORS = 16


def between_rays_factor(ray_spacing: float) -> float:
    """How much nearer than the hits beside it an unseen corner can be: a convex
    corner of 90 degrees or more whose tip lies between two rays ``ray_spacing``
    (radians) apart is at least this fraction of the distance of the nearer of the
    two hits on its faces (``cos(s/2) - sin(s/2)``: the worst case is the tip on the
    bisector, each face at 45 degrees to it; 0.955 for 72 rays). 1 for 0."""
    half = 0.5 * float(ray_spacing)
    return math.cos(half) - math.sin(half)


def sensed_clearances(
    position: np.ndarray, points: np.ndarray, radius: float, ray_spacing: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """``(gaps, normals)`` of the clearance filter for sensed ``points`` (the
    rangefinder hits, and what the robot remembers of earlier ones): the robot
    disc's gap to the nearest point in each of :data:`SENSED_FILTER_SECTORS`
    sectors round it, within :data:`SENSED_FILTER_REACH`, and the unit normals
    from those points to the robot. A wall corner between two rays is then still
    held off by the hits on either side of it; with ``ray_spacing`` (the rays'
    angle apart, radians) each point's distance is first cut by
    :func:`between_rays_factor`, so the gap kept holds for the corner's tip too."""
    p = np.asarray(position, dtype=float).reshape(2)
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    rel = p - pts
    d = np.hypot(rel[:, 0], rel[:, 1])
    factor = between_rays_factor(ray_spacing)
    near = (d * factor - radius <= SENSED_FILTER_REACH) & (d > 1e-9)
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
    return d[keep] * factor - radius, rel[keep] / d[keep, None]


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
