"""Path tracking for the omnidirectional base: polyline in, velocity commands out.

:class:`PathTracker` is pure numpy (no MuJoCo) and works in the world frame. Every
control step it

1. projects the robot position onto the path (closest point, searched in a window
   from the previous progress on, so a path that doubles back cannot make it jump
   back, and a robot turning at a cusp passes on to the outgoing leg);
2. aims along the path at a *carrot* a lookahead distance ahead of that closest point
   (pure pursuit on the path's own chord, so the heading turns smoothly just before a
   corner), and adds a cross-track correction ``-k_ct * e`` that pulls the robot back
   onto the path;
3. picks the speed from a profile along the path's arc length: at most ``max_speed``;
   at each vertex at most a corner speed (a turn by angle ``theta`` needs a velocity
   change ``2 v sin(theta/2)``; the profile keeps the overshoot of that change, about
   ``v^2 (1 - cos theta) / (2 a)``, below ``corner_tolerance``) and a curvature speed
   ``sqrt(a_lat / kappa)``; braking back from every vertex and from the end of the path
   (where the speed is 0) so that ``v <= sqrt(v_next^2 + 2 a_dec s)``; near the end also
   ``v <= k_stop * distance`` for a smooth stop;
4. limits the command norm to ``max_speed`` and its change to ``max_accel * dt``;
5. given the gaps to the known obstacles (``clearances``), holds the speed *towards*
   each to what can be braked ``SAFETY_GAP`` short of it (the clearance filter,
   :mod:`apf_mujoco.sim.clearance_filter`).

Why the filter: the tracking error (5 to 20 mm at corners, below) is larger than the
clearance of some plans -- the generated world ``seed 3, c3`` passes an obstacle
0.15 mm off and was driven 6 mm off the path, into it. No tracking gain removes that
(a path at clearance 0 leaves no room for any error), so the tracker bounds the error
*towards obstacles* instead of the error itself: a plan that is collision-free in
C-space, however thin, is driven without contact, the robot sliding ``SAFETY_GAP``
(1 mm) off the obstacle where the plan is closer. Far from obstacles (where the
limit exceeds ``max_speed``) it does nothing.

Measured in MuJoCo (``models/omni_base.xml``, kv = 500, 5 kg, 20 Hz control, 500 Hz
physics, max_speed 1 m/s, max_accel 2 m/s^2, default gains): the 14 m L-shaped path of
``tests/test_sim_controller.py`` (one 90 degree corner) is driven within 3.6 mm of the
polyline, in 15.9 s, stopping 4 mm from its end; a 3 m radius arc sampled every 0.12 m
at 0.5 m/s within 0.5 mm; the planned paths of the ten paper-like cases within 0.5 to
17 mm (the largest at sharp RS corners). Speed never exceeds ``max_speed`` (the
first-order velocity drives cannot overshoot a command whose norm is bounded).
With the filter, 240 straight paths *through* the obstacles of random worlds, at
0.5, 1 and 2 m/s, end with the robot stopped in front of them: 0 contacts, least gap
0.98 mm.

:func:`polyline_distance` gives the distance of points to a polyline (used for the
"max deviation from plan" of an episode); :func:`simplify_path` cuts the loops and
cusps of an APF point sequence where the shortcut is at least as clear.
"""

from __future__ import annotations

import math

import numpy as np

from apf_mujoco.sim.clearance_filter import (
    SAFETY_GAP,
    SENSED_FILTER_REACH,
    SENSED_FILTER_SECTORS,
    approach_speed_limit,
    limit_approach,
    moving_clearances,
    sensed_clearances,
)

__all__ = [
    "SAFETY_GAP",
    "SENSED_FILTER_REACH",
    "SENSED_FILTER_SECTORS",
    "PathTracker",
    "approach_speed_limit",
    "limit_approach",
    "moving_clearances",
    "polyline_distance",
    "sensed_clearances",
    "simplify_path",
]


