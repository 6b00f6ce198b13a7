"""Moving obstacles seen by the rangefinders: which hits move, and where they go next
(Sections 4.4-4.5: moving obstacles in partially known and unknown worlds).

The paper's replanning treats every hit as where an obstacle *is*; a cylinder
crossing a corridor or a door then walks into a robot that waits in its way,
or closes the gap the robot was heading for. :class:`MovingObstacles` (rules
``"ours"``) tells the moving hits from the static ones and predicts them:

* **which hits move**: in a partial world, the hits the static map does not
  explain (moving obstacles are seen only this way, SCENARIO.md); in an
  unknown world, the hits where something is now that a recent scan saw as
  free space: a ray of it passed head-on (a ray that grazes a wall passes
  close to the wall's points before its hit, and does not count), or the
  hit lies well inside the wedge between two of its rays, nearer than what
  the two reached by more than a corner hidden between them could be
  (:func:`_in_seen_wedge`; a box coming straight at a robot that drives
  towards it is seen this way, its rays never passing near its new hits);
* **tracks**: the moving hits, grouped (:data:`LINK` m) into obstacles, are
  matched to the tracks of the previous steps by their centroids; a track's
  velocity is the least-squares slope of its centroid over the last
  :data:`VELOCITY_WINDOW_S` seconds;
* **prediction**: each moving obstacle's hits, shifted along its velocity over
  the next :data:`HORIZON_S` seconds -- the region it sweeps -- and as far as
  it could go in any direction in :data:`TURN_S` (a patrol turns back) are
  added to the planner's view, so the way on the map seen so far goes round where it will
  be, and where that region closes the only way the robot waits
  (:meth:`near`) or steps out of it (:func:`evasion`);
* **giving way**: the hits seen now with their obstacle's velocity
  (:meth:`seen_now`) go with the plan to the velocity commands, whose clearance
  filter holds the robot's approach *relative* to each (``moving_clearance``,
  :func:`apf_mujoco.sim.controller.moving_clearances`): a robot in a mover's
  way moves aside instead of waiting to be hit.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from apf_mujoco.planning.perception import GRAZING_DEG, Scan, _grid_components, segment_runs
from apf_mujoco.planning.world import WorldView

__all__ = ["MovingObstacles", "Track", "evasion"]

#: Unknown worlds: a hit moves when a ray of one of the last HISTORY scans, at
#: least LAG scans ago, passed within PASS_LATERAL (m) of it and went on for
#: PASS_BEYOND (m), at more than GRAZING_DEG to the wall through the hit.
#: HISTORY spans 0.6 s at 20 Hz: an obstacle coming straight at the robot at
#: 0.4 m/s has come 0.24 m (> PASS_BEYOND) nearer in that time, so it is told
#: from a wall (with 6 scans, 0.12 m: it was taken for a wall the robot waited at).
HISTORY = 12
LAG = 3
PASS_LATERAL = 0.03
PASS_BEYOND = 0.2
SIN_GRAZING = math.sin(math.radians(GRAZING_DEG))
#: ... or when it lies in the wedge between two neighbouring rays of one of the
#: last WEDGE_HISTORY scans (at least LAG ago) that both reached more than
#: WEDGE_BEYOND (m) beyond it, past the nearest a static corner hidden between
#: them could be (the between-rays factor ``cos(s/2) - sin(s/2)`` of their
#: reach, ``s`` the angle between them). 1 s at 20 Hz: a box closing at 0.5 m/s
#: has come 0.5 m nearer, enough for 36 rays at 2 m (factor 0.91).
WEDGE_HISTORY = 20
WEDGE_BEYOND = 0.15
#: Of those scans, every WEDGE_EVERY-th is looked at (what a face comes nearer
#: between two scans is a few cm: the scan between adds little).
WEDGE_EVERY = 2
#: ... and so does a neighbour of it on one face: hits within WEDGE_FACE gaps
#: between rays of each other (a face at up to 60 degrees to the rays), the two
#: in different wedges. A post thinner than a wedge lay hidden in it; a ray
#: passing between two hits of one face went through where the face is now.
WEDGE_FACE = 2.0
#: Only hits this close (m) are checked for motion.
WATCH = 2.0
#: Moving hits closer than this (m) are one obstacle, of at least MIN_HITS hits.
LINK = 0.4
MIN_HITS = 2
#: A track is matched to an obstacle whose centroid is within this (m) of it ...
MATCH = 0.6
#: ... forgotten when not seen for this long (s) ...
FORGET_S = 1.0
#: ... and its velocity the least-squares slope of its centroids over this window (s).
VELOCITY_WINDOW_S = 0.6
#: Prediction: how far ahead (s), in how many samples, and the least speed (m/s) that moves.
HORIZON_S = 1.5
SAMPLES = 7
#: ... and how far (s, at its speed) it might go in any direction (it may turn).
#: 1 s closed a maze corridor round a patrol for good (the robot waited and
#: stepped aside until the time limit); 0.5 s leaves the way behind it open.
TURN_S = 0.5
MIN_SPEED = 0.05
#: The sweep's sample times and the directions it could turn to.
_TAUS = np.linspace(HORIZON_S / SAMPLES, HORIZON_S, SAMPLES)
_TURNS = np.array(
    [[math.cos(a), math.sin(a)] for a in np.linspace(0.0, 2.0 * math.pi, 8, endpoint=False)]
)


@dataclass
class Track:
    """One moving obstacle: its centroid, velocity, hits, and when it was last seen."""

    centroid: np.ndarray
    velocity: np.ndarray
    points: np.ndarray
    seen: float
    #: The centroids of the last :data:`VELOCITY_WINDOW_S` seconds, (t, x, y) each.
    past: deque[tuple[float, float, float]] = field(default_factory=lambda: deque(maxlen=64))

    def observe(self, c: np.ndarray, pts: np.ndarray, t: float) -> None:
        """Seen again at ``t`` with centroid ``c`` and hits ``pts``: the velocity is
        the least-squares slope of the centroids of the last
        :data:`VELOCITY_WINDOW_S` seconds (a difference of two scans' centroids
        is mostly the noise of which rays hit)."""
        self.past.append((t, float(c[0]), float(c[1])))
        while self.past and self.past[0][0] < t - VELOCITY_WINDOW_S - 1e-9:
            self.past.popleft()
        if len(self.past) >= 3:
            a = np.array(self.past)
            n = len(a)  # the means, as ndarray.mean sums them (without its overhead)
            dt = a[:, 0] - np.add.reduce(a[:, 0]) / n
            den = float(dt @ dt)
            if den > 1e-12:
                self.velocity = (dt @ (a[:, 1:] - np.add.reduce(a[:, 1:], axis=0) / n)) / den
        self.centroid, self.points, self.seen = c, pts, t


class MovingObstacles:
    """Moving hits, their tracks and predicted sweep (module doc); one per episode."""

    def __init__(self, size: tuple[float, float], *, wedge: bool = True) -> None:
        self.size = size
        #: Whether the wedge test (:func:`_in_seen_wedge`, mechanism ``moving_wedge``)
        #: tells moving hits too, beside the head-on test.
        self.wedge = wedge
        #: The last :data:`WEDGE_HISTORY` scans' rays, in ring buffers (slot
        #: ``(head - a) % WEDGE_HISTORY`` the scan ``a`` steps ago): origins,
        #: directions, reach, :func:`ring_bearings` (and whether they are in ring order).
        self._history = _ScanHistory()
        self.tracks: list[Track] = []

    def moving_hits(self, scan: Scan, t: float) -> np.ndarray:
        """Unknown worlds: a mask over the scan's hits of those that move -- each
        lies where a ray of one of the last :data:`HISTORY` scans (at least
        :data:`LAG` scans ago) passed head-on (within :data:`PASS_LATERAL` of it,
        and on for :data:`PASS_BEYOND` beyond it, not grazing the wall through
        it), or (``wedge``) it and a neighbour on its face lie in the seen free
        space between the rays of one of the last :data:`WEDGE_HISTORY` scans
        (:func:`_in_seen_wedge`); then this scan's rays join the history."""
        hit = np.flatnonzero(scan.hit)
        moving = np.zeros(len(hit), dtype=bool)
        past = self._history
        past.fit(len(scan.distances))
        # only hits within WATCH of the robot: what may run into it soon
        near = np.flatnonzero(scan.distances[hit] <= WATCH)
        if len(near) and past.count >= LAG:
            h = scan.points[hit[near]]
            k = past.slots(LAG, HISTORY)
            passed = _passed_head_on(
                h, _tangents(scan, hit[near]), past.origins[k], past.directions[k],
                past.reach[k], PASS_LATERAL, PASS_BEYOND, SIN_GRAZING,
            )  # fmt: skip
            if passed.any():  # the ends of a run are silhouettes, grazed by the rays beside them
                ids = segment_runs(scan)
                n = len(ids)
                r = hit[near]
                passed &= (ids[(r - 1) % n] == ids[r]) & (ids[(r + 1) % n] == ids[r])
            moving[near] = passed
            # a silhouette is never inside a wedge: one of its two rays met the obstacle
            k = past.slots(LAG, WEDGE_HISTORY, WEDGE_EVERY)
            k = k[past.ringed[k]]
            if self.wedge and len(k):
                prev, nxt = _outline_neighbours(scan, hit[near])
                moving[near] |= _in_seen_wedge(
                    h, prev, nxt, past.origins[k], past.bearings[k], past.reach[k], WEDGE_BEYOND
                )
        past.add(scan)
        return moving

    def update(self, points: np.ndarray, t: float, min_hits: int = 1) -> np.ndarray:
        """Track the moving hits ``points`` (world frame) seen at ``t`` -- in
        obstacles of at least ``min_hits`` hits -- and return the predicted sweep
        of every moving obstacle, (M, 2)."""
        self.tracks = [k for k in self.tracks if t - k.seen <= FORGET_S]
        if len(points):
            labels = _grid_components(np.ascontiguousarray(points, dtype=np.float64), LINK)
            for lab in range(int(labels.max()) + 1):
                pts = points[labels == lab]
                if len(pts) < min_hits:
                    continue
                c = pts.mean(axis=0)
                best = min(
                    self.tracks,
                    key=lambda k: float(np.hypot(*(k.centroid - c))),
                    default=None,
                )
                if best is not None and float(np.hypot(*(best.centroid - c))) <= MATCH:
                    best.observe(c, pts, t)
                else:
                    k = Track(c, np.zeros(2), pts, t)
                    k.observe(c, pts, t)
                    self.tracks.append(k)
        return self.sweep(t)

    def sweep(self, t: float) -> np.ndarray:
        """Where the moving obstacles seen at ``t`` will be over the next
        :data:`HORIZON_S` seconds: their hits shifted along their velocities."""
        out = []
        for k in self.tracks:
            if k.seen < t - 1e-9:
                continue
            speed = float(np.hypot(*k.velocity))
            if speed < MIN_SPEED:
                continue
            v = k.velocity * min(1.0, 2.0 / speed)  # no faster than 2 m/s
            out.append((k.points[None] + _TAUS[:, None, None] * v).reshape(-1, 2))
            # and wherever it could turn to within TURN_S (a patrol turns back)
            r = min(speed, 2.0) * TURN_S
            out.append((k.points[None] + r * _TURNS[:, None, :]).reshape(-1, 2))
        return np.vstack(out) if out else np.zeros((0, 2))

    def seen_now(self, t: float) -> np.ndarray:
        """The moving obstacles seen at ``t``, for the clearance filter of the
        velocity commands: (K, 5) rows ``x, y, vx, vy, id`` -- each hit with its
        obstacle's velocity and the obstacle's index."""
        rows = [
            np.column_stack(
                [k.points, np.tile(k.velocity, (len(k.points), 1)), np.full(len(k.points), i)]
            )
            for i, k in enumerate(self.tracks)
            if k.seen >= t - 1e-9 and len(k.points)
        ]
        return np.vstack(rows) if rows else np.zeros((0, 5))

    def near(self, q: np.ndarray, t: float, reach: float) -> bool:
        """Whether a moving obstacle seen at ``t`` is within ``reach`` of ``q``."""
        return any(
            k.seen >= t - 1e-9 and float(np.hypot(*(k.points - q).T).min()) <= reach
            for k in self.tracks
        )


