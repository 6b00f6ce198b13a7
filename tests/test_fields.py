"""Force equations and geometry queries, one test per equation or query."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import LineString, Point

from apf_mujoco.planning.forces import (
    attractive_force,
    improved_attractive_force,
    net_force,
    repulsion_vanishes,
    repulsive_magnitude,
    tangential_direction,
)
from apf_mujoco.planning.geometry import FACE, ROUND, VERTEX, obstacle_features
from apf_mujoco.planning.mechanisms import IMPROVED_FIELD
from apf_mujoco.planning.scenario import Box, Cylinder
from apf_mujoco.planning.world import WorldView, shape_polygon


def test_attraction_eq4_is_linear_in_distance():
    fx, fy = attractive_force(3.0, 4.0, 0.0, 0.0, 0.3)
    assert (fx, fy) == pytest.approx((-0.9, -1.2))


@pytest.mark.parametrize("dist", [0.5, 2.9, 3.0, 3.1, 10.0, 100.0])
def test_improved_attraction_eqs15_16_saturates_at_k_d(dist):
    k, d = 0.3, 3.0
    fx, fy = improved_attractive_force(dist, 0.0, 0.0, 0.0, k, d)
    assert fy == 0.0 and fx < 0.0
    assert -fx == pytest.approx(k * min(dist, d))


def test_repulsion_magnitude_eqs7_8_khatib_and_zero_beyond_rho0():
    """The magnitude of Khatib's repulsion, eqs. (7)-(8):
    ``eta (1/rho - 1/rho0) / rho^2`` inside ``rho0``, 0 from ``rho0`` on
    (finite at ``rho = 0``, and decreasing in ``rho``)."""
    eta, rho0 = 2.0, 0.5
    assert repulsive_magnitude(0.25, eta, rho0) == pytest.approx(2.0 * (4 - 2) / 0.0625)
    assert repulsive_magnitude(0.5, eta, rho0) == 0.0
    assert repulsive_magnitude(3.0, eta, rho0) == 0.0
    assert math.isfinite(repulsive_magnitude(0.0, eta, rho0))  # clamped, never inf/nan
    # decreasing in rho inside the influence range
    assert repulsive_magnitude(0.1, eta, rho0) > repulsive_magnitude(0.2, eta, rho0)


def test_repulsion_vanishes_eqs19_20_only_near_a_goal_next_to_an_obstacle():
    assert repulsion_vanishes(0.3, 0.5, 0.4, 0.6)  # goal near obstacle, robot near goal
    assert not repulsion_vanishes(0.5, 0.5, 0.4, 0.6)  # goal not near the obstacle
    assert not repulsion_vanishes(0.3, 0.7, 0.4, 0.6)  # robot not yet near the goal


def test_tangent_turns_towards_the_attraction_and_keeps_its_side():
    # obstacle below the robot (n = +y); attraction down-right -> tangent = +x (right)
    tx, ty, side = tangential_direction(0.0, 1.0, 1.0, -1.0, 0)
    assert (tx, ty) == pytest.approx((1.0, 0.0)) and side == -1
    # attraction down-left -> left tangent
    tx, ty, side = tangential_direction(0.0, 1.0, -1.0, -1.0, 0)
    assert (tx, ty) == pytest.approx((-1.0, 0.0)) and side == 1
    # dead-ahead tie -> left (counter-clockwise), documented choice
    _, _, side = tangential_direction(0.0, 1.0, 0.0, -1.0, 0)
    assert side == 1
    # a side once chosen is kept (hysteresis)
    tx, ty, side = tangential_direction(0.0, 1.0, -1.0, -1.0, -1)
    assert side == -1 and tx == pytest.approx(1.0)


def _features(world: WorldView, q):
    out = np.empty((world.kernel.n_obstacles, 4))
    obstacle_features(q[0], q[1], world.kernel, out)
    return out


def test_features_box_face_vertex_circle_and_walls():
    box = Box((5.0, 5.0), (2.0, 1.0), yaw=0.3)
    cyl = Cylinder((2.0, 2.0), 0.5)
    world = WorldView.from_shapes((10.0, 10.0), 0.2, [box, cyl])
    rng = np.random.default_rng(0)
    poly = shape_polygon(box)
    for q in rng.uniform(0.3, 9.7, size=(300, 2)):
        f = _features(world, q)
        # clearance = exact workspace distance - r (shapely), for box and circle
        if not poly.contains(Point(q)):
            assert f[0, 0] == pytest.approx(poly.distance(Point(q)) - 0.2, abs=1e-9)
        assert f[1, 0] == pytest.approx(Point(q).distance(Point(2, 2)) - 0.5 - 0.2, abs=1e-9)
        assert f[2:6, 0] == pytest.approx([q[0] - 0.2, 9.8 - q[0], q[1] - 0.2, 9.8 - q[1]])
        assert f[1, 3] == ROUND
    # a point in the corner region of the box is a vertex feature
    c, s = math.cos(0.3), math.sin(0.3)
    corner = np.array([5 + c * 1.0 - s * 0.5, 5 + s * 1.0 + c * 0.5])
    outward = np.array([c - s, s + c]) / math.sqrt(2)
    f = _features(world, corner + 0.3 * outward)
    assert f[0, 3] == VERTEX
    assert f[0, 1:3] == pytest.approx(outward)
    f = _features(world, np.array([5 - s * 1.0, 5 + c * 1.0]))  # above the top face
    assert f[0, 3] == FACE


def test_segment_clearance_matches_shapely():
    shapes = [Box((5.0, 5.0), (2.0, 1.0), yaw=0.7), Cylinder((7.0, 2.0), 0.8)]
    world = WorldView.from_shapes((10.0, 10.0), 0.2, shapes)
    polys = [shape_polygon(shapes[0])]
    rng = np.random.default_rng(1)
    for a, b in rng.uniform(0.5, 9.5, size=(400, 2, 2)):
        seg = LineString([a, b])
        want = min(
            polys[0].distance(seg),
            seg.distance(Point(7, 2)) - 0.8,
            *seg.bounds[:2],
            10 - seg.bounds[2],
            10 - seg.bounds[3],
        )
        want = max(want, 0.0) if polys[0].intersects(seg) else want
        got = world.segment_clearance(a, b) + 0.2
        if polys[0].intersects(seg):
            assert got <= 1e-9
        else:
            assert got == pytest.approx(want, abs=1e-9)


def test_net_force_traditional_vs_improved_near_goal_obstacle():
    # goal 0.15 m (C-space) from a circle; robot 0.5 m from goal -> improved repulsion vanishes
    world = WorldView.from_shapes((10.0, 10.0), 0.2, [Cylinder((5.0, 5.0), 0.6)])
    goal = (5.0, 5.95)
    q = (5.45, 6.05)
    gfe = _features(world, goal)[:, 0].copy()
    f = _features(world, q)
    sides = np.zeros(len(f), dtype=np.int64)
    trad = net_force(*q, *goal, f, gfe, sides, 0.3, 3.0, 2.0, 0.5, 0.4, 0.6, 0)
    imp = net_force(*q, *goal, f, gfe, sides, 0.3, 3.0, 2.0, 0.5, 0.4, 0.6, IMPROVED_FIELD)
    att = improved_attractive_force(*q, *goal, 0.3, 3.0)
    assert imp == pytest.approx(att)  # only attraction left
    assert np.hypot(*trad) > np.hypot(*imp)  # traditional still repelled
