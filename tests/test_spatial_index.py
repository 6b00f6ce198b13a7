"""The spatial index of the compiled kernels (:mod:`apf_mujoco.planning.geometry`).

Every indexed query must give exactly -- to the bit -- what the plain loops
over all obstacles give. The reference here is plain Python (the kernels'
formulas, operation for operation, over every obstacle), so it also checks
that the compiled code computes what it says. A mechanism test shows the
index at work: with it, a query looks at a handful of obstacles; without it
(``packed_world.USE_INDEX`` off), at all of them.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from apf_mujoco.planning import packed_world
from apf_mujoco.planning.apf import apf_steps, field_params, goal_clearances
from apf_mujoco.planning.clearance import segment_clearance_below
from apf_mujoco.planning.forces import net_force, net_force_rows
from apf_mujoco.planning.geometry import (
    FACE,
    ROUND,
    SENSED_FACE_SPAN,
    VERTEX,
    candidates_visited,
    near_features,
    nearest_feature,
    obstacle_features,
)
from apf_mujoco.planning.local_minimum import stuck_criteria
from apf_mujoco.planning.mechanisms import IMPROVED_FIELD, field_mask
from apf_mujoco.planning.scenario import Box, Cylinder, Params, Tuning
from apf_mujoco.planning.world import WorldView

# ------------------------------------------------------------ plain-Python reference


def ref_box(qx, qy, b):
    """Distance, outward normal and kind of one box (``_box_feature``)."""
    cx, cy, hx, hy, c, s = b
    dx0 = qx - cx
    dy0 = qy - cy
    lx = c * dx0 + s * dy0
    ly = -s * dx0 + c * dy0
    sx = 1.0 if lx >= 0.0 else -1.0
    sy = 1.0 if ly >= 0.0 else -1.0
    ex = abs(lx) - hx
    ey = abs(ly) - hy
    if ex > 0.0 and ey > 0.0:
        dist = math.sqrt(ex * ex + ey * ey)
        nlx, nly, kind = sx * ex / dist, sy * ey / dist, VERTEX
    elif ex >= ey:
        dist, nlx, nly, kind = ex, sx, 0.0, FACE
    else:
        dist, nlx, nly, kind = ey, 0.0, sy, FACE
    return dist, c * nlx - s * nly, s * nlx + c * nly, kind


def ref_circle(qx, qy, cx, cy, R):
    dx = qx - cx
    dy = qy - cy
    h = math.sqrt(dx * dx + dy * dy)
    if h < 1e-12:
        return -R, 1.0, 0.0
    return h - R, dx / h, dy / h


def ref_features(qx, qy, world):
    """Every obstacle's ``[clearance, nx, ny, kind]`` row (``obstacle_features``)."""
    k = world.kernel
    r = k.radius
    rows = []
    for b in k.boxes.tolist():
        d, nx, ny, kind = ref_box(qx, qy, b)
        rows.append([d - r, nx, ny, kind])
    for cx, cy, R in k.circles.tolist():
        d, nx, ny = ref_circle(qx, qy, cx, cy, R)
        rows.append([d - r, nx, ny, ROUND])
    W, H = k.width, k.height
    for d, n in zip(
        (qx, W - qx, qy, H - qy), ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)), strict=True
    ):
        rows.append([(d - r) if k.border else math.inf, n[0], n[1], FACE])
    base = len(rows)
    rows.extend([math.inf, 1.0, 0.0, ROUND] for _ in range(k.n_groups))
    pts = k.points.tolist()
    groups = k.groups.tolist()
    nearest = [-1] * k.n_groups
    for p, (px, py) in enumerate(pts):
        dx, dy = qx - px, qy - py
        h = math.sqrt(dx * dx + dy * dy)
        row = rows[base + groups[p]]
        if h - r < row[0]:
            row[0] = h - r
            nearest[groups[p]] = p
            if h > 1e-12:
                row[1], row[2] = dx / h, dy / h
    before = [False] * k.n_groups
    after = [False] * k.n_groups
    for p, (px, py) in enumerate(pts):
        g = groups[p]
        c = nearest[g]
        ex, ey = px - pts[c][0], py - pts[c][1]
        if p == c or ex * ex + ey * ey > SENSED_FACE_SPAN * SENSED_FACE_SPAN:
            continue
        t = -rows[base + g][2] * ex + rows[base + g][1] * ey
        if t > 0.0:
            after[g] = True
        elif t < 0.0:
            before[g] = True
    for g in range(k.n_groups):
        if before[g] and after[g]:
            rows[base + g][3] = FACE
    return np.array(rows, dtype=float).reshape(-1, 4)


