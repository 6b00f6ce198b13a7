"""Moving obstacles seen by the rangefinders: which hits move, and where they go next
(Sections 4.4-4.5: moving obstacles in partially known and unknown worlds).

The paper's replanning treats every hit as where an obstacle *is*; a cylinder
crossing a corridor or a door then walks into a robot that waits in its way,
or closes the gap the robot was heading for. :class:`MovingObstacles` (rules
``"ours"``) tells the moving hits from the static ones and predicts them:

* **which hits move**: in a partial world, the hits the static map does not
  explain (moving obstacles are seen only this way, SCENARIO.md); in an
  unknown world, the hits where a ray of a recent scan passed head-on
  (something is now where there was free space; a ray that grazes a wall
  passes close to the wall's points before its hit, and does not count);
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

    def __init__(self, size: tuple[float, float]) -> None:
        self.size = size
        #: The last :data:`HISTORY` scans' rays: (origin, directions, reach).
        self._history: deque[tuple[np.ndarray, np.ndarray, np.ndarray]] = deque(maxlen=HISTORY)
        self.tracks: list[Track] = []

    def moving_hits(self, scan: Scan, t: float) -> np.ndarray:
        """Unknown worlds: a mask over the scan's hits of those that move -- each
        lies where a ray of one of the last :data:`HISTORY` scans (at least
        :data:`LAG` scans ago) passed head-on (within :data:`PASS_LATERAL` of it,
        and on for :data:`PASS_BEYOND` beyond it, not grazing the wall through
        it); then this scan's rays join the history."""
        hit = np.flatnonzero(scan.hit)
        moving = np.zeros(len(hit), dtype=bool)
        old = list(self._history)[: max(0, len(self._history) - LAG + 1)]
        # only hits within WATCH of the robot: what may run into it soon
        near = np.flatnonzero(scan.distances[hit] <= WATCH)
        if len(near) and old:
            origins = np.array([o for o, _, _ in old])
            dirs = np.array([u for _, u, _ in old])
            reach = np.array([r for _, _, r in old])
            moving[near] = _passed_head_on(
                scan.points[hit[near]], _tangents(scan, hit[near]), origins, dirs, reach,
                PASS_LATERAL, PASS_BEYOND, SIN_GRAZING,
            )  # fmt: skip
        if moving.any():  # the ends of a run are silhouettes, grazed by the rays beside them
            ids = segment_runs(scan)
            n = len(ids)
            inner = (ids[(hit - 1) % n] == ids[hit]) & (ids[(hit + 1) % n] == ids[hit])
            moving &= inner
        reach = np.where(scan.hit, scan.distances, scan.max_range)
        self._history.append((scan.origin.copy(), scan.directions.copy(), reach))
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
