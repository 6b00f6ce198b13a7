"""The geodesic way to a goal: fields memoised per world view, pulled taut.

:func:`geodesic_field` gives the
:class:`~apf_mujoco.planning.geodesic_field.GeodesicField` of a goal (built
once per world view, on the grid's shared clearances and search arrays) and
decides how its searches run: kept to a corridor on big known maps
(:func:`uses_corridor`), in A*'s order on big seen maps
(:func:`uses_focused_search`); :func:`field_on` moves a seen map's search on
to the next view where the map changed. :func:`geodesic_way` follows the field from a
point to the goal and pulls the grid way taut on the exact geometry, so its
points are checked against the true obstacles, never against the grid. The
pull is ours, not the paper's RS: greedy chords as in Section 3.4, but a chord
may keep ``1 - tuning.rs_tolerance_fraction`` of the clearance the stretch it
replaces had (capped at ``D0``) where the paper's step 9 demands ``D0``.

``D0`` here is the preferred clearance of
:func:`~apf_mujoco.planning.inflation.preferred_clearance`: ``max(D0,
tuning.inflation)`` (the footprint's inflation margin; ``D0`` itself by default).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from apf_mujoco.planning import kernel_mode
from apf_mujoco.planning.corridor import CoarseGraph, coarse_graph
from apf_mujoco.planning.geodesic_field import GeodesicField
from apf_mujoco.planning.geodesic_grid import _PAD, _grid_shape, _near_cells, clearance_grid
from apf_mujoco.planning.inflation import preferred_clearance
from apf_mujoco.planning.regression_search import tolerant_regression_indices
from apf_mujoco.planning.scenario import Params, Tuning
from apf_mujoco.planning.search_arrays import _pool
from apf_mujoco.planning.seen_grid import SeenGrid, reserve_grid, static_clearances
from apf_mujoco.planning.world import WorldView


def _big_grid(world: WorldView, tuning: Tuning, cells: int) -> bool:
    """A grid of more than ``cells`` cells: there the searches are shaped for
    speed (a corridor on known maps, A*'s order on seen maps); smaller grids
    keep the plain search, and their ways."""
    _, nx, ny = _grid_shape(world, tuning)
    return nx * ny > cells


def uses_focused_search(world: WorldView, tuning: Tuning) -> bool:
    """Whether the geodesic searches of ``world`` run in A*'s order
    (:func:`~apf_mujoco.planning.focused_search._focused_search`): on big grids
    of views with sensed points (more than ``tuning.seen_map_focus_cells``)."""
    return len(world.points) > 0 and _big_grid(world, tuning, tuning.seen_map_focus_cells)


def uses_corridor(world: WorldView, tuning: Tuning) -> bool:
    """Whether the geodesic searches of ``world`` keep to a corridor
    (:mod:`apf_mujoco.planning.corridor`): on known maps whose grid has more
    than ``tuning.geodesic_corridor_cells`` cells, unless ``geodesic_corridor``
    is switched off."""
    if not tuning.enabled("geodesic_corridor") or len(world.points):
        return False
    return _big_grid(world, tuning, tuning.geodesic_corridor_cells)


def uses_tube(world: WorldView, tuning: Tuning) -> bool:
    """Whether a corridor search of ``world`` (:func:`uses_corridor`) keeps to the
    tube round the taut coarse way (mechanism ``corridor_tube``)."""
    return uses_corridor(world, tuning) and tuning.enabled("corridor_tube")


def map_graph(world: WorldView, params: Params, tuning: Tuning) -> CoarseGraph:
    """The coarse graph of ``world``'s geodesic grid (built once per view)."""
    h, _, _ = _grid_shape(world, tuning)
    D0 = preferred_clearance(params, tuning)
    margin = max(tuning.min_wall_offset, 0.0)
    key = (h, D0, margin, tuning.clearance_cost)
    memo = world.memo("coarse_graph")
    if key not in memo:
        clr = clearance_grid(world, h, D0)
        memo[key] = coarse_graph(clr, margin, _PAD, h, D0, tuning.clearance_cost)
    return memo[key]


def prepare_geodesic(world: WorldView, params: Params, tuning: Tuning) -> None:
    """Build the map's part of every geodesic search now: the grid's clearances
    and, where the searches keep to a corridor, its coarse graph."""
    h, _, _ = _grid_shape(world, tuning)
    D0 = preferred_clearance(params, tuning)
    _pool(clearance_grid(world, h, D0).size).reserve()
    kernel_mode.poll()
    if uses_corridor(world, tuning):
        map_graph(world, params, tuning)


def prepare_seen_map(world: WorldView, params: Params, tuning: Tuning) -> None:
    """Build before a sensed episode what its seen-map searches reuse: the search
    arrays of ``world``'s grid and the grid's static part (border and the shapes
    of ``world``, the map without sensed points: :func:`field_on`)."""
    h, nx, ny = _grid_shape(world, tuning)
    D0 = preferred_clearance(params, tuning)
    # the seen map's searches run in A*'s order once it holds points (uses_focused_search)
    _pool((ny + 2 * _PAD) * (nx + 2 * _PAD)).reserve(
        _big_grid(world, tuning, tuning.seen_map_focus_cells)
    )
    k = world.kernel
    static = static_clearances(k.boxes, k.circles, (k.width, k.height), k.radius, h, D0, _PAD)
    reserve_grid(static.shape)


def geodesic_field(
    world: WorldView, goal: Sequence[float], params: Params, tuning: Tuning
) -> GeodesicField | None:
    """The :class:`GeodesicField` to ``goal`` (memoised per world view), or
    ``None`` when no free cell sees the goal.

    A move costs its length times ``1 + tuning.clearance_cost * (D0 - c) / D0``
    where its clearance ``c`` is below ``D0``: the way keeps ``D0`` from the walls
    where that is cheap, and goes closer -- down to ``tuning.min_wall_offset`` --
    where keeping it would be a detour (gaps narrower than the robot plus ``2 D0``).
    (``D0``: :func:`~apf_mujoco.planning.inflation.preferred_clearance`, which
    ``tuning.inflation`` raises.)
    On large known maps (:func:`uses_corridor`) each search keeps to a corridor.
    """
    g = np.asarray(goal, dtype=np.float64)
    h, _, _ = _grid_shape(world, tuning)
    D0 = preferred_clearance(params, tuning)
    margin = max(tuning.min_wall_offset, 0.0)
    corridor, tube = uses_corridor(world, tuning), uses_tube(world, tuning)
    key = (float(g[0]), float(g[1]), h, D0, margin, tuning.clearance_cost, corridor, tube)
    memo = world.memo("geodesic")
    if key in memo:
        return memo[key]
    field = _new_field(world, g, params, tuning)
    memo[key] = field
    while len(memo) > _FIELDS_KEPT:  # small: the per-cell arrays are the pool's
        memo.pop(next(iter(memo)))
    return field


def _goal_reach(h: float, D0: float) -> float:
    """How far (m) from the goal the cells that see it are looked for."""
    return 2.5 * h + D0


def _goal_cells(world: WorldView, clr: np.ndarray, g: np.ndarray, h: float, D0: float,
                margin: float):  # fmt: skip
    """The free cells of the grid ``clr`` that see the goal ``g``, and their distances."""
    return _near_cells(
        float(g[0]), float(g[1]), _goal_reach(h, D0), clr, _PAD, margin, h, world.kernel, 0.0
    )


def _seeds(world: WorldView, g: np.ndarray, h: float, D0: float, margin: float):
    """The grid's clearances, and the free cells that see the goal ``g`` and their distances."""
    clr = clearance_grid(world, h, D0)
    return clr, *_goal_cells(world, clr, g, h, D0, margin)


def _new_field(
    world: WorldView, g: np.ndarray, params: Params, tuning: Tuning
) -> GeodesicField | None:
    h, _, _ = _grid_shape(world, tuning)
    D0 = preferred_clearance(params, tuning)
    margin = max(tuning.min_wall_offset, 0.0)
    clr, seeds, seed_d = _seeds(world, g, h, D0, margin)
    if not len(seeds):
        return None
    graph = map_graph(world, params, tuning) if uses_corridor(world, tuning) else None
    # big seen maps (mostly unseen, so open, space) in A*'s order
    return GeodesicField(
        g, h, margin, D0, tuning.clearance_cost, clr, seeds, seed_d, graph,
        _pool(clr.size), focused=uses_focused_search(world, tuning),
        tube=uses_tube(world, tuning),
    )  # fmt: skip


def field_on(
    view: WorldView,
    goal: Sequence[float],
    params: Params,
    tuning: Tuning,
    field: GeodesicField | None = None,
) -> GeodesicField | None:
    """The :class:`GeodesicField` of ``goal`` on the seen map ``view`` (sensed
    worlds): ``field``, a search of the same goal made by this function on an
    earlier view, moved onto ``view`` -- its grid patched where the sensed points
    changed (:class:`~apf_mujoco.planning.seen_grid.SeenGrid`) and its search kept
    where the change leaves it exact (:meth:`GeodesicField.rebase_cells`,
    :mod:`apf_mujoco.planning.search_update`); else a new one (not memoised on the
    view: it moves on with the map). ``None`` when no free cell sees the goal."""
    g = np.asarray(goal, dtype=np.float64)
    h, _, _ = _grid_shape(view, tuning)
    D0 = preferred_clearance(params, tuning)
    margin = max(tuning.min_wall_offset, 0.0)
    k = view.kernel
    grid = getattr(field, "seen_grid", None)
    same = (
        field is not None
        and isinstance(grid, SeenGrid)
        and not uses_corridor(view, tuning)
        and field.settings == (h, margin, D0, tuning.clearance_cost)
        and field.focused == uses_focused_search(view, tuning)
        and bool(np.array_equal(field.goal, g))
        and grid.fits(k.boxes, k.circles, (k.width, k.height), k.radius)
    )
    if not same:
        return _new_seen_field(view, g, params, tuning)
    assert field is not None and isinstance(grid, SeenGrid)
    cells, _ = grid.patch(k.points)
    # the cells that see the goal: as before where no point changed near it (what
    # sets the clearances of the cells within reach, and of the segments to them)
    near = _goal_reach(h, D0) + D0 + k.radius + h
    if grid.unchanged_near(float(g[0]), float(g[1]), near):
        seeds, seed_d = field.seeds
    else:
        seeds, seed_d = _goal_cells(view, grid.clr, g, h, D0, margin)
    if not len(seeds):
        return None
    field.rebase_cells(grid.clr, cells, seeds, seed_d)
    return field


def _new_seen_field(
    view: WorldView, g: np.ndarray, params: Params, tuning: Tuning
) -> GeodesicField | None:
    """A new field of ``g`` on ``view`` that :func:`field_on` can move on: its
    grid is a :class:`~apf_mujoco.planning.seen_grid.SeenGrid` of its own."""
    if uses_corridor(view, tuning):  # no sensed points: a known map's field
        return _new_field(view, g, params, tuning)
    h, _, _ = _grid_shape(view, tuning)
    D0 = preferred_clearance(params, tuning)
    margin = max(tuning.min_wall_offset, 0.0)
    k = view.kernel
    size = (k.width, k.height)
    # the map's static grid (prepared once) patched where the points are: the
    # grid built anew, to the bit, without computing every cell of the map
    static = static_clearances(k.boxes, k.circles, size, k.radius, h, D0, _PAD)
    grid = SeenGrid(static, np.zeros((0, 2)), k.boxes, k.circles, size, k.radius, h, D0, _PAD)
    grid.patch(k.points)
    clr = grid.clr
    seeds, seed_d = _goal_cells(view, clr, g, h, D0, margin)
    if not len(seeds):
        return None
    field = GeodesicField(
        g, h, margin, D0, tuning.clearance_cost, grid.clr, seeds, seed_d, None,
        _pool(clr.size), focused=uses_focused_search(view, tuning),
    )  # fmt: skip
    field.seen_grid = grid
    return field


#: Fields (goals) kept per world view.
_FIELDS_KEPT = 16


def geodesic_way(
    world: WorldView, q: Sequence[float], goal: Sequence[float], params: Params, tuning: Tuning
) -> np.ndarray | None:
    """The geodesic from ``q`` to ``goal`` as a taut polyline (its vertices where
    the way turns round a wall), or ``None`` when the grid does not connect them."""
    field = geodesic_field(world, goal, params, tuning)
    return None if field is None else way_on(field, world, q, params, tuning)


def way_on(
    field: GeodesicField, world: WorldView, q: Sequence[float], params: Params, tuning: Tuning
) -> np.ndarray | None:
    """:func:`geodesic_way` on ``field`` (its grid may be of an earlier view of
    the world than ``world``, on which the way is pulled taut): ``None`` when
    the grid does not connect ``q`` to the goal, or the field's work budget ran
    out first (then ``field.exhausted``)."""
    qa = np.asarray(q, dtype=np.float64)
    D0 = preferred_clearance(params, tuning)
    g = field.goal
    field.exhausted = False
    c = field.entry(world, qa)
    if c < 0:
        return None
    cells = field.cells_to_goal(c)
    pts = np.vstack([qa[None], field.centres(cells), g[None]])
    j, i = np.divmod(cells, field.shape[1])
    clr = np.concatenate([[world.clearance(qa)], field.clearance[j, i], [world.clearance(g)]])
    keep = 1.0 - tuning.rs_tolerance_fraction
    # greedy shortcuts of the grid way, with a tolerance (ours; RS, Section 3.4, keeps D0)
    return pts[tolerant_regression_indices(pts, clr, D0, keep, world.kernel)]