def ref_clearance(qx, qy, world):
    k = world.kernel
    best = math.inf
    for b in k.boxes.tolist():
        best = min(best, ref_box(qx, qy, b)[0])
    for cx, cy, R in k.circles.tolist():
        best = min(best, ref_circle(qx, qy, cx, cy, R)[0])
    for px, py in k.points.tolist():
        dx, dy = qx - px, qy - py
        best = min(best, math.sqrt(dx * dx + dy * dy))
    if k.border:
        best = min(best, qx, k.width - qx, qy, k.height - qy)
    return best - k.radius


def ref_point_segment(px, py, ax, ay, bx, by):
    vx, vy = bx - ax, by - ay
    L2 = vx * vx + vy * vy
    t = 0.0
    if L2 > 0.0:
        t = ((px - ax) * vx + (py - ay) * vy) / L2
        t = min(1.0, max(0.0, t))
    dx = px - (ax + t * vx)
    dy = py - (ay + t * vy)
    return math.sqrt(dx * dx + dy * dy)


def ref_segment_box(ax, ay, bx, by, b):
    cx, cy, hx, hy, c, s = b
    a_x = c * (ax - cx) + s * (ay - cy)
    a_y = -s * (ax - cx) + c * (ay - cy)
    b_x = c * (bx - cx) + s * (by - cy)
    b_y = -s * (bx - cx) + c * (by - cy)
    t0, t1 = 0.0, 1.0
    dx, dy = b_x - a_x, b_y - a_y
    hit = True
    for p, q in ((-dx, a_x + hx), (dx, hx - a_x), (-dy, a_y + hy), (dy, hy - a_y)):
        if p == 0.0:
            if q < 0.0:
                hit = False
                break
        else:
            t = q / p
            if p < 0.0:
                if t > t1:
                    hit = False
                    break
                t0 = max(t0, t)
            else:
                if t < t0:
                    hit = False
                    break
                t1 = min(t1, t)
    if hit:
        return 0.0
    best = math.inf
    for px, py in ((a_x, a_y), (b_x, b_y)):
        ex, ey = max(abs(px) - hx, 0.0), max(abs(py) - hy, 0.0)
        best = min(best, math.sqrt(ex * ex + ey * ey))
    for kx, ky in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)):
        best = min(best, ref_point_segment(kx, ky, a_x, a_y, b_x, b_y))
    return best


def ref_segment_clearance(ax, ay, bx, by, world):
    k = world.kernel
    best = math.inf
    for b in k.boxes.tolist():
        best = min(best, ref_segment_box(ax, ay, bx, by, b))
    for cx, cy, R in k.circles.tolist():
        best = min(best, ref_point_segment(cx, cy, ax, ay, bx, by) - R)
    for px, py in k.points.tolist():
        best = min(best, ref_point_segment(px, py, ax, ay, bx, by))
    if k.border:
        W, H = k.width, k.height
        best = min(best, ax, W - ax, ay, H - ay, bx, W - bx, by, H - by)
    return best - k.radius


# ------------------------------------------------------------------- random worlds


def random_world(seed: int, n: int = 120, size: float = 20.0, points: int = 0, border=True):
    """Boxes (with yaw, some long and thin) and circles anywhere (also sticking out
    of the world), and ``points`` sensed points in runs (group ids shuffled)."""
    rng = np.random.default_rng(seed)
    shapes: list[Box | Cylinder] = []
    for _ in range(n):
        c = (float(rng.uniform(-1, size + 1)), float(rng.uniform(-1, size + 1)))
        if rng.random() < 0.5:
            sides = rng.uniform(0.05, 1.2, 2) * (rng.uniform(1, 6) if rng.random() < 0.1 else 1)
            shapes.append(Box(c, (float(sides[0]), float(sides[1])), float(rng.uniform(-3, 3))))
        else:
            shapes.append(Cylinder(c, float(rng.uniform(0.05, 0.8))))
    world = WorldView.from_shapes(
        (size, size), float(rng.uniform(0.05, 0.4)), shapes, border=border
    )
    if points:
        runs = []
        while sum(len(r) for r in runs) < points:
            start = rng.uniform(0, size, 2)
            heading = rng.uniform(0, 2 * np.pi)
            steps = rng.uniform(0.02, 0.3, int(rng.integers(1, 30)))
            turn = np.cumsum(rng.normal(0, 0.3, len(steps))) + heading
            runs.append(start + np.cumsum(np.c_[np.cos(turn), np.sin(turn)] * steps[:, None], 0))
        ids = rng.permutation(len(runs))
        pts = np.vstack(runs)[:points]
        grp = np.concatenate([np.full(len(r), ids[i]) for i, r in enumerate(runs)])[:points]
        _, grp = np.unique(grp, return_inverse=True)
        world = world.with_points(pts, grp)
    return world


