"""Escapes on the map seen so far: partially known and unknown worlds (rules ``"ours"``).

In a partially known or unknown world the paper escapes a local minimum by
following the wall its rangefinders see, on the side rules (a)-(d) of Section
3.3 pick from the current scan and the tendency of the last five moves (Fig. 8).
Those rules see only the current scan: a wall out of range is forgotten, so in
rooms joined by doors the robot goes round a room again and again, and in a
dense forest it takes the side the trees in range suggest, not the side that
is shorter to the goal.

With rules ``"ours"`` the replanner remembers what it has seen (unknown worlds:
every wall point of :class:`~apf_mujoco.planning.perception.ObstacleMemory`;
partial worlds: the static map and the scan) and escapes along the *geodesic on
the map seen so far*, unseen space taken as free: the shortest way to the goal
that keeps the wall clearance, measured on the grid of
:mod:`apf_mujoco.planning.geodesic` and pulled taut on the sensed points. It is
Fig. 7's shorter side measured on what has been seen: it runs along the seen
walls on the side whose way to the goal is shorter, and it leaves them where
the way does. :class:`SeenMapEscape` keeps that way while it stays clear (a new
wall on it, or the target moving, makes a new one: the principle of D* Lite,
replan where the map changed) and tells when the robot may hand back to the
APF: where the way from the robot to the goal is one straight line out of
every seen obstacle's repulsion (clearance >= ``rho0``, eq. (8)), away from the
points where it left before (:attr:`EscapeState.avoid`).

**Bounded steps.** On grids of more than ``tuning.seen_map_focus_cells``
cells (searched in A*'s order) making a way settles at most
``tuning.seen_map_step_cells`` cells per control step (a count of work, so
runs stay deterministic; smaller grids are searched whole in one step).
A search that needs more goes on at the next steps on the map it began with
(anytime); meanwhile the robot drives what is still clear of the last way
(:attr:`SeenMapEscape.pending`), or stands. A way found on an earlier map is
pulled taut on the current one and dropped if that one's walls cut it.

**Completeness.** In a bounded world with static obstacles every escape either
reaches the goal or sees wall it had not seen (the way runs through free or
unseen space, and the robot drives it), and there is only so much wall: so a
reachable goal is reached. When the map seen so far cuts the goal off -- no way
on the grid, and none in the exact free space of the seen points either
(:meth:`cut_off`) -- for ``tuning.unreachable_after_s`` seconds, the goal is
reported ``unreachable``; the robot has then driven round the wall that cuts it
off, which its driven path shows. Until then, and wherever the grid misses a
passage the exact free space has, the paper's rules (a)-(d) drive.

``--rules paper`` never calls this module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from apf_mujoco.planning.geodesic import GeodesicField, finer_way, geodesic_field, way_on
from apf_mujoco.planning.geodesic_way import field_on
from apf_mujoco.planning.geometry import polyline_length
from apf_mujoco.planning.scenario import Params, Tuning
from apf_mujoco.planning.world import SIGN_CAP, WorldView

__all__ = ["SeenMapEscape", "SeenWay", "standing_still"]


@dataclass(frozen=True)
class SeenWay:
    """A way to the goal on the map seen at ``made_at``: its points (the first
    where the robot was, the last the goal) and the clearance each segment must
    keep to stay the way (``floor``: what it had, at most ``D0``, less the RS
    tolerance)."""

    points: np.ndarray
    floor: np.ndarray
    goal: np.ndarray
    made_at: int


def _projection(points: np.ndarray, q: np.ndarray) -> tuple[int, float]:
    """The segment of the polyline ``points`` nearest ``q``, and its distance."""
    a, b = points[:-1], points[1:]
    ab = b - a
    L2 = np.maximum((ab * ab).sum(axis=1), 1e-18)
    t = np.clip(((q - a) * ab).sum(axis=1) / L2, 0.0, 1.0)
    d = np.hypot(*(a + ab * t[:, None] - q).T)
    k = int(np.argmin(d))
    return k, float(d[k])


class SeenMapEscape:
    """The way on the map seen so far, kept across control steps (module doc)."""

    def __init__(self, params: Params, tuning: Tuning) -> None:
        self.params, self.tuning = params, tuning
        #: Whether the robot is escaping along the way (else the APF drives).
        self.active = False
        self.way: SeenWay | None = None
        #: Time (s) since when the grid finds no way to the goal (None: it finds one).
        self.cut_off_since: float | None = None
        #: Ways computed (the rest of the steps reused one): for the benchmarks.
        self.ways_made = 0
        #: The last :meth:`way_from` spent its work budget before it found a way
        #: (it returned what is still clear of the last way, or ``None``).
        self.pending = False
        #: Steps that spent the budget so (for the benchmarks).
        self.pending_steps = 0
        #: Cells the searches for ways settled (the work: for tests and benchmarks).
        self.cells_settled = 0
        #: The step of the last :meth:`finer_way_from` that found no way.
        self._finer_failed_at: int | None = None
        self._search: GeodesicField | None = None
        self._field: GeodesicField | None = None
        self._step = 0

    def begin(self) -> None:
        """Start an escape (the APF stops on the map seen so far, or the robot stalls)."""
        self.active = True
        self.way = None

    def end(self) -> None:
        """Hand back to the APF."""
        self.active = False
        self.way = None

    def way_from(self, view: WorldView, q: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
        """The way from ``q`` to ``goal`` on ``view``: the kept one from where the
        robot is, while it is still clear and the goal has not moved, else a new
        one (``None``: the grid does not connect them)."""
        self._step += 1
        self.pending = False
        kept = self._kept(view, q, goal)
        if kept is not None:
            self._search = None
            return kept
        field = self._field_for(view, goal)
        if field is None:
            self.way = None
            return None
        if field.focused:  # big grids: a bounded step (small ones are searched whole)
            field.budget = self.tuning.seen_map_step_cells
        before = field.work
        pts = way_on(field, view, q, self.params, self.tuning)
        self.cells_settled += field.work - before
        if field.exhausted:
            self._search = field
            self.pending = True
            self.pending_steps += 1
            return self._clear_part(view, q)
        self._search = None
        self.ways_made += 1
        if pts is None or len(pts) < 2:
            self.way = None
            return None
        if view.path_clearances(pts, cap=SIGN_CAP).min() < 0.0:  # found on an earlier map, cut now
            self.way = None
            self.pending = True
            return self._clear_part(view, q)
        self._adopt(view, pts, goal)
        return pts

    def _adopt(self, view: WorldView, pts: np.ndarray, goal: np.ndarray) -> None:
        """Keep ``pts`` as the way: each segment to keep the clearance it has."""
        keep = 1.0 - self.tuning.rs_tolerance_fraction
        floor = keep * np.minimum(view.path_clearances(pts), self.params.D0)
        self.way = SeenWay(pts, floor, np.array(goal, dtype=float), self._step)

    def finer_way_from(
        self, static: WorldView, view: WorldView, q: np.ndarray, goal: np.ndarray
    ) -> np.ndarray | None:
        """Partial worlds, where :meth:`way_from` found no way on ``view``: the way
        on finer grids of the ``static`` map (:func:`~apf_mujoco.planning.geodesic.finer_way`,
        as a known map's: built once per map) -- a passage narrower than the
        grid's cell, as the one-cell gaps of the families' dense grids (0.05 m
        once the robot's radius is taken off) -- kept as the way while ``view``
        (the static map and the moving obstacles seen) leaves it clear (``None``:
        none, or ``view`` cuts it). After a try that found none, the next is made
        :data:`SENSED_FINER_RETRY` steps later."""
        if self._finer_failed_at is not None and (
            self._step - self._finer_failed_at < SENSED_FINER_RETRY
        ):
            return None
        pts = None
        if static.clearance(q) >= 0.0 and static.clearance(goal) >= 0.0:
            pts = finer_way(static, q, goal, self.params, self.tuning)
        if pts is None or len(pts) < 2 or view.path_clearances(pts, cap=SIGN_CAP).min() < 0.0:
            self._finer_failed_at = self._step
            return None
        self._finer_failed_at = None
        self._adopt(view, pts, goal)
        return pts

    def _field_for(self, view: WorldView, goal: np.ndarray) -> GeodesicField | None:
        """The search for the way on ``view``: the geodesic on its shapes and
        sensed points, unseen space free. With ``seen_map_update`` the last
        search of this goal moved onto ``view`` where the map changed
        (:func:`~apf_mujoco.planning.geodesic_way.field_on`); without, a search
        that spent its budget at the last step goes on on the map it began with,
        and any other starts anew."""
        last = self._field
        if last is not None and float(np.hypot(*(last.goal - goal))) > self.params.step:
            last = self._search = None
        if self.tuning.enabled("seen_map_update"):
            field = field_on(
                view, goal if last is None else last.goal, self.params, self.tuning, last
            )
        elif self._search is not None:
            field = self._search
        else:
            field = geodesic_field(view, goal, self.params, self.tuning)
        self._field = field
        return field

    def _kept(self, view: WorldView, q: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
        way = self.way
        if way is None:
            return None
        if self._step - way.made_at >= self.tuning.seen_map_refresh_steps:
            return None
        if float(np.hypot(*(way.goal - goal))) > self.params.step:
            return None
        k, off = _projection(way.points, q)
        if off > 2.0 * self.params.step:
            return None
        rest = way.points[k + 1 :]
        first = view.segment_clearance(q, rest[0])
        if first < min(way.floor[k], view.clearance(q)) - 1e-9 or first < 0.0:
            return None
        if len(rest) > 1 and bool((view.path_clearances(rest) < way.floor[k + 1 :]).any()):
            return None
        return np.vstack([q[None], rest])

    def _clear_part(self, view: WorldView, q: np.ndarray) -> np.ndarray | None:
        """The last way from ``q`` up to ``D0`` short of where ``view``'s walls
        first cut it (``None``: less than a step of it is clear)."""
        way = self.way
        if way is None or len(way.points) < 2:
            return None
        k, off = _projection(way.points, q)
        if off > 2.0 * self.params.step:
            return None
        pts = np.vstack([q[None], way.points[k + 1 :]])
        clear = view.path_clearances(pts) >= 0.0
        if clear.all():
            return pts
        n = int(np.argmin(clear))  # segment n (pts[n] -> pts[n + 1]) is cut
        a, b = pts[n], pts[n + 1]
        lo, hi = 0.0, 1.0  # the farthest point of it still reached in the clear
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            if view.segment_clearance(a, a + (b - a) * mid) >= 0.0:
                lo = mid
            else:
                hi = mid
        length = float(np.hypot(*(b - a)))
        t = max(0.0, lo - self.params.D0 / max(length, 1e-12))
        out = np.vstack([pts[: n + 1], (a + (b - a) * t)[None]])
        if polyline_length(out) < self.params.step:
            return None
        return out

    def may_leave(
        self, view: WorldView, way: np.ndarray, goal: np.ndarray, avoid: np.ndarray
    ) -> bool:
        """Whether the robot at ``way[0]`` may hand back to the APF: the way is the
        straight line to the goal, out of every seen obstacle's repulsion
        (``rho0``), and the robot is not near an earlier leave point."""
        if len(way) != 2:
            return False
        q = way[0]
        if len(avoid) and float(np.hypot(*(avoid - q).T).min()) <= self.tuning.avoid_radius:
            return False
        return view.segment_clearance(q, goal) >= self.params.rho0

    def no_way(self, t: float) -> float:
        """Record that the grid finds no way at time ``t``; how long (s) it has found none."""
        if self.cut_off_since is None:
            self.cut_off_since = t
        return t - self.cut_off_since

    def found_way(self) -> None:
        """Record that the grid found a way again."""
        self.cut_off_since = None

    @staticmethod
    def cut_off(view: WorldView, q: np.ndarray, goal: np.ndarray) -> bool:
        """Whether ``q`` and ``goal`` lie in different parts of the exact free
        C-space of ``view`` within the world's bounds (the robot knows the
        arena's extent even where it has not seen its border)."""
        bounded = WorldView(
            view.size, view.robot_radius, view.boxes, view.circles, view.points, view.groups, True
        )
        if bounded.clearance(q) < 0.0 or bounded.clearance(goal) < 0.0:
            return False  # a point inside what was seen: the map is wrong, not the goal
        return not bounded.connected(q, goal, merge="components")


#: :meth:`SeenMapEscape.finer_way_from`: the steps after a try that found no way
#: before the next.
SENSED_FINER_RETRY = 20

#: The distance within which a path of one point counts as standing (m).
STANDING = 1e-9


def standing_still(path: np.ndarray, q: np.ndarray) -> bool:
    """Whether ``path`` is no motion from ``q``: at most one point, or every point at ``q``."""
    pts = np.asarray(path, dtype=float).reshape(-1, 2)
    return len(pts) < 2 or float(np.hypot(*(pts - q).T).max()) <= STANDING or math.isnan(pts.sum())
