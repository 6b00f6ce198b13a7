"""Force fields of the traditional and the improved APF (paper Sections 3.1-3.2).

One function per equation, compiled with numba so that the APF stepping loop
(:mod:`apf_mujoco.planning.apf`) can call them without Python overhead; they are plain
callables from Python too. Positions are C-space robot-centre positions,
``rho`` is the C-space clearance to an obstacle (:mod:`apf_mujoco.planning.geometry`).

Tangent direction (Figs. 5-6)
-----------------------------
Near a polygon vertex or a circle the repulsive force is turned to the tangent
of the obstacle, on the side that the attraction points to: ``t = perp(n)``
with ``t . F_att > 0``. That side is the one where going round the obstacle
brings the robot closer to the goal, and for a convex feature (vertex, circle)
a tangential step never lowers the clearance, so the robot slides round the
obstacle instead of being pushed back into the local minimum in front of it.
When the goal is (nearly) dead behind the obstacle (the attraction within 15
degrees of the inward normal) both sides are about equally good; we turn left
(counter-clockwise), so the choice is deterministic and does not flip between
successive replans from slightly different positions; and an obstacle keeps the
side chosen for it as long as the robot stays within ``rho0`` of it (hysteresis
against chattering between the two sides). Sensed points count as a circle only
at an end of what was seen of their obstacle; inside a seen outline they are a
face (see :mod:`apf_mujoco.planning.geometry`).
"""

from __future__ import annotations

import math

from numba import njit

from apf_mujoco.planning.geometry import FACE
from apf_mujoco.planning.mechanisms import (
    REPULSION_VANISHING,
    SATURATED_ATTRACTION,
    TANGENTIAL_REPULSION,
)

#: sin(15 deg): attraction within 15 degrees of dead-ahead counts as a tie (turn left).
TANGENT_DEAD_BAND = 0.2588

#: Clearance below which repulsion is evaluated as if at this clearance (avoids inf).
RHO_MIN = 1e-6


@njit(cache=True)
def attractive_force(qx, qy, gx, gy, k):
    """Traditional attraction, eq. (4): ``F_att = -k (q - q_g)`` (from ``U = k rho_g^2 / 2``)."""
    return -k * (qx - gx), -k * (qy - gy)


@njit(cache=True)
def improved_attractive_force(qx, qy, gx, gy, k, d):
    """Improved attraction, eqs. (15)-(16): quadratic within ``d`` of the goal, conic beyond.

    ``F = -k (q - q_g)`` for ``rho_g <= d``; ``F = -k d (q - q_g) / rho_g`` beyond,
    so the magnitude saturates at ``k d`` far from the goal and cannot swamp
    the repulsion there.
    """
    dx = qx - gx
    dy = qy - gy
    rho_g = math.sqrt(dx * dx + dy * dy)
    if rho_g <= d:
        return -k * dx, -k * dy
    s = -k * d / rho_g
    return s * dx, s * dy


@njit(cache=True)
def repulsive_magnitude(rho, eta, rho0):
    """Traditional repulsion magnitude, eqs. (7)-(8) (Khatib).

    ``|F_rep| = eta (1/rho - 1/rho0) / rho^2`` for ``rho <= rho0``, else 0;
    the force points from the obstacle's closest point towards the robot.
    """
    if rho >= rho0:
        return 0.0
    rho = max(rho, RHO_MIN)
    return eta * (1.0 / rho - 1.0 / rho0) / (rho * rho)


@njit(cache=True)
def repulsion_vanishes(goal_clearance, rho_g, d_ob, d_gr):
    """Repulsion-vanishing rule, eqs. (19)-(20).

    An obstacle whose C-space clearance from the goal is within ``d_ob`` stops
    repelling once the robot is within ``d_gr`` of the goal, so a goal next to
    an obstacle becomes reachable (the "non-reachable target" problem).
    """
    return goal_clearance <= d_ob and rho_g <= d_gr


@njit(cache=True)
def tangential_direction(nx, ny, ax, ay, side):
    """Unit tangent for the turned repulsion (Figs. 5-6) and the side taken.

    ``(nx, ny)`` is the repulsion direction (away from the obstacle),
    ``(ax, ay)`` the attraction. ``side`` is the side kept from earlier steps
    (+1 left/counter-clockwise, -1 right, 0 none yet). Returns ``(tx, ty, side)``.
    """
    if side == 0:
        dot = -ny * ax + nx * ay  # component of F_att along the left tangent
        norm = math.sqrt(ax * ax + ay * ay)
        # near dead-ahead both sides are as good: left, unless the goal is clearly
        # to the right (a dead band keeps the choice stable when replanning)
        side = -1 if dot < -TANGENT_DEAD_BAND * norm else 1
    return -ny * side, nx * side, side