def unindexed(world: WorldView) -> WorldView:
    """The same world with the kernels' index switched off."""
    old = packed_world.USE_INDEX
    packed_world.USE_INDEX = False
    try:
        return WorldView(
            world.size,
            world.robot_radius,
            world.boxes,
            world.circles,
            world.points,
            world.groups,
            world.border,
        )
    finally:
        packed_world.USE_INDEX = old


def queries(rng, size: float, n: int) -> np.ndarray:
    """Points in and round the world, some far outside, some on a grid line."""
    q = rng.uniform(-2.0, size + 2.0, (n, 2))
    q[::7] = rng.uniform(-3 * size, 4 * size, (len(q[::7]), 2))
    q[::11, 0] = np.round(q[::11, 0])  # cell boundaries of a 1 m grid
    return q


WORLDS = [
    dict(seed=0),
    dict(seed=1, points=300),
    dict(seed=2, n=0, points=400, border=False),
    dict(seed=3, n=400, size=30.0, border=False),
    dict(seed=4, n=40, size=60.0, points=150),
    dict(seed=5, n=20, size=5.0, points=50),
]


@pytest.fixture(scope="module", params=range(len(WORLDS)))
def world(request) -> WorldView:
    w = random_world(**WORLDS[request.param])
    assert w.kernel.indexed
    return w


# ------------------------------------------------------------------------- queries


def test_clearance_is_the_reference_to_the_bit(world):
    rng = np.random.default_rng(10)
    q = queries(rng, world.size[0], 400)
    got = world.clearances(q)
    want = np.array([ref_clearance(x, y, world) for x, y in q.tolist()])
    assert got.tobytes() == want.tobytes()
    assert world.clearance(q[3]) == want[3]


def test_segment_clearance_is_the_reference_to_the_bit(world):
    rng = np.random.default_rng(11)
    size = world.size[0]
    a = queries(rng, size, 300)
    b = a + rng.normal(0.0, 1.0, a.shape) * rng.choice([0.05, 0.5, 3.0, 30.0], (len(a), 1))
    b[::9] = a[::9]  # degenerate: a point
    a[::13], b[::13] = (-1.0, -1.0), (size + 1.0, size + 1.0)  # across the whole world
    a[1::13], b[1::13] = (0.5, 0.5 * size), (size - 0.5, 0.5 * size)  # along a row
    a[2::13], b[2::13] = (0.5 * size, -5.0), (0.5 * size, size + 5.0)  # along a column
    a[3::13], b[3::13] = (-100 * size, 3.0), (-90 * size, 4.0)  # far outside
    got = np.array([world.segment_clearance(p, s) for p, s in zip(a, b, strict=True)])
    want = np.array(
        [ref_segment_clearance(*p, *s, world) for p, s in zip(a.tolist(), b.tolist(), strict=True)]
    )
    assert got.tobytes() == want.tobytes()
    path = np.vstack([a[:50], b[:50]])
    path_want = [ref_segment_clearance(*path[i], *path[i + 1], world) for i in range(99)]
    assert world.path_clearances(path).tobytes() == np.array(path_want).tobytes()
    for cap in (0.0, 0.2, 1.0):  # capped: exactly min(clearance, cap)
        want_cap = np.minimum(np.array(path_want), cap)
        assert world.path_clearances(path, cap=cap).tobytes() == want_cap.tobytes()


