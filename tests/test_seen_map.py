"""The map seen so far, without MuJoCo: the way on it, the memory behind it.

* :class:`SeenMapEscape` keeps its way while it stays clear and makes a new one
  where a new wall cuts it; unseen space is free; it hands back to the APF only
  on a straight line out of repulsion; a goal the seen points enclose is cut off.
* the geodesic grid of sensed points against a brute-force reference;
* ``ObstacleMemory(evidence=True)``: a ray grazing a wall does not forget it, a
  moved obstacle is forgotten, the wall between rays is filled in (and a door
  is not);
* the compiled point grouping and grazing test and the vectorised run labelling against plain
  Python references.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from apf_mujoco.planning import geodesic
from apf_mujoco.planning.perception import (
    FILL_GAP,
    GRAZING_DEG,
    ObstacleMemory,
    Scan,
    _component_labels,
    _grazing,
    _grid_components,
    _linked_pairs,
    filled_gaps,
    ring_directions,
    segment_runs,
    simulate_scan,
)
from apf_mujoco.planning.scenario import Box, Params, Tuning
from apf_mujoco.planning.seen_map import SeenMapEscape, standing_still
from apf_mujoco.planning.world import WorldView

SIZE = (10.0, 10.0)
R = 0.2


def _wall_points(a, b, spacing=0.05) -> np.ndarray:
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = max(2, math.ceil(np.hypot(*(b - a)) / spacing) + 1)
    return a + (b - a) * np.linspace(0.0, 1.0, n)[:, None]


def _view(*walls) -> WorldView:
    pts = np.vstack(walls) if walls else np.zeros((0, 2))
    return WorldView(SIZE, R, points=pts, groups=np.zeros(len(pts), dtype=np.int64), border=False)


# ------------------------------------------------------------------ the way


def test_unseen_space_is_free():
    esc = SeenMapEscape(Params(), Tuning())
    way = esc.way_from(_view(), np.array([1.0, 1.0]), np.array([8.0, 6.0]))
    assert way is not None and len(way) == 2
    assert np.allclose(way[-1], [8.0, 6.0])


def test_the_way_goes_round_the_seen_wall_and_is_kept_while_clear():
    wall = _wall_points((5.0, 2.0), (5.0, 8.0))
    view = _view(wall)
    esc = SeenMapEscape(Params(), Tuning())
    q, g = np.array([3.0, 5.0]), np.array([7.0, 5.0])
    way = esc.way_from(view, q, g)
    assert way is not None and len(way) >= 3
    assert view.path_clearances(way).min() > 0.0
    assert max(abs(way[:, 1] - 5.0)) >= 3.0 - 1e-6  # round an end of the wall
    made = esc.ways_made
    q2 = way[0] + 0.3 * (way[1] - way[0]) / np.hypot(*(way[1] - way[0]))
    kept = esc.way_from(view, q2, g)
    assert esc.ways_made == made, "a clear way is kept"
    assert np.allclose(kept[0], q2) and np.allclose(kept[1:], way[1:])
    # a wall seen across the way: a new way, clear of it
    across = _wall_points(way[1] - (1.0, 0.0), way[1] + (1.0, 0.0))
    view2 = _view(wall, across)
    new = esc.way_from(view2, q2, g)
    assert esc.ways_made == made + 1
    assert new is not None and view2.path_clearances(new).min() > 0.0
    # the goal moving makes a new way too
    esc.way_from(view2, q2, g + np.array([0.0, 0.5]))
    assert esc.ways_made == made + 2


def test_leaving_needs_a_straight_line_out_of_repulsion():
    p = Params()
    esc = SeenMapEscape(p, Tuning())
    g = np.array([8.0, 5.0])
    open_view = _view(_wall_points((5.0, 7.0), (5.0, 9.0)))
    straight = np.array([[2.0, 5.0], g])
    assert esc.may_leave(open_view, straight, g, np.zeros((0, 2)))
    assert not esc.may_leave(open_view, straight, g, np.array([[2.1, 5.0]]))  # near a leave point
    bent = np.array([[2.0, 5.0], [5.0, 6.0], g])
    assert not esc.may_leave(open_view, bent, g, np.zeros((0, 2)))
    # within rho0 of a seen wall: the APF would be pushed off the line
    grazing = _view(_wall_points((4.0, 5.0 + R + 0.5 * p.rho0), (6.0, 5.0 + R + 0.5 * p.rho0)))
    assert not esc.may_leave(grazing, straight, g, np.zeros((0, 2)))


def test_a_goal_enclosed_by_seen_points_is_cut_off():
    g = np.array([7.0, 7.0])
    ring = [_wall_points(a, b) for a, b in [((6, 6), (8, 6)), ((8, 6), (8, 8)), ((8, 8), (6, 8))]]
    q = np.array([2.0, 2.0])
    closed = _view(*ring, _wall_points((6, 8), (6, 6)))
    assert SeenMapEscape.cut_off(closed, q, g)
    assert geodesic.geodesic_way(closed, q, g, Params(), Tuning()) is None
    door = _view(*ring, _wall_points((6, 8), (6, 7.5)), _wall_points((6, 6.5), (6, 6)))
    assert not SeenMapEscape.cut_off(door, q, g)
    # the border bounds the world even where it was never seen
    split = _view(_wall_points((5.0, 0.0), (5.0, 10.0)))
    assert SeenMapEscape.cut_off(split, q, np.array([8.0, 2.0]))


def test_standing_still():
    q = np.array([1.0, 2.0])
    assert standing_still(q[None], q)
    assert standing_still(np.zeros((0, 2)), q)
    assert standing_still(np.array([q, q]), q)
    assert not standing_still(np.array([q, q + 0.01]), q)


def test_clearance_grid_of_points_against_brute_force():
    rng = np.random.default_rng(3)
    pts = rng.uniform(0.0, 10.0, size=(60, 2))
    h, cap = 0.25, 0.2
    nx = 40  # cells a side
    view = WorldView(SIZE, R, points=pts, groups=np.arange(len(pts)), border=True)
    field = geodesic.geodesic_field(view, (5.0, 5.0), Params(D0=cap), Tuning(geodesic_cell=h))
    clr = field.clearance
    assert clr.shape == (nx, nx)
    c = (np.arange(nx) + 0.5) * h
    X, Y = np.meshgrid(c, c)
    d = np.hypot(X[..., None] - pts[:, 0], Y[..., None] - pts[:, 1]).min(axis=2) - R
    border = np.minimum(np.minimum(X, 10.0 - X), np.minimum(Y, 10.0 - Y)) - R
    want = np.minimum(np.minimum(d, border), cap)
    assert np.allclose(clr, want)


# --------------------------------------------------------------- the memory


def test_a_grazing_ray_does_not_forget_the_wall():
    """Driving along a wall, rays meet its face at ever smaller angles and pass
    within half a cell of its points before the one they hit: the evidence
    memory keeps every cell of the wall it has seen; the plain one loses some."""
    wall = Box((5.0, 5.0), (8.0, 0.2))
    kept = {}
    for evidence in (True, False):
        mem = ObstacleMemory(evidence=evidence)
        seen = 0
        least = math.inf
        for x in np.linspace(1.0, 9.0, 81):
            mem.update(simulate_scan((x, 4.5), [wall], 3.0, 72))
            on_wall = np.abs(mem.points[:, 1] - 4.9) < 0.02
            seen = max(seen, int(on_wall.sum()))
            least = min(least, int(on_wall.sum()) / max(seen, 1))
        kept[evidence] = least
    assert kept[True] == pytest.approx(1.0, abs=0.02)
    assert kept[False] < kept[True]


def _grazing_reference(pts, idx, u, cell):
    """:func:`_grazing` in plain Python, point by point."""
    out = []
    for a, i in enumerate(idx):
        near = [p - pts[i] for p in pts if float(np.hypot(*(p - pts[i]))) ** 2 <= (3 * cell) ** 2]
        sxx = sum(d[0] * d[0] for d in near)
        syy = sum(d[1] * d[1] for d in near)
        sxy = sum(d[0] * d[1] for d in near)
        theta = 0.5 * math.atan2(2.0 * sxy, sxx - syy)
        sin = abs(u[a][0] * math.sin(theta) - u[a][1] * math.cos(theta))
        out.append(len(near) >= 3 and sin < math.sin(math.radians(GRAZING_DEG)))
    return np.array(out, dtype=bool)


def test_the_compiled_grazing_test_is_the_plain_python_one():
    """Walls of points at random angles with noise and stray points, rays at
    random directions: the compiled kernel and the reference agree on every
    point (both true and false answers occur)."""
    rng = np.random.default_rng(11)
    answers = []
    for _ in range(40):
        a = rng.uniform(0, np.pi)
        t = np.arange(-1.0, 1.0, 0.1)
        wall = np.column_stack([t * np.cos(a), t * np.sin(a)]) + rng.normal(0, 0.01, (len(t), 2))
        pts = np.vstack([wall, rng.uniform(-1.5, 1.5, (8, 2))])
        idx = rng.choice(len(pts), size=10, replace=False).astype(np.int64)
        b = rng.uniform(0, 2 * np.pi, 10)
        u = np.column_stack([np.cos(b), np.sin(b)])
        got = _grazing(pts, idx, u, 0.1)
        assert np.array_equal(got, _grazing_reference(pts, idx, u, 0.1))
        answers.extend(got)
    assert 0 < sum(answers) < len(answers)


def _cells(pts: np.ndarray, cell: float = 0.1) -> list[tuple[int, int]]:
    return [(math.floor(x / cell), math.floor(y / cell)) for x, y in pts]


def test_a_wall_seen_again_leaves_the_memory_as_it_was():
    """Rescanned from nearby poses (the same cells hit at other points of them),
    every remembered cell keeps its point to the bit, so the seen map changes only
    where something new is seen; with the point replaced at every hit, as
    before, nearly all of them moved."""
    wall = Box((5.0, 5.0), (8.0, 0.2))
    mem = ObstacleMemory(evidence=True)
    mem.update(simulate_scan((5.0, 3.6), [wall], 3.0, 72))
    before = dict(zip(_cells(mem.points), map(tuple, mem.points), strict=True))
    assert len(before) > 30
    hits_elsewhere = 0
    for dx in (0.013, 0.031, -0.027, 0.046):
        scan = simulate_scan((5.0 + dx, 3.6 + dx / 3), [wall], 3.0, 72)
        hits = scan.points[scan.hit]
        hits_elsewhere += sum(
            c in before and tuple(p) != before[c] for c, p in zip(_cells(hits), hits, strict=True)
        )
        mem.update(scan)
    after = dict(zip(_cells(mem.points), map(tuple, mem.points), strict=True))
    assert hits_elsewhere > 20  # the cells were hit again, at other points
    assert all(after[c] == p for c, p in before.items())


def test_the_memory_groups_kept_step_to_step_are_those_made_anew():
    """Driving through boxes and posts, some moving (so points are added,
    replaced and forgotten): after every scan the groups the memory keeps from
    step to step are those of all its points grouped anew (to the label), and
    most steps only add points, so the kept union-find is used."""
    rng = np.random.default_rng(5)
    mem = ObstacleMemory(evidence=True)
    shapes = [Box(tuple(rng.uniform(1, 11, 2)), tuple(rng.uniform(0.2, 1.5, 2))) for _ in range(8)]
    kept_steps = 0
    for t, x in enumerate(np.linspace(0.5, 11.5, 60)):
        here = (x, 6.0 + 2.0 * math.sin(x))
        mover = Box((6.0, 1.0 + 0.15 * t), (0.6, 0.6))
        kept_steps += mem._parent is not None
        mem.update(simulate_scan(here, [*shapes, mover], 3.0, 72, yaw=0.01 * t))
        assert np.array_equal(mem.groups(), _grid_components(mem.points, 0.3))
    assert kept_steps > 30


def test_a_moved_obstacle_is_forgotten():
    mem = ObstacleMemory(evidence=True)
    here = (2.0, 5.0)
    mem.update(simulate_scan(here, [Box((4.0, 5.0), (0.4, 0.4))], 3.0, 72))
    assert (np.hypot(*(mem.points - (3.8, 5.0)).T) < 0.3).any()
    for _ in range(3):  # it has gone: the rays pass where it was
        mem.update(simulate_scan(here, [Box((4.0, 8.5), (0.4, 0.4))], 3.0, 72))
    assert not (np.hypot(*(mem.points - (3.8, 5.0)).T) < 0.3).any()


def test_the_wall_between_rays_is_filled_and_a_door_is_not():
    # an oblique wall seen from 2.5 m: hits up to 0.3 m apart along it
    wall = Box((4.0, 5.0), (0.2, 6.0), 0.9)
    scan = simulate_scan((1.5, 5.0), [wall], 3.0, 72)
    hits = scan.points[scan.hit]
    pts = np.vstack([hits, filled_gaps(scan, 0.1, FILL_GAP)])
    order = np.argsort(pts @ np.array([-math.sin(0.9), math.cos(0.9)]))
    gaps = np.hypot(*np.diff(pts[order], axis=0).T)
    assert np.diff(np.sort(hits @ np.array([-math.sin(0.9), math.cos(0.9)]))).max() > 0.15
    assert gaps.max() <= 0.1 + 1e-9
    # a door 0.8 m wide in a wall 1 m away: rays go through it, nothing fills it
    halves = [Box((3.0, 3.1), (0.2, 4.2)), Box((3.0, 7.3), (0.2, 2.6))]  # door y 5.2-6.0
    scan = simulate_scan((2.0, 5.6), halves, 3.0, 72)
    fill = filled_gaps(scan, 0.1, FILL_GAP)
    assert not ((fill[:, 1] > 5.25) & (fill[:, 1] < 5.95)).any()


def _runs_reference(scan: Scan) -> np.ndarray:
    """The plain loop the vectorised labelling replaced."""
    n = len(scan.distances)
    hit = scan.hit
    ids = np.full(n, -1, dtype=np.int64)
    if not hit.any():
        return ids
    pts = scan.points
    nxt = np.roll(np.arange(n), -1)
    gap = np.hypot(*(pts[nxt] - pts).T)
    dtheta = 2 * math.pi / n
    lg = np.maximum(0.25, 3.0 * scan.distances * dtheta)
    linked = hit & hit[nxt] & (gap <= np.maximum(lg, lg[nxt]))
    if linked[hit].all():
        ids[hit] = 0
        return ids
    prev_linked = np.roll(linked, 1)
    start = np.flatnonzero(hit & ~prev_linked)[0]
    run = -1
    for i in (np.arange(n) + start) % n:
        if hit[i]:
            run += not prev_linked[i]
            ids[i] = run
    return ids


def test_run_labels_against_the_plain_loop():
    rng = np.random.default_rng(0)
    for _ in range(200):
        n = int(rng.integers(4, 90))
        d = rng.uniform(0.2, 3.0, n)
        d[rng.random(n) < rng.uniform(0.0, 0.7)] = np.inf
        scan = Scan(np.zeros(2), ring_directions(n), d, 3.0)
        assert np.array_equal(segment_runs(scan), _runs_reference(scan))


def test_compiled_groups_against_the_reference():
    rng = np.random.default_rng(1)
    for _ in range(100):
        n = int(rng.integers(1, 300))
        pts = rng.uniform(0.0, rng.uniform(0.3, 8.0), size=(n, 2))
        if rng.random() < 0.3:
            pts = np.round(pts, 1)  # links at exactly the link distance
        if rng.random() < 0.2:  # clusters far apart: cells too many for a dense table
            pts += rng.integers(0, 3, size=(n, 1)) * 900.0
        link = float(rng.choice([0.1, 0.3, rng.uniform(0.05, 1.0)]))
        i, j = _linked_pairs(pts, link)
        assert np.array_equal(_grid_components(pts, link), _component_labels(n, i, j))
