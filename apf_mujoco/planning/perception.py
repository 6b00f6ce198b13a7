"""Perception: rangefinder readings -> obstacle evidence in the world frame (Sections 3.3, 4.5-4.6).

A :class:`Scan` is one reading of the ring of rangefinders: the ray origin
(the robot centre), the ray directions (world frame, in ring order) and the
distances, ``inf`` where a ray hits nothing within range. From it we get

* the hit points, grouped into **obstacle runs**: neighbouring rays whose hits
  lie close together see one obstacle (:func:`segment_runs`); each run acts
  as one obstacle for the repulsion;
* the **visible sides** of the run in front of the robot (:func:`visible_sides`):
  where the obstacle's outline ends within range -- what the improved
  wall-following rules (a)-(d) of Section 3.3 need;
* a memory of what was seen (:class:`ObstacleMemory`) for unknown worlds,
  cleared wherever a later ray passes through, so moving obstacles leave no
  ghosts.

Nothing here knows about MuJoCo: the simulation layer fills a :class:`Scan`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numba import njit

from apf_mujoco.planning.spatial_index import _csr


def ring_directions(n: int, yaw: float = 0.0) -> np.ndarray:
    """Unit directions (n, 2) of ``n`` rays evenly spread over 360 degrees from ``yaw``
    (the layout of the robot's rangefinder ring)."""
    a = yaw + 2 * np.pi * np.arange(n) / n
    return np.c_[np.cos(a), np.sin(a)]


@dataclass(frozen=True, eq=False)
class Scan:
    """One ring reading. ``distances[i]`` along ``directions[i]`` from ``origin``."""

    origin: np.ndarray
    directions: np.ndarray
    distances: np.ndarray
    max_range: float

    def __post_init__(self) -> None:
        d = np.asarray(self.distances, dtype=float).reshape(-1)
        u = np.asarray(self.directions, dtype=float).reshape(-1, 2)
        if len(d) != len(u):
            raise ValueError(f"scan has {len(u)} directions but {len(d)} distances")
        object.__setattr__(self, "distances", d)
        object.__setattr__(self, "directions", u)
        object.__setattr__(self, "origin", np.asarray(self.origin, dtype=float).reshape(2))

    @cached_property
    def hit(self) -> np.ndarray:
        """Whether each ray hit something within range (computed once per scan,
        read-only, as :attr:`points`: a scan's arrays are not changed after it is made)."""
        out = np.isfinite(self.distances) & (self.distances < self.max_range)
        out.setflags(write=False)
        return out

    @cached_property
    def points(self) -> np.ndarray:
        """World-frame hit point of every ray (NaN where nothing was hit)."""
        d = np.where(self.hit, self.distances, np.nan)
        out = self.origin + self.directions * d[:, None]
        out.setflags(write=False)
        return out


def _link_gap(scan: Scan, d: np.ndarray) -> np.ndarray:
    """Largest gap between neighbouring hits that still counts as one obstacle."""
    dtheta = 2 * math.pi / max(len(scan.distances), 1)
    return np.maximum(0.25, 3.0 * d * dtheta)


def segment_runs(scan: Scan) -> np.ndarray:
    """Obstacle id per ray (``-1`` for no hit): cyclic runs of neighbouring hits
    whose points are within the link gap of each other (computed once per scan)."""
    runs = scan.__dict__.get("_runs")
    if runs is None:
        runs = _segment_runs(scan)
        runs.setflags(write=False)
        scan.__dict__["_runs"] = runs
    return runs


def _segment_runs(scan: Scan) -> np.ndarray:
    return _run_ids(scan.distances, scan.directions, scan.origin, float(scan.max_range))


@njit(cache=True)
def _run_ids(d, u, origin, max_range):
    """:func:`segment_runs` of the scan ``origin``, ``u``, ``d``, ``max_range``:
    a ray links to the next where both hit and their points are within the
    larger of their link gaps (:func:`_link_gap`); runs are numbered from the
    first hit whose link to its predecessor is broken (all one run when none is)."""
    n = d.shape[0]
    ids = np.full(n, -1, dtype=np.int64)
    hit = np.empty(n, dtype=np.bool_)
    for i in range(n):
        hit[i] = np.isfinite(d[i]) and d[i] < max_range
    dtheta = 2 * math.pi / max(n, 1)
    linked = np.zeros(n, dtype=np.bool_)
    every = True
    anyhit = False
    for i in range(n):
        if not hit[i]:
            continue
        anyhit = True
        j = (i + 1) % n
        if hit[j]:
            gx = (origin[0] + u[j, 0] * d[j]) - (origin[0] + u[i, 0] * d[i])
            gy = (origin[1] + u[j, 1] * d[j]) - (origin[1] + u[i, 1] * d[i])
            lg = max(max(0.25, 3.0 * d[i] * dtheta), max(0.25, 3.0 * d[j] * dtheta))
            linked[i] = np.hypot(gx, gy) <= lg
        every = every and linked[i]
    if not anyhit:
        return ids
    if every:  # one obstacle all round
        for i in range(n):
            if hit[i]:
                ids[i] = 0
        return ids
    start = 0
    for i in range(n):
        if hit[i] and not linked[(i - 1) % n]:
            start = i
            break
    run = -1
    for k in range(n):
        i = (start + k) % n
        if hit[i]:
            if not linked[(i - 1) % n]:
                run += 1
            ids[i] = run
    return ids


def scan_obstacles(scan: Scan) -> tuple[np.ndarray, np.ndarray]:
    """``(points, groups)``: hit points and their obstacle run ids (for :class:`WorldView`)."""
    ids = segment_runs(scan)
    mask = ids >= 0
    return scan.points[mask], ids[mask]


@dataclass(frozen=True)
class Side:
    """One end of the obstacle run in front of the robot."""

    visible: bool  # the outline ends within range (rule (a)/(b)); else range-limited
    point: np.ndarray  # the last hit point towards that end
    ray: int  # index of that ray
    sense: int  # +1: the end reached by increasing ray index (counter-clockwise), -1 clockwise


def _side(scan: Scan, ids: np.ndarray, i0: int, sense: int) -> Side:
    n = len(ids)
    run = ids[i0]
    i = i0
    for _ in range(n):
        j = (i + sense) % n
        if ids[j] != run:
            break
        i = j
    pts = scan.points
    last = pts[i]
    j = (i + sense) % n
    if ids[j] == run:  # wrapped all round: no end at all
        return Side(False, last, i, sense)
    # Would the outline, continued straight past the last hit, still be seen by
    # the next ray within range? Then its end is real (an edge in range);
    # otherwise the run stopped only because the wall ran out of range.
    prev = pts[(i - sense) % n] if ids[(i - sense) % n] == run else None
    if prev is None:
        return Side(scan.distances[i] < 0.9 * scan.max_range, last, i, sense)
    tdir = last - prev
    u = scan.directions[j]
    denom = u[0] * tdir[1] - u[1] * tdir[0]
    if abs(denom) < 1e-12:
        return Side(False, last, i, sense)
    rel = last - scan.origin
    s = (rel[0] * tdir[1] - rel[1] * tdir[0]) / denom  # range of the continued outline on ray j
    visible = bool(0 < s < 0.95 * scan.max_range and not (scan.distances[j] <= s * 1.05))
    return Side(visible, last, i, sense)


def front_ray(scan: Scan, heading: np.ndarray) -> int:
    """The ray that hits and points closest to ``heading`` (the blocking obstacle's ray)."""
    h = np.asarray(heading, float)
    h = h / (np.linalg.norm(h) or 1.0)
    cos = scan.directions @ h
    cos = np.where(scan.hit, cos, -np.inf)
    return int(np.argmax(cos))


def visible_sides(scan: Scan, heading: np.ndarray) -> tuple[Side, Side] | None:
    """Both ends (clockwise, counter-clockwise) of the obstacle run that blocks ``heading``."""
    if not scan.hit.any():
        return None
    ids = segment_runs(scan)
    i0 = front_ray(scan, heading)
    return _side(scan, ids, i0, -1), _side(scan, ids, i0, +1)


def filled_gaps(scan: Scan, spacing: float, longest: float) -> np.ndarray:
    """Points every ``spacing`` (m) between neighbouring hits of one obstacle run
    (:func:`segment_runs`) at most ``longest`` apart: the wall between two rays,
    which no ray passed through (the hits alone leave gaps on a wall seen
    obliquely or far away, up to ``range * 2 pi / rays / sin(angle)`` wide)."""
    ids = segment_runs(scan)
    if len(ids) < 2:
        return np.zeros((0, 2))
    return _fill(scan.points, ids, float(spacing), float(longest))


@njit(cache=True)
def _fill(pts, ids, spacing, longest):
    """:func:`filled_gaps` of the hit points ``pts`` and their run ``ids``: from
    each hit towards the next of its run, ``ceil(gap / spacing) - 1`` points at
    equal fractions of the gap, for gaps over ``spacing`` and at most ``longest``."""
    n = ids.shape[0]
    total = 0
    for i in range(n):
        total += max(0, _gap_pieces(pts, ids, i, spacing, longest) - 1)
    out = np.empty((total, 2))
    m = 0
    for i in range(n):
        j = (i + 1) % n
        k = _gap_pieces(pts, ids, i, spacing, longest)
        for s in range(1, k):
            t = s / k
            out[m, 0] = pts[i, 0] + (pts[j, 0] - pts[i, 0]) * t
            out[m, 1] = pts[i, 1] + (pts[j, 1] - pts[i, 1]) * t
            m += 1
    return out


@njit(cache=True, inline="always")
def _gap_pieces(pts, ids, i, spacing, longest):
    """Into how many pieces of at most ``spacing`` :func:`_fill` cuts the gap from
    hit ``i`` to the next (0: not filled, another run or no gap to fill)."""
    j = (i + 1) % ids.shape[0]
    if ids[i] < 0 or ids[i] != ids[j]:
        return 0
    g = np.hypot(pts[j, 0] - pts[i, 0], pts[j, 1] - pts[i, 1])
    if g > spacing and g <= longest:
        return int(np.ceil(g / spacing))
    return 0


#: Cell keys of ``ObstacleMemory(evidence=True)``: cell indices shifted and packed in one int.
_KEY_OFFSET = 10_000_000
_KEY_SPAN = 2 * _KEY_OFFSET

#: ``ObstacleMemory(evidence=True)``: passes of a ray that forget a remembered point ...
PASSES_TO_FORGET = 2
#: ... and the widest gap (m) between neighbouring hits of one run taken as wall.
FILL_GAP = 0.6


#: Points of one obstacle: linked within this distance (m), :meth:`ObstacleMemory.groups`.
GROUP_LINK = 0.3

#: ``ObstacleMemory(evidence=True)``: a ray within this angle (degrees) of the
#: wall through a remembered point grazes that wall, and does not forget the point.
GRAZING_DEG = 25.0


@njit(cache=True)
def _grazing(pts, idx, u, cell):
    """Per point ``pts[idx]``: whether the ray direction ``u`` runs along the wall
    through it (its neighbours within 3 cells give the wall's direction, the
    principal axis of their offsets; a point with fewer than two is no wall). A
    ray that meets a face at a small angle passes within half a cell of the
    face's points before the one it hits."""
    out = np.zeros(idx.shape[0], dtype=np.bool_)
    r2 = (3.0 * cell) ** 2
    limit = math.sin(math.radians(GRAZING_DEG))
    for a in range(idx.shape[0]):
        px = pts[idx[a], 0]
        py = pts[idx[a], 1]
        sxx = syy = sxy = 0.0
        count = 0
        for b in range(pts.shape[0]):
            dx = pts[b, 0] - px
            dy = pts[b, 1] - py
            if dx * dx + dy * dy <= r2:
                sxx += dx * dx
                syy += dy * dy
                sxy += dx * dy
                count += 1
        if count >= 3:
            theta = 0.5 * math.atan2(2.0 * sxy, sxx - syy)  # the principal axis
            out[a] = abs(u[a, 0] * math.sin(theta) - u[a, 1] * math.cos(theta)) < limit
    return out


class ObstacleMemory:
    """Hit points remembered on a grid of ``cell`` metres, at most one per cell.

    Each update first forgets every remembered point that a ray of the new scan
    passed through (the ray reads farther than the point), then adds the new
    hits. Static obstacles stay; moving ones are forgotten once seen elsewhere.

    ``evidence=True`` (rules ``"ours"``) remembers walls more firmly: a point is
    forgotten only by a ray that passed it head-on -- not by one grazing the wall
    through it (:func:`_grazing`), which reads far beyond the wall points beside
    its hit -- and only after :data:`PASSES_TO_FORGET` such passes without a hit
    in between; and the wall between neighbouring hits of one obstacle run is
    remembered too (:func:`filled_gaps`, up to :data:`FILL_GAP` m), so that a wall
    seen from afar does not show the gaps between its rays as doors. A cell keeps
    the point it was first given: a wall seen again leaves the memory as it
    was, so the map seen so far -- and the search on it
    (:mod:`apf_mujoco.planning.search_update`) and the point groups
    (:meth:`groups`) -- change only where something new is seen, not at every
    wall in view at every step. (A filled-in point on a flat face is on it; one
    across a corner is forgotten by the rays that pass it.)
    """

    def __init__(self, cell: float = 0.1, *, evidence: bool = False) -> None:
        self.cell = cell
        self.evidence = evidence
        self._cells: dict[tuple[int, int], tuple[float, float]] = {}
        self._arr: np.ndarray | None = None
        # evidence=True: the points by cell key (ascending), their pass counts
        self._keys = np.zeros(0, dtype=np.int64)
        self._xy = np.zeros((0, 2))
        self._count = np.zeros(0, dtype=np.int64)
        # the union-find of the points linked at GROUP_LINK (None: to be made anew)
        self._parent: np.ndarray | None = np.zeros(0, dtype=np.int64)

    def __len__(self) -> int:
        return len(self._keys) if self.evidence else len(self._cells)

    @property
    def points(self) -> np.ndarray:
        """The remembered points, (n, 2)."""
        if self.evidence:
            return self._xy
        if self._arr is None:
            self._arr = np.array(list(self._cells.values()), dtype=float).reshape(-1, 2)
        return self._arr

    def points_near(self, center: np.ndarray, reach: float) -> np.ndarray:
        """The remembered points within the square of half-side ``reach`` round
        ``center`` (m), (k, 2): with ``evidence=True`` found by the cell keys
        (one sorted range per row of cells), not by a pass over every point."""
        c = np.asarray(center, dtype=float).reshape(2)
        if not self.evidence:
            pts = self.points
            off = np.abs(pts - c)
            return pts[(off[:, 0] <= reach) & (off[:, 1] <= reach)]
        if len(self._keys) == 0:
            return np.zeros((0, 2))
        lo = np.floor((c - reach) / self.cell).astype(np.int64) + _KEY_OFFSET
        hi = np.floor((c + reach) / self.cell).astype(np.int64) + _KEY_OFFSET
        rows = np.arange(lo[0], hi[0] + 1, dtype=np.int64) * _KEY_SPAN
        first = np.searchsorted(self._keys, rows + lo[1], side="left")
        last = np.searchsorted(self._keys, rows + hi[1], side="right")
        take = np.flatnonzero(last > first)
        if len(take) == 0:
            return np.zeros((0, 2))
        idx = np.concatenate([np.arange(first[i], last[i]) for i in take])
        pts = self._xy[idx]
        off = np.abs(pts - c)
        return pts[(off[:, 0] <= reach) & (off[:, 1] <= reach)]

    def update(self, scan: Scan, keep: np.ndarray | None = None) -> None:
        """Forget what the rays of ``scan`` passed through, then remember its hits
        (``evidence=True``: only the hits of rays ``keep`` selects, when given)."""
        if self.evidence:
            self._update_with_evidence(scan, keep)
            return
        pts = self.points
        n = len(scan.distances)
        if len(pts):
            rel = pts - scan.origin
            rng = np.hypot(rel[:, 0], rel[:, 1])
            ang = np.arctan2(rel[:, 1], rel[:, 0])
            a0 = math.atan2(scan.directions[0, 1], scan.directions[0, 0])
            k = np.round((ang - a0) / (2 * np.pi / n)).astype(int) % n
            reading = np.where(scan.hit, scan.distances, np.inf)[k]
            # angular misalignment of a point off the ray axis is at most half a ray
            half = rng * math.sin(math.pi / n)
            passed = (rng < scan.max_range) & (reading > rng + self.cell + half)
            if passed.any():
                keys = list(self._cells.keys())
                for idx in np.flatnonzero(passed):
                    del self._cells[keys[idx]]
        hits = scan.points[scan.hit]
        for x, y in hits:
            self._cells[(math.floor(x / self.cell), math.floor(y / self.cell))] = (x, y)
        self._arr = None

    def _update_with_evidence(self, scan: Scan, keep: np.ndarray | None) -> None:
        n = len(scan.distances)
        # only points in range can be passed, and only their neighbours within 3
        # cells tell their wall's direction: a box round the robot holds both
        half_max = max(0.5 * self.cell, scan.max_range * math.sin(math.pi / n))
        box = scan.max_range + half_max + 4.0 * self.cell
        off = np.abs(self._xy - scan.origin)
        near = np.flatnonzero((off[:, 0] <= box) & (off[:, 1] <= box))
        pts = self._xy[near]
        if len(pts):
            rel = pts - scan.origin
            ang = np.arctan2(rel[:, 1], rel[:, 0])
            a0 = math.atan2(scan.directions[0, 1], scan.directions[0, 0])
            k = np.round((ang - a0) / (2 * np.pi / n)).astype(int) % n
            u = scan.directions[k]
            along = (rel * u).sum(axis=1)
            lateral = np.abs(rel[:, 0] * u[:, 1] - rel[:, 1] * u[:, 0])
            reading = np.where(scan.hit, scan.distances, np.inf)[k]
            # off the nearest ray by at most half the rays' spacing (or cell)
            half = np.maximum(0.5 * self.cell, along * math.sin(math.pi / n))
            passed = (
                (along > 0)
                & (along < scan.max_range)
                & (lateral <= half)
                & (reading > along + self.cell)
            )
            if passed.any():
                idx = np.flatnonzero(passed)
                idx = near[idx[~_grazing(pts, idx, u[idx], self.cell)]]
                self._count[idx] -= 1
                alive = self._count > 0
                if not alive.all():
                    self._keys, self._xy = self._keys[alive], self._xy[alive]
                    self._count = self._count[alive]
                    self._parent = None  # a link may be gone
        if keep is not None:  # remember only the hits of the rays kept
            d = np.where(np.asarray(keep, dtype=bool), scan.distances, np.inf)
            scan = Scan(scan.origin, scan.directions, d, scan.max_range)
        new = scan.points[scan.hit]
        fill = filled_gaps(scan, self.cell, FILL_GAP)
        if len(fill):  # hits last: in a cell with both, the hit is kept
            new = np.vstack([fill, new])
        if len(new) == 0:
            return
        keys = self._cell_keys(new)
        # one point per cell: the last of this scan's
        last = len(keys) - 1 - np.unique(keys[::-1], return_index=True)[1]
        keys, new = keys[last], new[last]
        at = np.searchsorted(self._keys, keys)
        old = np.zeros(len(keys), dtype=bool)
        if len(self._keys):
            old = (at < len(self._keys)) & (self._keys[np.minimum(at, len(self._keys) - 1)] == keys)
        o = at[old]  # a cell keeps its point: a wall seen again stays where it was
        self._count[o] = np.minimum(self._count[o] + 1, PASSES_TO_FORGET)
        fresh = ~old
        if fresh.any():
            ins = at[fresh]
            self._keys = np.insert(self._keys, ins, keys[fresh])
            self._xy = np.insert(self._xy, ins, new[fresh], axis=0)
            self._count = np.insert(self._count, ins, PASSES_TO_FORGET)
            self._join_inserted(ins)

    def _join_inserted(self, ins: np.ndarray) -> None:
        """The union-find moved on to the points inserted before the old indices
        ``ins`` (ascending, as :func:`numpy.insert` takes them): the old points
        renumbered (their order kept, so a root stays its tree's lowest index),
        each new one joined to the points within :data:`GROUP_LINK` of it. Only
        points added: the components are those of all the points made anew."""
        if self._parent is None:
            return
        n_old = len(self._parent)
        moved = np.arange(n_old) + np.searchsorted(ins, np.arange(n_old), side="right")
        new = ins + np.arange(len(ins))
        parent = np.empty(len(self._keys), dtype=np.int64)
        parent[moved] = moved[self._parent]
        parent[new] = new
        reach = int(GROUP_LINK / self.cell) + 2
        _join_new_points(self._keys, self._xy, parent, new, GROUP_LINK, reach, _KEY_SPAN)
        self._parent = parent

    def _cell_keys(self, xy: np.ndarray) -> np.ndarray:
        """One integer per memory cell (row-major; worlds up to 1e7 cells a side)."""
        i = np.floor(xy[:, 0] / self.cell).astype(np.int64)
        j = np.floor(xy[:, 1] / self.cell).astype(np.int64)
        return (i + _KEY_OFFSET) * _KEY_SPAN + (j + _KEY_OFFSET)

    def groups(self, link: float = GROUP_LINK) -> np.ndarray:
        """Obstacle id per remembered point: connected components at distance ``link``.

        Two points are linked when ``dx*dx + dy*dy <= link*link``; components are
        numbered 0, 1, ... in the order of their lowest point index (the labelling
        of ``scipy.sparse.csgraph.connected_components``, which this replaced).
        """
        pts = self.points
        if len(pts) == 0:
            return np.zeros(0, dtype=np.int64)
        if not link > 0:
            i, j = _linked_pairs(pts, link)
            return _component_labels(len(pts), i, j)
        if self.evidence and link == GROUP_LINK:  # kept step to step, points added
            if self._parent is None:
                self._parent = _grid_parents(pts, float(link))
            return _root_labels(self._parent)
        return _grid_components(pts, float(link))


#: A cell and the 4 neighbours after it (column, row): every pair of
#: neighbouring cells is one cell and one of its 4.
_FORWARD = np.array([(0, 0), (0, 1), (1, -1), (1, 0), (1, 1)], dtype=np.int64)


@njit(cache=True)
def _grid_components(pts, link):
    """Connected components of ``pts`` linked at squared distance ``<= link**2``,
    numbered in the order of their lowest point index: what
    :func:`_linked_pairs` and :func:`_component_labels` give (their reference),
    with a hash of ``link``-wide cells (a point's links are in the 3 x 3 cells
    round its own: each pair of cells is looked at once, from the first) and a
    union-find whose roots are the lowest indices (:func:`_grid_parents`)."""
    return _root_labels(_grid_parents(pts, link))


@njit(cache=True, inline="always")
def _join(parent, p, q):
    """Union of the trees of ``p`` and ``q``: the higher root under the lower."""
    rp = p
    while parent[rp] != rp:
        rp = parent[rp]
    rq = q
    while parent[rq] != rq:
        rq = parent[rq]
    if rp < rq:
        parent[rq] = rp
    elif rq < rp:
        parent[rp] = rq


@njit(cache=True)
def _root_labels(parent):
    """Point each node of the union-find ``parent`` (roots: the lowest index of
    their tree) at its root, in place, and number the trees in the order of
    their roots."""
    n = parent.shape[0]
    labels = np.empty(n, dtype=np.int64)
    m = 0
    for p in range(n):  # a root is its component's lowest index: number them in order
        r = p
        while parent[r] != r:
            r = parent[r]
        parent[p] = r
        if r == p:
            labels[p] = m
            m += 1
        else:
            labels[p] = labels[r]
    return labels


@njit(cache=True)
def _grid_parents(pts, link):
    """The union-find of :func:`_grid_components` (roots: lowest indices)."""
    n = pts.shape[0]
    cx = np.empty(n, dtype=np.int64)
    cy = np.empty(n, dtype=np.int64)
    x0 = pts[:, 0].min()
    y0 = pts[:, 1].min()
    for p in range(n):
        cx[p] = math.floor((pts[p, 0] - x0) / link)
        cy[p] = math.floor((pts[p, 1] - y0) / link)
    span = cy.max() + 3
    key = (cx + 1) * span + (cy + 1)
    cols = cx.max() + 3
    dense = cols * span <= max(8 * n, 1 << 20)
    if dense:  # the points of each cell by a counting sort, looked up directly
        first, order = _csr(cy + 1, cy + 1, cx + 1, cx + 1, span, cols)
        sk = key[:0]
    else:  # a sparse spread: sorted keys, searched
        order = np.argsort(key, kind="mergesort")
        sk = key[order]
        first = key[:0]
    parent = np.arange(n)
    L2 = link * link
    for p in range(n):
        for s in range(5):  # its own cell and the 4 after it: each pair of cells once
            di, dj = _FORWARD[s]
            k = (cx[p] + 1 + di) * span + (cy[p] + 1 + dj)
            if dense:
                a = first[k]
                end = first[k + 1]
            else:
                a = np.searchsorted(sk, k)
                end = a
                while end < n and sk[end] == k:
                    end += 1
            while a < end:
                q = order[a]
                a += 1
                if s == 0 and q <= p:  # in its own cell, each pair once
                    continue
                dx = pts[p, 0] - pts[q, 0]
                dy = pts[p, 1] - pts[q, 1]
                if dx * dx + dy * dy <= L2:
                    _join(parent, p, q)
    return parent


@njit(cache=True)
def _join_new_points(keys, xy, parent, new, link, reach, span):
    """Join each point ``new[k]`` of a memory (cell ``keys`` ascending, points
    ``xy``) to every point within ``link`` of it in ``parent``: those lie in
    the cells ``reach`` columns and rows round its own, one range of keys per
    column (``span``: the key step from one column to the next)."""
    L2 = link * link
    for k in range(new.shape[0]):
        p = new[k]
        key = keys[p]
        for di in range(-reach, reach + 1):
            lo = key + di * span - reach
            a = np.searchsorted(keys, lo)
            while a < keys.shape[0] and keys[a] <= lo + 2 * reach:
                if a != p:
                    dx = xy[p, 0] - xy[a, 0]
                    dy = xy[p, 1] - xy[a, 1]
                    if dx * dx + dy * dy <= L2:
                        _join(parent, p, a)
                a += 1


def _linked_pairs(pts: np.ndarray, link: float) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs ``i < j`` with squared distance at most ``link**2``.

    Shapely's STRtree proposes the points in a square a little larger than
    ``2 link`` around each point (an envelope query: any GEOS version, no
    rounded square roots); the exact test is the squared distance.
    """
    import shapely

    tree = shapely.STRtree(shapely.points(pts))
    r = link * (1.0 + 1e-9)
    x, y = pts[:, 0], pts[:, 1]
    i, j = tree.query(shapely.box(x - r, y - r, x + r, y + r))
    keep = i < j
    i, j = i[keep], j[keep]
    d = pts[i] - pts[j]
    close = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] <= link * link
    return i[close], j[close]


def _component_labels(n: int, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Connected components of the graph on ``n`` nodes with edges ``(i, j)``.

    A union-find in rounds: every edge joining two trees hooks the root with the
    higher index under the lower one, then paths are compressed until each node
    points at its root. Roots only ever move to lower indices, so a component's
    root is its lowest index, and the components are numbered in that order.
    """
    parent = np.arange(n, dtype=np.int64)
    while True:
        ri, rj = parent[i], parent[j]
        join = ri != rj
        if not join.any():
            break
        np.minimum.at(parent, np.maximum(ri[join], rj[join]), np.minimum(ri[join], rj[join]))
        while True:
            up = parent[parent]
            if np.array_equal(up, parent):
                break
            parent = up
    _, labels = np.unique(parent, return_inverse=True)
    return labels.astype(np.int64).reshape(n)


def simulate_scan(
    origin,
    shapes,
    max_range: float,
    n_rays: int,
    *,
    world_size: tuple[float, float] | None = None,
    yaw: float = 0.0,
) -> Scan:
    """An ideal ring scan against known shapes (boxes, cylinders, the border).

    The geometric twin of MuJoCo's rangefinders, for tests and benchmarks of
    the planning core without a simulator.
    """
    from apf_mujoco.planning.scenario import Cylinder

    o = np.asarray(origin, dtype=float)
    u = ring_directions(n_rays, yaw)
    best = np.full(n_rays, np.inf)
    for s in shapes:
        c = np.asarray(s.center, dtype=float)
        if isinstance(s, Cylinder):
            m = o - c
            b = u @ m
            disc = b * b - (m @ m - s.radius**2)
            t = -b - np.sqrt(np.where(disc >= 0, disc, np.nan))
            t = np.where((disc >= 0) & (t >= 0), t, np.inf)
        else:  # slab test in the box frame
            cy, sy = math.cos(s.yaw), math.sin(s.yaw)
            R = np.array([[cy, sy], [-sy, cy]])
            lo = R @ (o - c)
            lu = u @ R.T
            h = np.array(s.size) / 2
            with np.errstate(divide="ignore", invalid="ignore"):
                t1 = (-h - lo) / lu
                t2 = (h - lo) / lu
            tmin = np.nanmax(np.minimum(t1, t2), axis=1)
            tmax = np.nanmin(np.maximum(t1, t2), axis=1)
            t = np.where((tmax >= np.maximum(tmin, 0)), np.maximum(tmin, 0), np.inf)
        best = np.minimum(best, t)
    if world_size is not None:
        W, H = world_size
        with np.errstate(divide="ignore", invalid="ignore"):
            tx = np.where(
                u[:, 0] > 0, (W - o[0]) / u[:, 0], np.where(u[:, 0] < 0, -o[0] / u[:, 0], np.inf)
            )
            ty = np.where(
                u[:, 1] > 0, (H - o[1]) / u[:, 1], np.where(u[:, 1] < 0, -o[1] / u[:, 1], np.inf)
            )
        best = np.minimum(best, np.minimum(tx, ty))
    best = np.where(best <= max_range, best, np.inf)
    return Scan(o, u, best, max_range)