def test_a_segment_test_asked_up_to_its_threshold_has_the_exact_answer(world):
    """RS, the loop erasure and the leave tests ask ``clearance >= t`` of the
    query stopped at ``t`` (:func:`segment_clearance_below`): the value is
    ``min(clearance, max(t, 0))`` to the bit and every test answers as the
    reference's, thresholds at and below 0 too."""
    rng = np.random.default_rng(12)
    size = world.size[0]
    a = queries(rng, size, 200)
    b = a + rng.normal(0.0, 1.0, a.shape) * rng.choice([0.05, 0.5, 3.0], (len(a), 1))
    k = world.kernel
    for (ax, ay), (bx, by) in zip(a.tolist(), b.tolist(), strict=True):
        want = ref_segment_clearance(ax, ay, bx, by, world)
        for t in (-0.5, 0.0, 1e-300, 0.05, 0.2, want, 1.0):
            got = segment_clearance_below(ax, ay, bx, by, k, t)
            assert got == min(want, max(t, 0.0))
            assert (got >= t) == (want >= t) and (got < t) == (want < t)
            assert (got > 0.0) == (want > 0.0) or t <= 0.0


def test_near_features_are_the_reference_rows(world):
    """Every obstacle within the reach has its exact row, in ascending order;
    every obstacle left out is beyond the reach."""
    rng = np.random.default_rng(12)
    k = world.kernel
    idx = np.empty(k.n_obstacles, dtype=np.int64)
    rows = np.empty((k.n_obstacles, 4))
    for (x, y), reach in zip(
        queries(rng, world.size[0], 150).tolist(), [0.5, 0.1, 1.7] * 50, strict=True
    ):
        want = ref_features(x, y, world)
        m = near_features(x, y, k, reach, idx, rows)
        got = idx[:m]
        assert np.all(np.diff(got) > 0)
        near = np.flatnonzero(want[:, 0] <= reach)
        assert set(near) <= set(got)
        listed = rows[:m][np.isin(got, near)]
        assert listed.tobytes() == want[near].tobytes()
        assert np.all(rows[:m][~np.isin(got, near), 0] > reach)
        walls = np.arange(
            k.boxes.shape[0] + k.circles.shape[0], k.boxes.shape[0] + k.circles.shape[0] + 4
        )
        assert rows[:m][np.isin(got, walls)].tobytes() == want[walls].tobytes()


def test_full_features_and_nearest_are_the_reference(world):
    rng = np.random.default_rng(13)
    k = world.kernel
    feats = np.empty((k.n_obstacles, 4))
    for x, y in queries(rng, world.size[0], 60).tolist():
        want = ref_features(x, y, world)
        obstacle_features(x, y, k, feats)
        assert feats.tobytes() == want.tobytes()
        i = int(np.argmin(want[:, 0]))  # the first of equals
        assert np.array(nearest_feature(x, y, k, feats)).tobytes() == want[i, :3].tobytes()


def test_forces_from_near_rows_are_the_full_forces(world):
    """The net force from the near rows adds the same terms in the same order as
    the one from the full table: equal to the bit, and so is the side memory."""
    rng = np.random.default_rng(14)
    k = world.kernel
    p = Params()
    n = k.n_obstacles
    feats, rows, idx = np.empty((n, 4)), np.empty((n, 4)), np.empty(n, dtype=np.int64)
    q = queries(rng, world.size[0], 120)
    g = q[0]
    gc = goal_clearances(g[0], g[1], k)
    assert gc.tobytes() == ref_features(g[0], g[1], world)[:, 0].tobytes()
    for field in (0, IMPROVED_FIELD):
        sides_full = np.zeros(n, dtype=np.int64)
        sides_near = np.zeros(n, dtype=np.int64)
        for x, y in q.tolist():
            obstacle_features(x, y, k, feats)
            m = near_features(x, y, k, p.rho0, idx, rows)
            sides_near[np.setdiff1d(np.flatnonzero(sides_near), idx[:m])] = 0
            args = (p.k, p.d, p.eta, p.rho0, p.d_ob, p.d_gr, field)
            full = net_force(x, y, g[0], g[1], feats, gc, sides_full, *args)
            near = net_force_rows(x, y, g[0], g[1], idx, rows, m, gc, sides_near, *args)
            assert np.array(full).tobytes() == np.array(near).tobytes()
            assert np.array_equal(sides_full, sides_near)


# ----------------------------------------------------------------- worlds and plans