@njit(cache=True)
def _repulsion(
    rho, nx, ny, kind, goal_clearance, side, ax, ay, rho_g, eta, rho0, d_ob, d_gr, field
):
    """One obstacle's term of the net force: ``(acts, fx, fy, side)``.

    ``acts`` is False when the obstacle adds nothing (beyond ``rho0``, or its
    repulsion vanished, eqs. (19)-(20)); ``side`` is its tangent side memory
    afterwards (0 beyond ``rho0``).
    """
    if rho >= rho0:
        return False, 0.0, 0.0, 0
    if field & REPULSION_VANISHING and repulsion_vanishes(goal_clearance, rho_g, d_ob, d_gr):
        return False, 0.0, 0.0, side
    m = repulsive_magnitude(rho, eta, rho0)
    if field & TANGENTIAL_REPULSION and kind != FACE and nx * ax + ny * ay < 0.0:
        # attraction presses the robot onto a vertex or a circle: turn the
        # repulsion to the tangent instead of pushing straight back (Figs. 5-6)
        tx, ty, side = tangential_direction(nx, ny, ax, ay, side)
        return True, m * tx, m * ty, side
    return True, m * nx, m * ny, side


@njit(cache=True)
def _attraction(qx, qy, gx, gy, k, d, field):
    if field & SATURATED_ATTRACTION:
        return improved_attractive_force(qx, qy, gx, gy, k, d)
    return attractive_force(qx, qy, gx, gy, k)


@njit(cache=True)
def net_force(
    qx,
    qy,
    gx,
    gy,
    features,
    goal_clearances,
    sides,
    k,
    d,
    eta,
    rho0,
    d_ob,
    d_gr,
    field,
):
    """Total force at ``q``: attraction plus the repulsion of every obstacle.

    ``features`` is the per-obstacle ``[rho, nx, ny, kind]`` table of
    :func:`apf_mujoco.planning.geometry.obstacle_features`; ``goal_clearances`` the
    goal's clearance per obstacle; ``sides`` the tangent side memory (updated in
    place). ``field`` is the mask of :func:`apf_mujoco.planning.mechanisms.field_mask`:
    0 gives the traditional APF (eqs. (4), (8), (12)); ``IMPROVED_FIELD`` the
    improved one (eqs. (16), (20) and Figs. 5-6); other masks leave remedies out.

    The plain loop over every obstacle, kept apart from :func:`net_force_rows`
    (which the APF step uses) as its reference: the tests check the indexed
    sum against this one to the bit.
    """
    fx, fy = _attraction(qx, qy, gx, gy, k, d, field)
    ax = fx
    ay = fy
    rho_g = math.sqrt((qx - gx) ** 2 + (qy - gy) ** 2)
    for i in range(features.shape[0]):
        acts, rx, ry, sides[i] = _repulsion(
            features[i, 0],
            features[i, 1],
            features[i, 2],
            features[i, 3],
            goal_clearances[i],
            sides[i],
            ax,
            ay,
            rho_g,
            eta,
            rho0,
            d_ob,
            d_gr,
            field,
        )
        if acts:
            fx += rx
            fy += ry
    return fx, fy


@njit(cache=True)
def net_force_rows(
    qx,
    qy,
    gx,
    gy,
    idx,
    features,
    m,
    goal_clearances,
    sides,
    k,
    d,
    eta,
    rho0,
    d_ob,
    d_gr,
    field,
):
    """:func:`net_force` from the rows of the obstacles near ``q`` only.

    ``features[:m]`` are the rows of :func:`~apf_mujoco.planning.geometry.near_features`
    for the obstacles ``idx[:m]`` (ascending; ``goal_clearances`` and ``sides``
    are indexed by obstacle). The result is :func:`net_force`'s to the bit when
    every obstacle left out is beyond ``rho0`` (it adds nothing there; its side
    memory must be cleared by the caller, as :func:`net_force` clears it): the
    same terms are added in the same order.
    """
    fx, fy = _attraction(qx, qy, gx, gy, k, d, field)
    ax = fx
    ay = fy
    rho_g = math.sqrt((qx - gx) ** 2 + (qy - gy) ** 2)
    for r in range(m):
        i = idx[r]
        acts, rx, ry, sides[i] = _repulsion(
            features[r, 0],
            features[r, 1],
            features[r, 2],
            features[r, 3],
            goal_clearances[i],
            sides[i],
            ax,
            ay,
            rho_g,
            eta,
            rho0,
            d_ob,
            d_gr,
            field,
        )
        if acts:
            fx += rx
            fy += ry
    return fx, fy