def _outline_neighbours(scan: Scan, rays: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each of ``rays`` (hits, in ring order), the index into ``rays`` of the
    ray before and after it (-1: none) when that one hits within
    :data:`WEDGE_FACE` gaps between rays of it: one face (obstacle runs link
    posts far apart, through whose gap a ray may pass)."""
    n = len(scan.distances)
    pts = scan.points
    where = np.full(n, -1, dtype=np.int64)
    where[rays] = np.arange(len(rays))
    reach = WEDGE_FACE * scan.distances[rays] * (2.0 * math.pi / n)
    out = []
    for other in ((rays - 1) % n, (rays + 1) % n):
        idx = where[other]
        gap = np.hypot(*(pts[other] - pts[rays]).T)
        out.append(np.where((idx >= 0) & (gap <= reach), idx, -1))
    return out[0], out[1]


def _tangents(scan: Scan, rays: np.ndarray) -> np.ndarray:
    """Unit direction of the outline at each hit of ``rays``: towards its
    neighbours of the same obstacle run (zero where it has none)."""
    ids = segment_runs(scan)
    n = len(ids)
    pts = scan.points
    a, b = (rays - 1) % n, (rays + 1) % n
    lo = np.where((ids[a] == ids[rays])[:, None], pts[a], pts[rays])
    hi = np.where((ids[b] == ids[rays])[:, None], pts[b], pts[rays])
    d = hi - lo
    norm = np.hypot(d[:, 0], d[:, 1])
    return np.where((norm > 1e-9)[:, None], d / np.maximum(norm, 1e-9)[:, None], 0.0)


@njit(cache=True)
def _passed_head_on(h, tangent, origins, dirs, reach, lateral_max, beyond, sin_graze):
    """Per hit ``h[a]``: whether a ray ``dirs[k, r]`` from ``origins[k]`` reaching
    ``reach[k, r]`` passed within ``lateral_max`` of it and went on ``beyond``,
    not within ``asin(sin_graze)`` of the outline's direction ``tangent[a]``
    (zero: no outline, any direction counts)."""
    m = h.shape[0]
    out = np.zeros(m, dtype=np.bool_)
    for a in range(m):
        tx = tangent[a, 0]
        ty = tangent[a, 1]
        any_dir = tx == 0.0 and ty == 0.0
        for k in range(origins.shape[0]):
            rx = h[a, 0] - origins[k, 0]
            ry = h[a, 1] - origins[k, 1]
            for r in range(dirs.shape[1]):
                ux = dirs[k, r, 0]
                uy = dirs[k, r, 1]
                along = rx * ux + ry * uy
                if along <= 0.0 or along + beyond > reach[k, r]:
                    continue
                if abs(rx * uy - ry * ux) > lateral_max:
                    continue
                if any_dir or abs(ux * ty - uy * tx) >= sin_graze:
                    out[a] = True
                    break
            if out[a]:
                break
    return out


class _ScanHistory:
    """The rays of the last :data:`WEDGE_HISTORY` scans of ``n`` rays, in ring buffers."""

    def __init__(self) -> None:
        self.n = -1
        self.count = 0
        self.head = 0

    def fit(self, n: int) -> None:
        """Make room for scans of ``n`` rays (forgetting scans of another count)."""
        if n == self.n:
            return
        H = WEDGE_HISTORY
        self.n, self.count, self.head = n, 0, 0
        self.origins = np.zeros((H, 2))
        self.directions = np.zeros((H, n, 2))
        self.reach = np.zeros((H, n))
        self.bearings = np.zeros((H, n))
        self.ringed = np.zeros(H, dtype=bool)

    def slots(self, lo: int, hi: int, every: int = 1) -> np.ndarray:
        """The slots of the kept scans ``lo``, ``lo + every``, ... up to ``hi`` steps ago."""
        ages = np.arange(lo, min(hi, self.count) + 1, every)
        return (self.head - ages) % WEDGE_HISTORY

    def add(self, scan: Scan) -> None:
        k = self.head
        self.origins[k] = scan.origin
        self.directions[k] = scan.directions
        self.reach[k] = np.where(scan.hit, scan.distances, scan.max_range)
        b = ring_bearings(scan.directions)
        self.ringed[k] = len(b) == self.n
        if self.ringed[k]:
            self.bearings[k] = b
        self.head = (k + 1) % WEDGE_HISTORY
        self.count = min(self.count + 1, WEDGE_HISTORY)


def ring_bearings(directions: np.ndarray) -> np.ndarray:
    """The first ray's bearing (rad), then each further ray's angle on from it,
    increasing within one turn: the rays in ring order; empty when they are not."""
    a = np.arctan2(directions[:, 1], directions[:, 0])
    rel = np.mod(a - a[0], 2.0 * math.pi)
    if len(rel) < 3 or not (np.diff(rel) > 0.0).all():
        return np.zeros(0)
    return np.concatenate([a[:1], rel[1:]])


@njit(cache=True)
def _in_seen_wedge(h, prev, nxt, origins, bearings, reach, beyond):
    """Per hit ``h[a]``: whether it and a neighbour on its outline (``prev[a]``,
    ``nxt[a]``: indices into ``h``, -1 for none) lie, for one of the scans from
    ``origins[k]`` (rays in ring order, :func:`ring_bearings` ``bearings[k]``),
    each between two neighbouring rays that both reached more than ``beyond``
    past it even after the between-rays factor ``cos(s/2) - sin(s/2)`` (``s``
    their angle: nearer than a static corner hidden between them can be), the
    two in different such wedges (a post thinner than a wedge, hidden in it
    then, is not taken for a mover: a ray passed between the two)."""
    m = h.shape[0]
    K = origins.shape[0]
    n = bearings.shape[1]
    two_pi = 2.0 * math.pi
    wedge = np.full((m, K), -1, dtype=np.int64)
    farthest = np.empty(K)
    for k in range(K):
        farthest[k] = reach[k].max()
    for a in range(m):
        for k in range(K):
            rx = h[a, 0] - origins[k, 0]
            ry = h[a, 1] - origins[k, 1]
            need = math.hypot(rx, ry) + beyond
            if need > farthest[k]:
                continue  # no ray of that scan reached as far
            rel = (math.atan2(ry, rx) - bearings[k, 0]) % two_pi
            lo, hi = 0, n  # the last ray at or before rel (ray 0 at angle 0)
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if bearings[k, mid] <= rel:
                    lo = mid
                else:
                    hi = mid
            j = lo + 1 if lo + 1 < n else 0
            s = (two_pi if j == 0 else bearings[k, j]) - (0.0 if lo == 0 else bearings[k, lo])
            if s >= 0.5 * math.pi:
                continue
            factor = math.cos(0.5 * s) - math.sin(0.5 * s)
            if min(reach[k, lo], reach[k, j]) * factor >= need:
                wedge[a, k] = lo
    out = np.zeros(m, dtype=np.bool_)
    for a in range(m):
        for k in range(K):
            w = wedge[a, k]
            if w < 0:
                continue
            for b in (prev[a], nxt[a]):
                if b >= 0 and wedge[b, k] >= 0 and wedge[b, k] != w:
                    out[a] = True
            if out[a]:
                break
    return out


def evasion(
    view: WorldView, static: WorldView, q: np.ndarray, step: float, kept: np.ndarray | None = None
) -> np.ndarray | None:
    """Out of a moving obstacle's sweep: the move from ``q`` to the point of
    :data:`EVASION_RINGS` x 16 directions (rings of ``step`` multiples) that is
    clearest in ``view`` (the sweep included; at most ``D0``-ish: ties go to the
    nearer), along a segment clear of the static obstacles (``static``: the
    view without the sweep). ``kept``: the point chosen before, kept while it
    is still out of the sweep (no swinging between two). ``None``: nowhere out."""
    if (
        kept is not None
        and view.clearance(kept) >= EVASION_CLEAR
        and static.segment_clearance(q, kept) >= 0.0
    ):
        return np.vstack([q, kept])
    best, best_score = None, -math.inf
    for ring in EVASION_RINGS:
        for a in np.linspace(0.0, 2.0 * math.pi, 16, endpoint=False):
            p = q + ring * step * np.array([math.cos(a), math.sin(a)])
            c = view.clearance(p)
            if c < EVASION_CLEAR or static.segment_clearance(q, p) < 0.0:
                continue
            score = min(c, EVASION_FAR) - 0.05 * ring * step
            if score > best_score:
                best, best_score = p, score
    return None if best is None else np.vstack([q, best])


#: Evasion: the rings (in steps) of points looked at, and the clearance (m) that is out.
EVASION_RINGS = (4, 8, 12)
EVASION_CLEAR = 0.05
#: Evasion prefers points this clear (m) of the sweep and the walls; beyond, the nearer.
EVASION_FAR = 0.3
