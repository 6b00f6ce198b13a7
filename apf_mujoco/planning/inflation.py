"""The footprint's inflation margin: a preferred clearance above ``D0`` (ours).

Nav2 inflates a costmap's obstacles by an ``inflation_radius`` so that plans
keep off walls where they can. :attr:`~apf_mujoco.planning.scenario.Tuning.inflation`
is that margin here: with rules ``"ours"`` the planners prefer a C-space
clearance (between the robot's disc and every obstacle) of
:func:`preferred_clearance`, ``P = max(D0, inflation)``, where the paper keeps
``D0`` (Table 1; RS, Section 3.4). It is a preference, never a constraint: a
passage narrower than ``2 P`` is still passed, in its middle. Three places
shape the path with it:

* the geodesic (:mod:`apf_mujoco.planning.geodesic_way`) prices clearance below
  ``P`` instead of ``D0``, so the escapes run along walls at ``P``;
* RS (:func:`inflated_regression_search`) accepts a chord when it keeps ``P``
  -- or, where the APF points it replaces had less, what they had (at least
  ``D0``, as the paper's RS);
* :func:`smooth_clearance` then puts vertices every 0.1 m where a segment
  falls short of the clearance it could keep, pushes them up the clearance's
  gradient towards ``P`` (stopping on the ridge between two walls: the middle
  of a gap), each only as far as no segment beside it loses clearance, and
  pulls the result taut again without losing any.

With ``inflation <= D0`` (0 is the default), or rules ``"paper"``, none of this
runs: the plans are exactly those without the field.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from apf_mujoco.planning.regression_search import tolerant_regression_indices
from apf_mujoco.planning.scenario import Params, Tuning
from apf_mujoco.planning.world import WorldView

__all__ = [
    "inflated_regression_search",
    "inflating",
    "preferred_clearance",
    "smooth_clearance",
]


def preferred_clearance(params: Params, tuning: Tuning) -> float:
    """The clearance the paths of rules ``"ours"`` prefer: ``max(D0, tuning.inflation)``;
    ``D0`` with rules ``"paper"`` (the paper's method knows no inflation)."""
    if tuning.rules == "paper":
        return params.D0
    return max(params.D0, tuning.inflation)


def inflating(params: Params, tuning: Tuning) -> bool:
    """Whether the inflation margin shapes the paths: rules ``"ours"`` and
    ``tuning.inflation > D0``."""
    return preferred_clearance(params, tuning) > params.D0


def inflated_regression_search(
    points: np.ndarray, world: WorldView, D0: float, P: float, keep: float
) -> np.ndarray:
    """RS (Section 3.4) whose chords keep ``keep`` of ``P``, or of the least
    clearance of the APF points a chord replaces where that is below ``P`` --
    but never less than ``keep * D0``, the test of the rules ``"ours"`` without
    inflation (:func:`~apf_mujoco.planning.planners.rs_clearance`); the chord to
    the very next point is always kept, as in the paper's RS. With ``P == D0``
    the anchors are exactly those of that test."""
    p = np.ascontiguousarray(points, dtype=np.float64)
    if len(p) < 2:
        return p.copy()
    clr = np.maximum(world.clearances(p), D0)
    return p[tolerant_regression_indices(p, clr, float(P), float(keep), world.kernel)]


#: :func:`smooth_clearance`: rounds of pushes, and the most vertices a path may
#: gain per vertex it had (plus a few, plus one per :data:`_SPACING` of its length).
_ROUNDS = 12
_MAX_GROWTH = 4
#: :func:`_push`: gradient steps per point, the longest step (m), the
#: finite-difference step (m) and the shortest move (m) tried.
_PUSH_STEPS = 12
_MAX_STEP = 0.1
_GRAD_EPS = 1e-4
_MIN_MOVE = 1e-3
#: Clearances are compared within this (m).
_EPS = 1e-6


def _push(world: WorldView, q: np.ndarray, c: float, P: float) -> list[tuple[np.ndarray, float]]:
    """The points of ``q`` (clearance ``c`` there) moved up the gradient of the
    clearance towards ``P``, step by step, each with its clearance (nearest
    first; empty if none is clearer): steps of at most ``min(P - c,
    _MAX_STEP)`` (the clearance grows at most as fast as the point moves),
    halved until the clearance grows; on a ridge -- the middle between two
    walls -- the steps shrink about it."""
    p = q.copy()
    e = _GRAD_EPS
    probe = np.array([[e, 0.0], [-e, 0.0], [0.0, e], [0.0, -e]])
    out: list[tuple[np.ndarray, float]] = []
    for _ in range(_PUSH_STEPS):
        if c >= P:
            break
        v = world.clearances(p + probe)
        g = np.array([v[0] - v[1], v[2] - v[3]])
        n = math.hypot(g[0], g[1])
        if not n > 0.0:
            break
        u = g / n
        t = min(P - c, _MAX_STEP)
        while t >= _MIN_MOVE:
            r = p + t * u
            cr = world.clearance(r)
            if cr > c + _EPS:
                p, c = r, cr
                out.append((p, c))
                break
            t *= 0.5
        else:
            break
    return out


def _best_move(
    world: WorldView,
    moves: list[tuple[np.ndarray, float]],
    a: np.ndarray,
    b: np.ndarray,
    need: tuple[float, float],
    P: float,
) -> tuple[np.ndarray, float, float, float] | None:
    """The farthest of ``moves`` (:func:`_push`) whose segments from ``a`` and
    to ``b`` keep ``need`` (capped at ``P``), with its clearance and theirs."""
    for q, cq in reversed(moves):
        s1 = min(P, world.segment_clearance(a, q))
        if s1 < need[0] - _EPS or s1 <= 0.0:
            continue
        s2 = min(P, world.segment_clearance(q, b))
        if s2 >= need[1] - _EPS and s2 > 0.0:
            return q, cq, s1, s2
    return None


def _capped_segments(world: WorldView, pts: list[np.ndarray], P: float) -> list[float]:
    return [min(P, world.segment_clearance(a, b)) for a, b in itertools.pairwise(pts)]


def _push_vertices(world: WorldView, pts: list[np.ndarray], P: float) -> bool:
    """Push each interior vertex below ``P`` (:func:`_push`) as far as neither
    segment beside it loses (capped) clearance; whether any moved."""
    moved = False
    seg = _capped_segments(world, pts, P)
    for k in range(1, len(pts) - 1):
        c = world.clearance(pts[k])
        if c >= P - _EPS:
            continue
        best = _best_move(
            world, _push(world, pts[k], c, P), pts[k - 1], pts[k + 1], (seg[k - 1], seg[k]), P
        )
        if best is not None:
            moved |= best[1] > c + _MIN_MOVE
            pts[k], _, seg[k - 1], seg[k] = best
    return moved


def _worst_point(
    world: WorldView, a: np.ndarray, b: np.ndarray, P: float
) -> tuple[np.ndarray, float, float]:
    """The point of the segment ``ab`` (sampled every 2 cm at most) that falls
    most short of the clearance it could have: ``P``, or less near an end of
    little clearance (the clearance grows at most as fast as a point moves);
    that point, its clearance and the shortfall."""
    L = math.hypot(*(b - a))
    n = max(2, min(2000, math.ceil(L / 0.02)))
    t = np.linspace(0.0, 1.0, n + 1)[1:-1]
    s = a + (b - a) * t[:, None]
    c = world.clearances(s)
    ca, cb = world.clearance(a), world.clearance(b)
    could = np.minimum(P, np.minimum(ca + t * L, cb + (1.0 - t) * L))
    k = int(np.argmax(could - c))
    return s[k], float(c[k]), float(could[k] - c[k])


#: :func:`_densify`: a segment gets vertices where it falls this much (m)
#: short of the clearance it could have, this far apart (m).
_SHORTFALL = 0.005
_SPACING = 0.1


def _densify(world: WorldView, pts: list[np.ndarray], P: float, cap: int) -> bool:
    """Put vertices :data:`_SPACING` apart on the stretch of each segment that
    falls short of ``P`` (:func:`_worst_point`), for :func:`_push_vertices` to
    push (the path itself does not change); whether any was put (at most
    ``cap`` vertices in all)."""
    out = [pts[0]]
    added = 0
    for a, b in itertools.pairwise(pts):
        L = math.hypot(*(b - a))
        if len(pts) + added < cap and L > 1.5 * _SPACING:
            n = max(2, min(2000, math.ceil(L / 0.02)))
            t = np.linspace(0.0, 1.0, n + 1)[1:-1]
            c = world.clearances(a + (b - a) * t[:, None])
            ca, cb = world.clearance(a), world.clearance(b)
            could = np.minimum(P, np.minimum(ca + t * L, cb + (1.0 - t) * L))
            bad = np.flatnonzero(could - c > _SHORTFALL)
            if len(bad):
                lo = max(0.0, t[bad[0]] - _SPACING / L)
                hi = min(1.0, t[bad[-1]] + _SPACING / L)
                k = max(1, min(cap - len(pts) - added, math.ceil((hi - lo) * L / _SPACING)))
                for u in np.linspace(lo, hi, k + 1):
                    if 1e-9 < u < 1.0 - 1e-9:
                        out.append(a + (b - a) * u)
                        added += 1
        out.append(b)
    pts[:] = out
    return added > 0


def smooth_clearance(path: np.ndarray, world: WorldView, P: float) -> np.ndarray:
    """``path`` (start and goal kept) with vertices put where a segment falls
    short of clearance ``P`` and all pushed towards it (see the module's
    docstring), then pulled taut by greedy chords that keep the least (capped)
    clearance of the segments they replace: no segment of the result is less
    clear than the stretch of the input path it stands for, so a path free
    of collisions stays so, and a gap narrower than ``2 P`` is passed near its
    middle."""
    p = np.ascontiguousarray(path, dtype=np.float64)
    if len(p) < 2:
        return p.copy()
    pts = [q.copy() for q in p]
    cap = (
        _MAX_GROWTH * len(pts)
        + 16
        + math.ceil(float(np.hypot(*np.diff(p, axis=0).T).sum()) / _SPACING)
    )
    for _ in range(_ROUNDS):
        dense = _densify(world, pts, P, cap)
        if not (_push_vertices(world, pts, P) or dense):
            break
    return _pull(world, np.array(pts), P)


def _pull(world: WorldView, pts: np.ndarray, P: float) -> np.ndarray:
    """``pts`` pulled taut by greedy chords (as RS, Section 3.4) that lose
    nothing: a chord replaces a stretch only when it is as clear (capped at
    ``P``) as the stretch's least clear segment and falls at most
    :data:`_SHORTFALL` short of the clearance it could have
    (:func:`_worst_point`): where a gap is narrower than ``2 P`` the pushed
    vertices through its middle stay."""
    n = len(pts)
    clr = world.path_clearances(pts, cap=P)
    idx = [0]
    a = 0
    while a < n - 1:
        j = a + 1
        low = clr[a]
        while j + 1 < n:
            low2 = min(low, clr[j])
            if min(P, world.segment_clearance(pts[a], pts[j + 1])) < low2 - _EPS:
                break
            if _worst_point(world, pts[a], pts[j + 1], P)[2] > _SHORTFALL + _EPS:
                break
            low = low2
            j += 1
        idx.append(j)
        a = j
    return pts[idx]
