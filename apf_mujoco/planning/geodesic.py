"""The way to the goal on a known map: the geodesic escape (rules ``"ours"``).

The paper escapes a local minimum by following the blocking wall on its
*shorter side* -- the side nearer the robot (Section 3.3, Fig. 7; our own
variant measures the way round to where the line robot->goal leaves that
obstacle, :mod:`~apf_mujoco.planning.wall_following`) -- and leaves it "until
it escapes from the local minima". On the maps users bring (mazes, rooms,
dense grids) that side is measured on the wrong thing: the nearer side of one
obstacle, or the shorter way round it, is often the longer way to the goal,
and the walls that touch the border form one ring whose far end is the far
side of the map.

With a known map we measure the side on the map itself. The *geodesic* -- the
shortest way from the stop to the goal that keeps the wall clearance -- runs
along the walls on the side that is shorter to the goal, and it leaves each
wall where the way to the goal leaves it. The escape follows it, and hands
back to the APF where the way leaves its last wall: from there the way to the
goal is the straight line, which is what the APF follows. The geodesic is
measured on a grid (:func:`geodesic_field`: clearances of the cell centres,
then Dijkstra from the goal over 16 neighbours, which keeps the metric within
3 % of Euclidean) and pulled taut on the exact geometry (the regression search
of Section 3.4, with ``tuning.rs_tolerance_fraction``), so its points are
checked against the true obstacles, never against the grid. Where the grid
does not connect the stop to the goal but the free C-space does (a passage
narrower than its cells: no cell centre falls in it), the way is searched again
on grids of half, then a quarter, the cell (:func:`finer_way`, mechanism
``finer_grid``); only where none of them connects it is the escape the paper's
wall-following.

``--rules paper`` never calls this module.

This module holds the escape along the way; the rest is in
:mod:`~apf_mujoco.planning.geodesic_grid` (the grid: cell clearances, moves,
costs), :mod:`~apf_mujoco.planning.grid_search` and
:mod:`~apf_mujoco.planning.focused_search` (the search from the goal, in
Dijkstra's and in A*'s order), :mod:`~apf_mujoco.planning.search_arrays` (the
pooled per-cell arrays), :mod:`~apf_mujoco.planning.geodesic_field` (one goal's
search, on demand) and :mod:`~apf_mujoco.planning.geodesic_way` (fields per
view, the taut way); their public names are importable from here too.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from apf_mujoco.planning.geodesic_field import GeodesicField
from apf_mujoco.planning.geodesic_grid import cell_clearances as cell_clearances
from apf_mujoco.planning.geodesic_grid import clearance_grid as clearance_grid
from apf_mujoco.planning.geodesic_way import geodesic_field, geodesic_way, way_on
from apf_mujoco.planning.geodesic_way import map_graph as map_graph
from apf_mujoco.planning.geodesic_way import prepare_geodesic as prepare_geodesic
from apf_mujoco.planning.geodesic_way import uses_corridor as uses_corridor
from apf_mujoco.planning.geodesic_way import uses_focused_search as uses_focused_search
from apf_mujoco.planning.narrow_passages import FINER_MAX_CELLS as FINER_MAX_CELLS
from apf_mujoco.planning.narrow_passages import FINER_OFFSET as FINER_OFFSET
from apf_mujoco.planning.narrow_passages import FINEST_CELL as FINEST_CELL
from apf_mujoco.planning.narrow_passages import finer_tunings
from apf_mujoco.planning.scenario import Params, Tuning
from apf_mujoco.planning.world import SIGN_CAP, WorldView, map_is_known, merge_for

__all__ = [
    "GeodesicField",
    "finer_way",
    "geodesic_escape",
    "geodesic_field",
    "geodesic_way",
    "way_on",
]


@dataclass(frozen=True)
class GeodesicEscape:
    """Points of one geodesic escape (from the first step after the stop), and
    whether it ended by leaving the way (else it reached the goal)."""

    points: np.ndarray
    left: bool


def geodesic_escape(
    world: WorldView,
    q: Sequence[float],
    goal: Sequence[float],
    params: Params,
    tuning: Tuning,
    avoid: np.ndarray,
    track: np.ndarray | None = None,
) -> GeodesicEscape | None:
    """Follow the geodesic from the stop ``q`` in steps of ``params.step`` and
    leave where it leaves its last wall: past its last turning point, where the
    way to the goal is a straight line out of every obstacle's repulsion
    (clearance >= ``rho0``, eq. (8)), so the APF follows exactly that line. Never
    leaves within ``tuning.avoid_radius`` of an earlier leave point (``avoid``);
    then it follows the way to the goal itself. ``None``: the grid does not
    connect ``q`` to the goal (use the paper's wall-following).

    ``track``, the APF run that ended at ``q`` (first point first): where the
    way to the goal from an earlier point of it is shorter than going on from
    ``q`` -- the APF walked into a pocket -- the escape walks back along the
    track to that point first (the loop erasure before RS then cuts the spur).
    """
    back = _walk_back(world, q, goal, params, tuning, track)
    start = back[-1] if len(back) else np.asarray(q, dtype=np.float64)
    way = geodesic_way(world, start, goal, params, tuning)
    pts = _escape_points(world, q, back, way, params)
    if pts is None:  # the grid does not connect the stop: a passage finer than its cells?
        way = finer_way(world, start, goal, params, tuning)
        pts = _escape_points(world, q, back, way, params)
    if pts is None or way is None:
        return None
    # index in ``pts`` of the last turning point of the way
    last_turn = _last_vertex_index(way, params.step) + len(back)
    g = np.asarray(goal, dtype=np.float64)
    for i in range(max(1, last_turn), len(pts) - 1):
        p = pts[i]
        if float(np.hypot(*(p - g))) <= params.step:
            break
        if len(avoid) and float(np.hypot(*(avoid - p).T).min()) <= tuning.avoid_radius:
            continue
        if world.segment_clearance(p, g) >= params.rho0:
            return GeodesicEscape(pts[1 : i + 1], True)
    return GeodesicEscape(pts[1:], True)


def _escape_points(
    world: WorldView,
    q: Sequence[float],
    back: np.ndarray,
    way: np.ndarray | None,
    params: Params,
) -> np.ndarray | None:
    """The escape's points: ``q``, the walk back, then ``way`` in steps; ``None``
    without a way, or where a point is not clear of the true obstacles. The
    steps along ``way`` lie on its chords, so the chords are what is measured
    (the same segments, a few dozen instead of one per step)."""
    if way is None:
        return None
    pts = _walk(way, params.step)
    corners = way
    if len(back):
        head = np.vstack([np.asarray(q, dtype=np.float64)[None], back[:-1]])
        pts = np.vstack([head, pts])
        corners = np.vstack([head, way])
    if len(pts) < 2 or world.path_clearances(corners, cap=SIGN_CAP).min() <= 0.0:
        return None
    return pts


def finer_way(
    world: WorldView,
    start: Sequence[float],
    goal: Sequence[float],
    params: Params,
    tuning: Tuning,
) -> np.ndarray | None:
    """The way from ``start`` to ``goal`` on grids of half, a quarter, ... the
    cell of ``tuning``'s (:func:`~apf_mujoco.planning.narrow_passages.finer_tunings`),
    for a passage the grid does not resolve; ``None`` when the free C-space
    itself does not connect them (the exact test, :meth:`WorldView.connected`),
    none of those grids does, or ``finer_grid`` is switched off. Each finer grid
    is built once per world view and kept -- by the map's preparation where it
    finds a passage narrower than the cell
    (:func:`~apf_mujoco.planning.narrow_passages.prepare_finer_grids`), else here."""
    if not tuning.enabled("finer_grid") or not map_is_known(world):
        return None
    if not world.connected(start, goal, merge=merge_for(tuning.rules)):
        return None
    for fine in finer_tunings(world, tuning):
        way = geodesic_way(world, start, goal, params, fine)
        if way is not None:
            return way
    return None


#: Walk back along the track only when that saves more than this fraction of the way.
_WALK_BACK_GAIN = 0.02


def _walk_back(
    world: WorldView,
    q: Sequence[float],
    goal: Sequence[float],
    params: Params,
    tuning: Tuning,
    track: np.ndarray | None,
) -> np.ndarray:
    """The track from ``q`` back to the point of it with the shortest way to the
    goal counted from the track's start (``track[k]`` ... ``track[0]``, reversed
    order, ending at that point); empty when going on from ``q`` is as short."""
    if track is None or len(track) < 3 or not tuning.enabled("walk_back"):
        return np.zeros((0, 2))
    field = geodesic_field(world, goal, params, tuning)
    if field is None:
        return np.zeros((0, 2))
    ny, nx = field.shape
    i = np.clip((track[:, 0] / field.h).astype(np.int64), 0, nx - 1)
    j = np.clip((track[:, 1] / field.h).astype(np.int64), 0, ny - 1)
    cells = j * nx + i
    qa = np.asarray(q, dtype=np.float64)
    field.focus(np.concatenate([cells, _cells_near(field, qa)]))  # one corridor for all
    off = np.hypot(*(track - field.centres(cells)).T)
    walked = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(track, axis=0).T))])
    # only the cells whose way may save the gain need their distance: those
    # nearer the goal than going on from q (all of them if q is cut off)
    c = field.entry(world, qa)  # going on from q: the way through its entry cell
    last = math.inf
    if c >= 0:
        last = walked[-1] + float(np.hypot(*(qa - field.centres([c])[0])))
        last += float(field.distances(np.array([c]))[0])
    field.settle(cells, bound=(1.0 - _WALK_BACK_GAIN) * last)
    total = walked + off + field.distances(cells)
    total[-1] = last
    k = int(np.argmin(total))
    if not math.isfinite(total[-1]):
        return np.zeros((0, 2)) if not math.isfinite(total[k]) else track[k:-1][::-1]
    if k >= len(track) - 2 or total[k] >= (1.0 - _WALK_BACK_GAIN) * total[-1]:
        return np.zeros((0, 2))
    return track[k:-1][::-1]


def _cells_near(field: GeodesicField, q: np.ndarray) -> np.ndarray:
    """The cells of the 5 x 5 block round ``q`` (those its entry is chosen from)."""
    ny, nx = field.shape
    i0, j0 = int(q[0] / field.h), int(q[1] / field.h)
    i = np.clip(np.arange(i0 - 2, i0 + 3), 0, nx - 1)
    j = np.clip(np.arange(j0 - 2, j0 + 3), 0, ny - 1)
    return (j[:, None] * nx + i[None, :]).ravel()


def _pieces(way: np.ndarray, step: float) -> np.ndarray:
    """Per segment of the polyline ``way``: how many steps of at most ``step`` it takes."""
    d = np.diff(way, axis=0)
    L = np.hypot(d[:, 0], d[:, 1])
    return np.maximum(1, np.ceil(L / step - 1e-9)).astype(np.int64)


def _walk(way: np.ndarray, step: float) -> np.ndarray:
    """Points every ``step`` along the polyline ``way``, keeping its vertices."""
    if len(way) < 2:
        return way[:1].copy()
    k = _pieces(way, step)
    seg = np.repeat(np.arange(len(k)), k)
    s = np.arange(len(seg)) - np.repeat(np.cumsum(k) - k, k) + 1  # 1..k within a segment
    t = (s / k[seg])[:, None]
    a, b = way[:-1][seg], way[1:][seg]
    return np.vstack([way[:1], a + (b - a) * t])


def _last_vertex_index(way: np.ndarray, step: float) -> int:
    """Index in :func:`_walk` ``(way, step)`` of the way's last interior vertex (0 if none)."""
    if len(way) <= 2:
        return 0
    return int(_pieces(way[:-1], step).sum())