def _clean_path(path: np.ndarray | list[list[float]]) -> np.ndarray:
    """(N, 2) float copy of ``path`` without consecutive duplicate points."""
    pts = np.asarray(path, dtype=float).reshape(-1, 2)
    if pts.shape[0] == 0:
        raise ValueError("path must have at least one point")
    if not np.all(np.isfinite(pts)):
        raise ValueError("path points must be finite")
    keep = np.ones(len(pts), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9
    return pts[keep].copy()


def polyline_distance(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Euclidean distance of each of ``points`` (K, 2) to the polyline (N, 2)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    line = _clean_path(polyline)
    if len(line) == 1:
        return np.linalg.norm(pts - line[0], axis=1)
    a = line[:-1]
    ab = line[1:] - a
    len2 = np.einsum("ij,ij->i", ab, ab)
    out = np.full(len(pts), np.inf)
    # chunk over points to bound memory (K x N)
    chunk = max(1, 2_000_000 // max(len(a), 1))
    for start in range(0, len(pts), chunk):
        p = pts[start : start + chunk, None, :]
        ap = p - a[None, :, :]
        f = np.clip(np.einsum("kij,ij->ki", ap, ab) / len2[None, :], 0.0, 1.0)
        diff = ap - f[..., None] * ab[None, :, :]
        out[start : start + chunk] = np.sqrt(np.min(np.einsum("kij,kij->ki", diff, diff), axis=1))
    return out


#: Gap (m) the speed governor keeps in reserve in front of the robot.
GOVERNOR_MARGIN = 0.03


def free_distance(p: np.ndarray, u: np.ndarray, points: np.ndarray, radius: float) -> float:
    """How far a disc of ``radius`` at ``p`` can move along unit ``u`` before touching a point."""
    rel = np.asarray(points, dtype=float).reshape(-1, 2) - p
    along = rel @ u
    perp2 = (rel * rel).sum(axis=1) - along * along
    hit = (along > 0.0) & (perp2 < radius * radius)
    if not hit.any():
        return math.inf
    return float(np.min(along[hit] - np.sqrt(radius * radius - perp2[hit])))


#: Loop erasure tries at most this many revisits of one point (the farthest first).
_MAX_LOOP_TRIES = 32


def simplify_path(
    path: np.ndarray | list[list[float]],
    segment_clearance,
    revisit_tol: float,
    *,
    cusp_cos: float = -0.5,
) -> np.ndarray:
    """``path`` without its loops and cusps, where cutting them keeps clear of obstacles.

    An APF point sequence may go back and forth (``4.0, 4.1, 4.0, 4.1, ...``) or
    circle back to where it was; a tracker that follows it literally spends its time
    reversing. Two passes, each accepting a shortcut only if its clearance,
    ``segment_clearance(a, b)`` (C-space, e.g. :meth:`WorldView.segment_clearance`),
    is at least that of the stretch it replaces (and >= 0): so the result is never
    closer to an obstacle than ``path`` is, and stays collision-free if ``path`` is.

    1. loop erasure: from each kept point, jump to the *last* later point within
       ``revisit_tol`` of it (the loop in between is dropped);
    2. cusp cutting: drop every vertex where the path turns by more than
       ``arccos(cusp_cos)`` (default 120 degrees: it doubles back), joining its
       neighbours directly.

    The first and the last point are always kept.
    """
    pts = _clean_path(path)
    n = len(pts)
    if n < 3:
        return pts
    seg = [float(segment_clearance(pts[i], pts[i + 1])) for i in range(n - 1)]
    # 1. loop erasure (prefix minima of the segment clearances bound each dropped stretch)
    keep, clear = [0], []
    i = 0
    while i < n - 1:
        d = np.linalg.norm(pts[i + 2 :] - pts[i], axis=1)
        nxt, c_nxt = i + 1, seg[i]
        for j in (i + 2 + np.flatnonzero(d <= revisit_tol))[::-1][:_MAX_LOOP_TRIES]:
            floor = max(min(seg[i:j]), 0.0)
            c = float(segment_clearance(pts[i], pts[j]))
            if c >= floor:
                nxt, c_nxt = int(j), c
                break
        keep.append(nxt)
        clear.append(c_nxt)
        i = nxt
    q = [pts[k] for k in keep]
    # 2. cusp cutting, repeated until no cusp can be cut
    changed = True
    while changed and len(q) > 2:
        changed = False
        k = 1
        while k < len(q) - 1:
            u, w = q[k] - q[k - 1], q[k + 1] - q[k]
            nu, nw = float(np.linalg.norm(u)), float(np.linalg.norm(w))
            if nu > 1e-12 and nw > 1e-12 and float(u @ w) < cusp_cos * nu * nw:
                c = float(segment_clearance(q[k - 1], q[k + 1]))
                if c >= max(min(clear[k - 1], clear[k]), 0.0):
                    del q[k]
                    del clear[k]
                    clear[k - 1] = c
                    changed = True
                    continue
            k += 1
    return _clean_path(np.array(q))


class PathTracker:
    """Carrot-following tracker with cross-track correction and a speed profile.

    Parameters
    ----------
    path:
        (N, 2) polyline to follow, from (near) the robot's position to the goal.
    max_speed:
        Bound on the norm of every command (m/s).
    max_accel:
        Bound on the change of the command per second (m/s^2).
    goal_tol:
        :meth:`arrived` is true once the robot is within this distance of the end.
    control_dt:
        Control period (s): the time one command is held.
    lookahead:
        Minimum carrot distance ahead of the closest path point (m).
    lookahead_time:
        Growth of the carrot distance with speed (s): the carrot is
        ``lookahead + lookahead_time * speed`` ahead.
    cross_track_gain:
        Gain of the pull back onto the path (1/s).
    corner_tolerance:
        Overshoot allowed at a corner (m); sets the corner speeds.
    stop_gain:
        Proportional gain of the final approach (1/s).
    stop_tol:
        Within this distance of the end, at (nearly) zero speed, the tracker commands 0.
    response_time:
        Time constant of the velocity drives (s): how long the robot keeps its old
        velocity after a new command (``models/omni_base.xml``: m / kv = 10 ms).
    safety_gap:
        Gap (m) the clearance filter keeps from every obstacle given to :meth:`command`.
    """

    def __init__(
        self,
        path: np.ndarray | list[list[float]],
        max_speed: float,
        max_accel: float = 2.0,
        goal_tol: float = 0.1,
        *,
        control_dt: float = 0.05,
        lookahead: float = 0.02,
        lookahead_time: float = 0.0,
        cross_track_gain: float = 4.0,
        corner_tolerance: float = 0.01,
        stop_gain: float = 3.0,
        stop_tol: float = 0.005,
        response_time: float = 0.01,
        safety_gap: float = SAFETY_GAP,
    ) -> None:
        if not (max_speed > 0 and max_accel > 0 and goal_tol > 0 and control_dt > 0):
            raise ValueError("max_speed, max_accel, goal_tol and control_dt must be > 0")
        self.max_speed = float(max_speed)
        self.max_accel = float(max_accel)
        self.goal_tol = float(goal_tol)
        self.control_dt = float(control_dt)
        self.lookahead = float(lookahead)
        self.lookahead_time = float(lookahead_time)
        self.cross_track_gain = float(cross_track_gain)
        self.corner_tolerance = float(corner_tolerance)
        self.stop_gain = float(stop_gain)
        self.stop_tol = float(stop_tol)
        if not (response_time >= 0 and safety_gap >= 0):
            raise ValueError("response_time and safety_gap must be >= 0")
        self.response_time = float(response_time)
        self.safety_gap = float(safety_gap)
        # braking uses a margin below max_accel so the rate limiter never has to cut in
        self.brake_accel = 0.7 * self.max_accel
        self.lateral_accel = 0.7 * self.max_accel
        # speeding up after a corner leaves half the budget to stop the old motion
        self.boost_accel = 0.5 * self.max_accel
        # clearance filter: travel before braking bites (one period, half a period of
        # stepwise braking, the drives' lag)
        self.brake_delay = 1.5 * self.control_dt + self.response_time
        self._command = np.zeros(2)
        self.reset(path)

    # ------------------------------------------------------------------ set-up
    def reset(self, path: np.ndarray | list[list[float]], *, keep_velocity: bool = True) -> None:
        """Follow a new ``path`` (e.g. after replanning), searching it from its start.

        With ``keep_velocity`` the acceleration limit continues from the last command,
        so replacing the path mid-motion does not cause a velocity jump.
        """
        pts = _clean_path(path)
        self._path = pts
        seg = np.diff(pts, axis=0)
        self._seg_start = pts[:-1]
        self._seg_vec = seg
        self._seg_len = np.linalg.norm(seg, axis=1)
        self._cum = np.concatenate([[0.0], np.cumsum(self._seg_len)])
        self._vertex_speed = self._speed_profile()
        self._progress = 0.0
        self._done = False
        if not keep_velocity:
            self._command = np.zeros(2)

    def _speed_profile(self) -> np.ndarray:
        """Speed limit at every vertex (N,), braking included; 0 at the end."""
        n = len(self._path)
        v = np.full(n, self.max_speed)
        v[-1] = 0.0
        if n >= 3:
            t = self._seg_vec / self._seg_len[:, None]
            cos_turn = np.clip(np.einsum("ij,ij->i", t[:-1], t[1:]), -1.0, 1.0)
            turn = np.arccos(cos_turn)
            with np.errstate(divide="ignore", invalid="ignore"):
                corner = np.sqrt(2.0 * self.brake_accel * self.corner_tolerance / (1.0 - cos_turn))
                ds = 0.5 * (self._seg_len[:-1] + self._seg_len[1:])
                curvature = np.sqrt(self.lateral_accel * ds / turn)
            limit = np.where(turn > 1e-6, np.minimum(corner, curvature), self.max_speed)
            v[1:-1] = np.minimum(v[1:-1], limit)
        for j in range(n - 2, -1, -1):  # backward pass: brake in time for every vertex
            v[j] = min(v[j], math.sqrt(v[j + 1] ** 2 + 2.0 * self.brake_accel * self._seg_len[j]))
        for j in range(1, n):  # forward pass: speed up gently after every vertex
            v[j] = min(
                v[j], math.sqrt(v[j - 1] ** 2 + 2.0 * self.boost_accel * self._seg_len[j - 1])
            )
        return v

    # -------------------------------------------------------------- properties
    @property
    def path(self) -> np.ndarray:
        """The polyline being tracked (consecutive duplicates removed)."""
        return self._path.copy()

    @property
    def goal(self) -> np.ndarray:
        """The end of the path."""
        return self._path[-1].copy()

    @property
    def length(self) -> float:
        """Arc length of the path (m)."""
        return float(self._cum[-1])

    @property
    def progress(self) -> float:
        """Arc length of the closest path point at the last :meth:`command` (m)."""
        return self._progress

    @property
    def last_command(self) -> np.ndarray:
        """The last velocity command (vx, vy); zero before the first (and after a reset
        without ``keep_velocity``)."""
        return self._command.copy()

    @property
    def done(self) -> bool:
        """True once the robot stopped at the end of the path (within ``stop_tol``)."""
        return self._done

    def arrived(self, position: np.ndarray | tuple[float, float]) -> bool:
        """True if ``position`` is within ``goal_tol`` of the end of the path."""
        return bool(np.linalg.norm(np.asarray(position, float) - self._path[-1]) <= self.goal_tol)

    # ---------------------------------------------------------------- geometry
    def _project(self, p: np.ndarray) -> tuple[float, np.ndarray]:
        """Closest path point to ``p`` at or ahead of the previous progress: (arc length, point).

        Progress never goes back: a path that crosses or loops on itself (an APF
        sequence circling a small obstacle) would otherwise trap the robot in the loop.
        The segment the progress is on is searched only from the progress on, so at a
        cusp (the path reverses onto itself) a robot coming back projects onto the
        outgoing leg, ahead, rather than onto the already-driven end of the incoming
        one (which pinned the progress at the cusp and stalled the robot there).
        """
        if len(self._seg_len) == 0:
            return 0.0, self._path[0].copy()
        cum = self._cum
        reach = max(1.0, 4.0 * self.max_speed * self.control_dt)
        lo = int(np.searchsorted(cum, self._progress, side="right")) - 1
        hi = int(np.searchsorted(cum, self._progress + reach, side="left"))
        lo = min(max(lo, 0), len(self._seg_len) - 1)
        hi = min(max(hi, lo + 1), len(self._seg_len))
        a = self._seg_start[lo:hi]
        ab = self._seg_vec[lo:hi]
        length = self._seg_len[lo:hi]
        f = np.clip(np.einsum("ij,ij->i", p - a, ab) / length**2, 0.0, 1.0)
        f[0] = max(f[0], min((self._progress - cum[lo]) / length[0], 1.0))
        closest = a + f[:, None] * ab
        d2 = np.einsum("ij,ij->i", p - closest, p - closest)
        k = int(np.argmin(d2))
        s = max(float(cum[lo + k] + f[k] * length[k]), self._progress)
        return s, closest[k]

    def _point_at(self, s: float) -> np.ndarray:
        if len(self._seg_len) == 0:
            return self._path[0].copy()
        s = min(max(s, 0.0), self.length)
        i = min(int(np.searchsorted(self._cum, s, side="right")) - 1, len(self._seg_len) - 1)
        f = (s - self._cum[i]) / self._seg_len[i]
        return self._seg_start[i] + f * self._seg_vec[i]

    def _profile_speed(self, s: float) -> float:
        """Speed limit at arc length ``s``: speed up from the last vertex, brake for the next."""
        if len(self._seg_len) == 0:
            return 0.0
        i = min(int(np.searchsorted(self._cum, s, side="right")) - 1, len(self._seg_len) - 1)
        to_next = max(self._cum[i + 1] - s, 0.0)
        from_last = max(s - self._cum[i], 0.0)
        v = self._vertex_speed
        brake = math.sqrt(v[i + 1] ** 2 + 2.0 * self.brake_accel * to_next)
        boost = math.sqrt(v[i] ** 2 + 2.0 * self.boost_accel * from_last)
        return min(self.max_speed, brake, boost)

    # ------------------------------------------------------------------ control
    def command(
        self,
        position: np.ndarray | tuple[float, float],
        obstacles: np.ndarray | None = None,
        radius: float = 0.0,
        *,
        clearances: tuple[np.ndarray, ...] | None = None,
    ) -> np.ndarray:
        """Velocity command (vx, vy) for the robot at ``position``; hold it ``control_dt``.

        ``obstacles`` (K, 2), e.g. the rangefinder hits, turn on the speed
        governor: the speed is capped so that the robot (a disc of ``radius``)
        could still stop before the nearest point in its way, ``v <= sqrt(2 a d)``
        -- a safety net for plans that change under a moving robot.

        ``clearances`` = ``(gaps, normals)``: the gap (m) between the robot disc at
        ``position`` and each known obstacle, and the unit normals pointing from
        each obstacle to the robot (the gradient of the gap). They turn on the
        clearance filter: the command's speed *towards* each obstacle is held to
        :func:`approach_speed_limit` -- what can still be braked at
        ``brake_accel`` before ``safety_gap``, counting the control period and the
        drives' ``response_time`` -- by the nearest velocity that obeys all of them
        (:func:`limit_approach`); sliding along an obstacle stays free. It is
        applied to the desired velocity and again after the acceleration limit. A
        path that passes an obstacle closer than the tracking error (a razor-thin
        plan) is so driven with the robot kept ``safety_gap`` off the obstacle
        instead of cutting into it; each gap is convex along a straight move, so the
        linear prediction is conservative. A third array, ``closing`` (m/s), makes the
        obstacles moving ones (:func:`moving_clearances`): each limit is lowered by
        the obstacle's speed towards the robot, so the robot gives way.
        """
        p = np.asarray(position, dtype=float).reshape(2)
        s, closest = self._project(p)
        self._progress = s
        error = p - closest
        cross_track = float(np.linalg.norm(error))
        goal = self._path[-1]
        to_goal = float(np.linalg.norm(goal - p))

        speed = float(np.linalg.norm(self._command))
        if to_goal <= self.stop_tol and speed <= self.max_accel * self.control_dt:
            self._done = True
        if self._done:
            desired = np.zeros(2)
        else:
            ahead = self.lookahead + self.lookahead_time * speed
            carrot = self._point_at(s + ahead)
            chord = carrot - closest
            chord_len = float(np.linalg.norm(chord))
            remaining = self.length - s + cross_track
            # look the speed up where the robot will be when this command ends
            s_next = s + speed * self.control_dt
            v_along = min(self._profile_speed(s_next), self.stop_gain * remaining)
            along = (v_along / chord_len) * chord if chord_len > 1e-9 else np.zeros(2)
            correction = -self.cross_track_gain * error
            desired = along + correction
            norm = float(np.linalg.norm(desired))
            if norm > self.max_speed:
                desired *= self.max_speed / norm
                norm = self.max_speed
            if obstacles is not None and len(obstacles) and norm > 1e-9:
                free = free_distance(p, desired / norm, obstacles, radius)
                cap = math.sqrt(2.0 * self.max_accel * max(free - GOVERNOR_MARGIN, 0.0))
                if norm > cap:
                    desired *= cap / norm
        near = self._near(clearances)
        if near is not None:
            desired = limit_approach(desired, *near, self.max_speed)

        delta = desired - self._command
        max_delta = self.max_accel * self.control_dt
        dn = float(np.linalg.norm(delta))
        if dn > max_delta:
            delta *= max_delta / dn
        command = self._command + delta
        if near is not None:
            command = limit_approach(command, *near, self.max_speed)
        self._command = command
        return self._command.copy()

    def _near(
        self, clearances: tuple[np.ndarray, ...] | None
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """(normals, approach-speed limits) of the obstacles close enough to matter:
        those whose limit is below ``max_speed`` (others cannot bind)."""
        if clearances is None:
            return None
        gaps = np.asarray(clearances[0], dtype=float).reshape(-1)
        normals = np.asarray(clearances[1], dtype=float).reshape(-1, 2)
        limits = approach_speed_limit(gaps, self.safety_gap, self.brake_accel, self.brake_delay)
        if len(clearances) > 2:  # moving obstacles: the relative approach is limited
            limits = limits - np.asarray(clearances[2], dtype=float).reshape(-1)
        close = limits < self.max_speed
        if not close.any():
            return None
        return normals[close], limits[close]