def test_empty_and_tiny_worlds():
    for border in (True, False):
        empty = WorldView((10.0, 10.0), 0.2, border=border)
        for q in ((5.0, 5.0), (-3.0, 2.0)):
            assert empty.clearance(q) == ref_clearance(*q, empty)
            assert empty.segment_clearance(q, (9.0, 1.0)) == ref_segment_clearance(
                *q, 9.0, 1.0, empty
            )
    few = random_world(7, n=3)
    assert not few.kernel.indexed  # nothing to gain below INDEX_MIN_ITEMS
    assert few.clearance((2.0, 3.0)) == ref_clearance(2.0, 3.0, few)
    lonely = random_world(8, n=0, points=20)  # one grid of points only
    assert lonely.kernel.indexed and lonely.kernel.shape_grid.nx == 0
    for q in ((1.0, 1.0), (50.0, -40.0)):
        assert lonely.clearance(q) == ref_clearance(*q, lonely)
        assert lonely.segment_clearance(q, (3.0, 4.0)) == ref_segment_clearance(
            *q, 3.0, 4.0, lonely
        )


def test_apf_steps_are_the_same_with_and_without_the_index():
    """Whole APF point sequences (traditional and improved) bit for bit."""
    world = random_world(9, n=300, size=40.0, points=200)
    plain = unindexed(world)
    assert world.kernel.indexed and not plain.kernel.indexed
    rng = np.random.default_rng(15)
    crit = stuck_criteria(Tuning())
    prm = field_params(Params())
    for _ in range(6):
        s, g = rng.uniform(1, 39, 2), rng.uniform(1, 39, 2)
        for improved in (False, True):
            field = field_mask(improved, frozenset())
            out = [np.empty((2001, 2)), np.empty((2001, 2))]
            res = [
                apf_steps(s[0], s[1], g[0], g[1], w.kernel, prm, crit, field, o)
                for w, o in zip((world, plain), out, strict=True)
            ]
            assert res[0] == res[1]
            assert out[0][: res[0][0]].tobytes() == out[1][: res[1][0]].tobytes()


# ---------------------------------------------------------------------- mechanism


def test_queries_visit_only_nearby_obstacles():
    """The index is what makes a query cheap: with it a query computes the
    distance to a few obstacles of 2000; without it, to every one."""
    world = random_world(16, n=2000, size=100.0, points=500)
    plain = unindexed(world)
    rng = np.random.default_rng(17)
    q = rng.uniform(5.0, 95.0, (200, 2))
    b = q + rng.normal(0.0, 0.5, q.shape)
    n_items = 2000 + 500
    for w in (world, plain):
        k = w.kernel
        idx, rows = np.empty(k.n_obstacles, dtype=np.int64), np.empty((k.n_obstacles, 4))
        candidates_visited(k, reset=True)
        c = w.clearances(q)
        per_point = candidates_visited(k, reset=True) / len(q)
        s = np.array([w.segment_clearance(x, y) for x, y in zip(q, b, strict=True)])
        per_segment = candidates_visited(k, reset=True) / len(q)
        for x, y in q.tolist():
            near_features(x, y, k, 0.5, idx, rows)
        per_step = candidates_visited(k, reset=True) / len(q)
        if w is world:
            indexed = (c, s)
            assert per_point < 0.02 * n_items, per_point
            assert per_segment < 0.03 * n_items, per_segment
            assert per_step < 0.02 * n_items, per_step
        else:
            assert per_point == per_segment == per_step == n_items
            assert c.tobytes() == indexed[0].tobytes() and s.tobytes() == indexed[1].tobytes()


def test_capped_path_clearances_stop_at_the_cap():
    """A caller that reads only ``min(clearance, cap)`` (the loop erasure, at
    ``D0``) pays for the cells within the cap, not for the way across open
    space to the nearest obstacle: the same values, a fraction of the work."""
    world = random_world(18, n=300, size=200.0)
    k = world.kernel
    t = np.linspace(0.0, 1.0, 2001)[:, None]
    path = np.array([5.0, 5.0]) + t * np.array([190.0, 185.0])  # steps of 0.13 m
    candidates_visited(k, reset=True)
    exact = world.path_clearances(path)
    n_exact = candidates_visited(k, reset=True)
    capped = world.path_clearances(path, cap=0.2)
    n_capped = candidates_visited(k, reset=True)
    assert capped.tobytes() == np.minimum(exact, 0.2).tobytes()
    assert n_capped < 0.2 * n_exact, (n_capped, n_exact)
