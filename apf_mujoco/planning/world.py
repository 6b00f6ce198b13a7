"""The planner's view of the world: what it knows of the obstacles.

A :class:`WorldView` is all the planning core ever sees -- never a MuJoCo
model. It holds known shapes (boxes, circles, the border) and/or sensed points,
packed for the compiled queries of :mod:`apf_mujoco.planning.geometry`, and lazily the
shapely polygons of the free configuration space used by wall-following
(Section 3.3, Fig. 7) and by the reachability check.

Knowledge levels (paper Sections 4.4-4.6, SCENARIO.md):

* ``known``   -- every static obstacle and the moving ones (at the current time);
* ``partial`` -- the static obstacles; moving ones only as sensed points;
* ``unknown`` -- only sensed points (the view holds no obstacle geometry at all).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Point, Polygon, box

from apf_mujoco.planning.geometry import (
    KernelWorld,
    clearance,
    kernel_world,
    path_clearances,
    point_clearances,
    segment_clearance,
)
from apf_mujoco.planning.scenario import Box, Case, Cylinder, Scenario

#: Segments used per quarter circle when a circle is turned into a polygon.
CIRCLE_QUAD_SEGS = 16
#: The ``cap`` of :meth:`WorldView.path_clearances` for a caller that reads only
#: the sign (a path entering or touching an obstacle): any positive cap gives
#: the same sign, and a small one stops each query at the cells next to it.
SIGN_CAP = 1e-3


def _pack_boxes(boxes: Sequence[Box]) -> np.ndarray:
    out = np.empty((len(boxes), 6))
    for i, b in enumerate(boxes):
        out[i] = (
            b.center[0],
            b.center[1],
            b.size[0] / 2,
            b.size[1] / 2,
            math.cos(b.yaw),
            math.sin(b.yaw),
        )
    return out


def _pack_circles(circles: Sequence[Cylinder]) -> np.ndarray:
    out = np.empty((len(circles), 3))
    for i, c in enumerate(circles):
        out[i] = (c.center[0], c.center[1], c.radius)
    return out


#: Packed shapes of recent views, by the identity of their (immutable) tuples: a
#: replanner makes a view per control step with the same shapes and new points,
#: and the kernels' index of those shapes is then reused too.
_PACKED: OrderedDict = OrderedDict()
_PACKED_KEPT = 16


def _packed_shapes(
    boxes: Sequence[Box], circles: Sequence[Cylinder]
) -> tuple[np.ndarray, np.ndarray]:
    """``(_pack_boxes(boxes), _pack_circles(circles))``, the same arrays for the
    same tuples (recent ones are kept)."""
    cacheable = type(boxes) is tuple and type(circles) is tuple
    key = (id(boxes), id(circles))
    if cacheable:
        hit = _PACKED.get(key)
        if hit is not None and hit[0] is boxes and hit[1] is circles:
            _PACKED.move_to_end(key)
            return hit[2], hit[3]
    packed = _pack_boxes(boxes), _pack_circles(circles)
    if cacheable:
        _PACKED[key] = (boxes, circles, *packed)  # holding the tuples keeps their ids unique
        while len(_PACKED) > _PACKED_KEPT:
            _PACKED.popitem(last=False)
    return packed


def shape_polygon(shape: Box | Cylinder, grow: float = 0.0) -> Polygon:
    """Shapely polygon of an obstacle grown by ``grow`` (the C-space obstacle for ``grow=r``)."""
    if isinstance(shape, Cylinder):
        return Point(shape.center).buffer(shape.radius + grow, quad_segs=CIRCLE_QUAD_SEGS)
    poly = Polygon(shape.corners())
    return poly.buffer(grow, quad_segs=CIRCLE_QUAD_SEGS) if grow > 0 else poly


@dataclass(frozen=True, eq=False)
class WorldView:
    """Obstacles as the planner knows them; immutable.

    ``boxes``/``circles`` are the known shapes, ``points`` sensed obstacle
    points with one obstacle id per point in ``groups``. ``border`` says the
    world border is a known wall.
    """

    size: tuple[float, float]
    robot_radius: float
    boxes: tuple[Box, ...] = ()
    circles: tuple[Cylinder, ...] = ()
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    groups: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    border: bool = True
    #: The packed form the compiled kernels take (:class:`~.geometry.KernelWorld`).
    kernel: KernelWorld = field(init=False, repr=False)
    #: Memoised derived geometry (free-space polygons per offset, and what
    #: :meth:`memo` hands out): computed once per view, never part of its value.
    _memo: dict = field(init=False, repr=False, default_factory=dict)

    def __post_init__(self) -> None:
        pts = np.ascontiguousarray(self.points, dtype=np.float64).reshape(-1, 2)
        grp = np.ascontiguousarray(self.groups, dtype=np.int64).reshape(-1)
        if len(grp) != len(pts):
            raise ValueError(f"groups has {len(grp)} entries for {len(pts)} points")
        pts.setflags(write=False)
        grp.setflags(write=False)
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "groups", grp)
        boxes, circles = _packed_shapes(self.boxes, self.circles)
        kernel = kernel_world(
            boxes,
            circles,
            pts,
            grp,
            self.size,
            self.border,
            self.robot_radius,
        )
        object.__setattr__(self, "kernel", kernel)

    @property
    def n_groups(self) -> int:
        """Number of sensed obstacles (point groups)."""
        return self.kernel.n_groups

    def memo(self, name: str) -> dict:
        """A named memo table of this view, for geometry derived from it
        (e.g. the shortest-path environments of :mod:`apf_mujoco.bench`)."""
        return self._memo.setdefault(name, {})

    # -- construction -----------------------------------------------------
    @classmethod
    def from_shapes(
        cls,
        size: tuple[float, float],
        robot_radius: float,
        shapes: Iterable[Box | Cylinder],
        *,
        border: bool = True,
    ) -> WorldView:
        shapes = tuple(shapes)
        return cls(
            size=size,
            robot_radius=robot_radius,
            boxes=tuple(s for s in shapes if isinstance(s, Box)),
            circles=tuple(s for s in shapes if isinstance(s, Cylinder)),
            border=border,
        )

    @classmethod
    def for_case(cls, scenario: Scenario, case: Case, t: float = 0.0) -> WorldView:
        """The a-priori view for a case's knowledge level (before any sensing).

        Views without moving shapes are cached per scenario and knowledge level,
        so the free-space polygons built for wall-following are built once.
        """
        if case.knowledge != "known" or not scenario.moving_obstacles:
            return _static_view(scenario, case.knowledge)
        return cls._build(scenario, case.knowledge, t)

    @classmethod
    def _build(cls, scenario: Scenario, knowledge: str, t: float) -> WorldView:
        shapes: list[Box | Cylinder] = []
        if knowledge in ("known", "partial"):
            shapes.extend(scenario.obstacles)
        if knowledge == "known":
            shapes.extend(m.shape_at(t) for m in scenario.moving_obstacles)
        # The world border is part of the map in known/partial worlds; in an
        # unknown world the robot only knows the extent of the arena.
        return cls.from_shapes(
            scenario.world_size,
            scenario.robot.radius,
            shapes,
            border=knowledge != "unknown",
        )

    def with_points(self, points: np.ndarray, groups: np.ndarray) -> WorldView:
        """The same known shapes plus sensed points (replacing earlier ones)."""
        return WorldView(
            self.size, self.robot_radius, self.boxes, self.circles, points, groups, self.border
        )

    # -- queries (compiled) -----------------------------------------------
    @property
    def has_geometry(self) -> bool:
        """True when the view holds any obstacle shape (not only sensed points)."""
        return bool(self.boxes or self.circles)

    def clearance(self, q: Sequence[float]) -> float:
        """C-space clearance of the robot centre at ``q`` (negative: collision)."""
        return float(clearance(float(q[0]), float(q[1]), self.kernel))

    def clearances(self, pts: np.ndarray) -> np.ndarray:
        """C-space clearance of each of ``pts`` (n, 2)."""
        return point_clearances(np.ascontiguousarray(pts, dtype=np.float64), self.kernel)

    def segment_clearance(self, a: Sequence[float], b: Sequence[float]) -> float:
        """Least C-space clearance along the segment ``a``-``b``."""
        return float(
            segment_clearance(float(a[0]), float(a[1]), float(b[0]), float(b[1]), self.kernel)
        )

    def path_clearances(self, path: np.ndarray, cap: float = math.inf) -> np.ndarray:
        """Least C-space clearance of every segment of the polyline ``path`` (n, 2),
        each at most ``cap`` (exactly ``min(clearance, cap)``, and cheaper)."""
        p = np.ascontiguousarray(path, dtype=np.float64)
        return path_clearances(p, self.kernel, float(cap))

    # -- polygons (shapely) -------------------------------------------------
    def obstacle_polygons(self, grow: float) -> list[Polygon]:
        """The obstacles grown by ``grow`` (boxes, circles, then sensed points):
        :func:`shape_polygon` of each shape, built all at once from the packed
        arrays (the same corners, to the bit, as :meth:`Box.corners`)."""
        polys: list[Polygon] = []
        if len(self.boxes):
            b = self.kernel.boxes
            hx, hy, c, s = b[:, 2:3], b[:, 3:4], b[:, 4:5], b[:, 5:6]
            lx = np.hstack([-hx, hx, hx, -hx])  # Box.corners: from local (-x, -y), CCW
            ly = np.hstack([-hy, -hy, hy, hy])
            xy = np.stack([b[:, 0:1] + c * lx - s * ly, b[:, 1:2] + s * lx + c * ly], axis=-1)
            rect = shapely.polygons(xy)
            if grow > 0:
                rect = shapely.buffer(rect, grow, quad_segs=CIRCLE_QUAD_SEGS)
            polys.extend(rect.tolist())
        if len(self.circles):
            k = self.kernel.circles
            discs = shapely.buffer(
                shapely.points(k[:, :2]), k[:, 2] + grow, quad_segs=CIRCLE_QUAD_SEGS
            )
            polys.extend(discs.tolist())
        if len(self.points):
            polys.extend(shapely.buffer(shapely.points(self.points), grow, quad_segs=4))
        return polys

    def free_space(self, offset: float = 0.0, *, merge: str = "cascaded") -> Polygon | MultiPolygon:
        """Free C-space shrunk by ``offset``: centres with clearance >= ``offset``.

        Touching or overlapping obstacles merge into one, so a U made of three
        boxes is a single obstacle here (needed by wall-following). ``merge``
        (:data:`MERGES`) says how: ``"cascaded"``, one ``shapely.union_all`` of
        every grown obstacle (the geometry the paper's rules were fixed with);
        ``"components"``, a union per group of touching obstacles (found with an
        STRtree), 3-4 x faster with thousands of obstacles -- the same region,
        with its vertices rounded differently where grown obstacles cross
        (:func:`merge_for` picks it by the rule set).
        """
        if merge not in MERGES:
            raise ValueError(f"merge must be one of {', '.join(MERGES)}, got {merge!r}")
        return self._free_space(round(float(offset), 9), merge)

    def _free_space(self, offset: float, merge: str) -> Polygon | MultiPolygon:
        cache = self.memo("free_space")
        key = offset if merge == "cascaded" else (offset, merge)
        if key not in cache:
            g = self.robot_radius + offset
            W, H = self.size
            if self.border:
                region = box(g, g, W - g, H - g)
            else:
                region = box(-1e3, -1e3, W + 1e3, H + 1e3)
            polys = self.obstacle_polygons(g)
            if not polys:
                free = region
            elif merge == "cascaded":
                free = region.difference(shapely.union_all(polys))
            else:
                free = region.difference(union_by_components(polys))
            cache[key] = free
        return cache[key]

    def component_of(self, q: Sequence[float], *, merge: str = "cascaded") -> Polygon | None:
        """The connected component of free C-space that contains ``q``."""
        free = self.free_space(0.0, merge=merge)
        p = Point(q)
        parts = free.geoms if isinstance(free, MultiPolygon) else [free]
        best, best_d = None, math.inf
        for part in parts:
            d = part.distance(p)
            if d < best_d:
                best, best_d = part, d
        return best if best_d <= 1e-9 else None

    def connected(self, a: Sequence[float], b: Sequence[float], *, merge: str = "cascaded") -> bool:
        """Whether ``a`` and ``b`` lie in the same component of free C-space."""
        comp = self.component_of(a, merge=merge)
        return comp is not None and comp.distance(Point(b)) <= 1e-9


def map_is_known(world: WorldView) -> bool:
    """A known map: obstacle shapes and the border, no sensed points."""
    return world.has_geometry and world.border and len(world.points) == 0


#: How :meth:`WorldView.free_space` merges the grown obstacles.
MERGES: tuple[str, ...] = ("cascaded", "components")


def merge_for(rules: str) -> str:
    """The free-space merge of a rule set (``Tuning.rules``): the paper's rules
    keep the cascaded union their results were fixed with; ours take the faster
    union by components."""
    return "cascaded" if rules == "paper" else "components"


def union_by_components(polys: Sequence[Polygon]) -> Polygon | MultiPolygon:
    """The union of ``polys``, merged group by group: an STRtree finds the pairs
    that touch, and each group of touching polygons is one ``union_all`` (a
    polygon alone is kept as it is). The groups do not touch, so their unions
    are the parts of one valid MultiPolygon."""
    arr = np.asarray(polys, dtype=object)
    n = len(arr)
    a, b = shapely.STRtree(arr).query(arr, predicate="intersects")
    parent = list(range(n))

    def root(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for i, j in zip(a.tolist(), b.tolist(), strict=True):
        if i < j:
            ri, rj = root(i), root(j)
            if ri != rj:
                parent[max(ri, rj)] = min(ri, rj)
    roots = np.fromiter((root(i) for i in range(n)), dtype=np.int64, count=n)
    order = np.argsort(roots, kind="stable")
    cuts = np.flatnonzero(np.diff(roots[order])) + 1
    parts: list[Polygon] = []
    for idx in np.split(order, cuts):
        merged = arr[idx[0]] if len(idx) == 1 else shapely.union_all(arr[idx])
        parts.extend(merged.geoms if isinstance(merged, MultiPolygon) else [merged])
    return parts[0] if len(parts) == 1 else MultiPolygon(parts)


def static_map(scenario: Scenario) -> WorldView:
    """The view of the static obstacles and the border (what a partial world
    knows; moving obstacles left out), cached per scenario."""
    return _static_view(scenario, "partial")


@lru_cache(maxsize=64)
def _static_view(scenario: Scenario, knowledge: str) -> WorldView:
    return WorldView._build(scenario, knowledge, 0.0)
