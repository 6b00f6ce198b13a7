"""Rangefinder ring vs analytic ray casting (issue: MuJoCo closed loop).

Readings are distances from the robot centre (the ray sites sit at the base origin);
``inf`` means nothing within ``sensing.range``. The expected values come from an
independent 2-D ray caster below (circles, rotated rectangles, the world border).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from apf_mujoco.planning.scenario import Box, Cylinder, scenario_from_dict
from apf_mujoco.sim.scene import RAY_HEIGHT, build_scene

TOL = 1e-3  # the brief's bound; the measured agreement is ~1e-12 m


def _scenario(rays: int = 72, range_: float = 3.0, size=(10.0, 10.0)):
    """10 m x 10 m: an axis-aligned box, a rotated box, a cylinder, a moving cylinder."""
    return scenario_from_dict(
        {
            "format": 1,
            "name": "rays",
            "world": {"size": list(size)},
            "sensing": {"range": range_, "rays": rays},
            "obstacles": [
                {"type": "box", "center": [5.0, 5.0], "size": [2.0, 1.0]},
                {"type": "box", "center": [7.5, 2.0], "size": [1.5, 0.6], "yaw": 0.6},
                {"type": "cylinder", "center": [2.0, 8.0], "radius": 0.5},
            ],
            "moving_obstacles": [
                {"type": "cylinder", "radius": 0.4, "path": [[8.0, 8.0], [8.0, 6.0]], "speed": 0.5},
            ],
            "cases": [{"name": "c", "start": [2.0, 5.0], "goal": [4.0, 1.0]}],
        }
    )


def _ray_circle(p, u, c, r) -> float:
    f = np.asarray(p) - c
    b = float(f @ u)
    disc = b * b - (float(f @ f) - r * r)
    if disc < 0:
        return math.inf
    t = -b - math.sqrt(disc)
    return t if t >= 0 else math.inf


def _ray_box(p, u, box: Box) -> float:
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    rel = np.asarray(p) - box.center
    lp = np.array([c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1]])
    lu = np.array([c * u[0] + s * u[1], -s * u[0] + c * u[1]])
    half = np.asarray(box.size) / 2
    t0, t1 = -math.inf, math.inf
    for k in range(2):
        if abs(lu[k]) < 1e-15:
            if abs(lp[k]) > half[k]:
                return math.inf
            continue
        a, b = sorted(((-half[k] - lp[k]) / lu[k], (half[k] - lp[k]) / lu[k]))
        t0, t1 = max(t0, a), min(t1, b)
    if t0 > t1 or t0 < 0:
        return math.inf
    return t0


def _ray_border(p, u, size) -> float:
    ts = []
    for k in range(2):
        if u[k] > 1e-15:
            ts.append((size[k] - p[k]) / u[k])
        elif u[k] < -1e-15:
            ts.append(-p[k] / u[k])
    return min(ts)


def expected_readings(scn, p, dirs, t: float = 0.0) -> np.ndarray:
    shapes = [*scn.obstacles, *(m.shape_at(t) for m in scn.moving_obstacles)]
    out = []
    for u in dirs:
        best = _ray_border(p, u, scn.world_size)
        for s in shapes:
            hit = (
                _ray_circle(p, u, s.center, s.radius)
                if isinstance(s, Cylinder)
                else _ray_box(p, u, s)
            )
            best = min(best, hit)
        out.append(best if best < scn.sensing.range else math.inf)
    return np.array(out)


def test_ray_ring_geometry():
    scn = _scenario(rays=72)
    scene = build_scene(scn, scn.cases[0])
    for yaw in (0.0, 0.3):
        scene.place_robot((2.0, 5.0), yaw=yaw)
        origins = scene.data.site_xpos[scene.rangefinder_site_ids]
        np.testing.assert_allclose(origins[:, :2], np.tile([2.0, 5.0], (72, 1)), atol=1e-12)
        np.testing.assert_allclose(origins[:, 2], RAY_HEIGHT, atol=1e-12)
        angles = np.arctan2(*scene.ray_directions().T[::-1])
        want = yaw + 2 * np.pi * np.arange(72) / 72
        np.testing.assert_allclose(np.angle(np.exp(1j * (angles - want))), 0.0, atol=1e-12)
        zaxes = scene.data.site_xmat[scene.rangefinder_site_ids].reshape(-1, 3, 3)[:, :, 2]
        np.testing.assert_allclose(zaxes[:, 2], 0.0, atol=1e-12)  # horizontal rays


def test_readings_at_known_faces():
    scn = _scenario(rays=72)
    scene = build_scene(scn, scn.cases[0])
    scene.place_robot((2.0, 5.0))
    r = scene.rangefinder_distances()
    assert r[0] == pytest.approx(4.0 - 2.0, abs=TOL)  # east: box face x = 4
    assert r[18] == pytest.approx(7.5 - 5.0, abs=TOL)  # north: cylinder bottom y = 7.5
    assert r[36] == pytest.approx(2.0, abs=TOL)  # west: world border x = 0
    assert r[54] == math.inf  # south: the border is 5 m away, beyond the 3 m range
    # The raw MuJoCo reading there is the clipped cutoff; the API says inf.
    assert scene.rangefinder_raw()[54] == pytest.approx(3.0)
    # from the other side of the box, 0.3 m away from its face
    scene.place_robot((5.0, 6.1))
    assert scene.rangefinder_distances()[54] == pytest.approx(0.6, abs=TOL)


@pytest.mark.parametrize("yaw", [0.0, 0.37])
def test_every_ray_matches_analytic_ray_casting(yaw):
    scn = _scenario(rays=72)
    scene = build_scene(scn, scn.cases[0])
    rng = np.random.default_rng(3)
    checked = hits = 0
    for p in rng.uniform(0.5, 9.5, size=(40, 2)):
        scene.place_robot(p, yaw=yaw)
        if scene.min_clearance() < 0:
            continue  # inside an obstacle: not a pose the robot can be in
        dirs = scene.ray_directions()
        want = expected_readings(scn, p, dirs)
        got = scene.rangefinder_distances()
        finite = np.isfinite(want)
        assert np.array_equal(np.isfinite(got), finite), (p, got, want)
        np.testing.assert_allclose(got[finite], want[finite], atol=TOL, rtol=0)
        # the hit points are where the rays meet the surfaces
        np.testing.assert_allclose(
            scene.rangefinder_hits(), p + want[finite, None] * dirs[finite], atol=TOL, rtol=0
        )
        checked += 1
        hits += int(finite.sum())
    assert checked >= 20 and hits > 500


def test_rays_see_moving_obstacles_but_not_the_target():
    scn = _scenario(rays=72)
    scene = build_scene(scn, scn.cases[0])
    scene.place_robot((6.5, 8.0))
    east = scene.rangefinder_distances()[0]
    assert east == pytest.approx(8.0 - 0.4 - 6.5, abs=TOL)  # the moving cylinder at t = 0
    scene.set_moving_obstacles(4.0)  # now at (8, 6): the east ray passes above it
    dirs = scene.ray_directions()
    np.testing.assert_allclose(
        scene.rangefinder_distances(),
        expected_readings(scn, (6.5, 8.0), dirs, t=4.0),
        atol=TOL,
    )
    # the target marker is visual only and lies below the ray plane
    before = scene.rangefinder_distances()
    scene.set_target((7.0, 8.0))
    np.testing.assert_array_equal(scene.rangefinder_distances(), before)


def test_rays_never_hit_the_robot():
    # a big empty world: with a 3 m range nothing is in reach, so every ray reads inf
    scn = scenario_from_dict(
        {
            "format": 1,
            "name": "empty",
            "world": {"size": [20.0, 20.0]},
            "sensing": {"rays": 36, "range": 3.0},
            "cases": [{"name": "c", "start": [10.0, 10.0], "goal": [12.0, 10.0]}],
        }
    )
    scene = build_scene(scn, scn.cases[0])
    assert np.all(np.isinf(scene.rangefinder_distances()))
    # with a range beyond the walls, every ray reads the border distance, never the disc
    scn = scenario_from_dict(
        {
            "format": 1,
            "name": "empty",
            "world": {"size": [6.0, 4.0]},
            "robot": {"radius": 0.5},
            "sensing": {"rays": 36, "range": 50.0},
            "cases": [{"name": "c", "start": [2.0, 1.5], "goal": [4.0, 2.0]}],
        }
    )
    scene = build_scene(scn, scn.cases[0])
    dirs = scene.ray_directions()
    got = scene.rangefinder_distances()
    assert got.min() > 1.0
    np.testing.assert_allclose(got, expected_readings(scn, (2.0, 1.5), dirs), atol=TOL)
    # outside the world (tests only), rays pointing away from it hit nothing at all:
    # MuJoCo reads -1 there, the API inf
    scene.place_robot((-5.0, 2.0))
    raw, dist = scene.rangefinder_raw(), scene.rangefinder_distances()
    assert raw[18] == -1.0 and dist[18] == math.inf  # ray 18 points west
    assert dist[0] == pytest.approx(5.0 - 0.2, abs=TOL)  # east: the west wall's outer face


def test_the_ring_cast_in_one_call_reads_what_the_sensors_read():
    """``mj_multiRay`` (:class:`~apf_mujoco.sim.ray_ring.RayRing`, what ``step``
    reads) against MuJoCo's sensor stage (what ``place_robot`` reads), pose by
    pose in a grid world with a moving obstacle: the same readings in range, to
    the bit, and -1 or the cutoff (MuJoCo's readings of nothing in range) where
    the sensors read nothing in range."""
    from apf_mujoco.bench.families import family_scenario

    scn = family_scenario("grid", size=20.0, seed=1, n_cases=1, movers=1)
    scene = build_scene(scn, scn.cases[0])
    ring = scene._ring
    assert ring is not None
    rng = np.random.default_rng(4)
    hits = 0
    for p in rng.uniform(0.5, 19.5, size=(80, 2)):
        scene.place_robot(p, yaw=float(rng.uniform(-3.0, 3.0)))
        scene.set_moving_obstacles(float(rng.uniform(0.0, 30.0)))
        sensors = scene.rangefinder_distances()
        ring.cast(scene.model, scene.data)
        raw = scene.rangefinder_raw()
        assert np.array_equal(scene.rangefinder_distances(), sensors)
        nothing = raw[~np.isfinite(sensors)]
        assert np.all((nothing == -1.0) | (nothing == ring.cutoff))
        hits += int(np.isfinite(sensors).sum())
    assert hits > 1000
    # and the stepped episode's readings are the ray caster's
    scn = _scenario(rays=72)
    scene = build_scene(scn, scn.cases[0])
    scene.step(25)
    p = scene.robot_xy()
    want = expected_readings(scn, p, scene.ray_directions(), t=scene.time)
    got = scene.rangefinder_distances()
    assert np.array_equal(np.isfinite(got), np.isfinite(want))
    np.testing.assert_allclose(got[np.isfinite(want)], want[np.isfinite(want)], atol=TOL)


def test_a_robot_with_other_sensors_keeps_the_sensor_stage():
    from apf_mujoco.sim.ray_ring import RayRing

    scn = _scenario(rays=8)
    scene = build_scene(scn, scn.cases[0])
    sites, adr = scene.rangefinder_site_ids, scene.rangefinder_adr
    assert RayRing.of(scene.model, adr, sites) is not None
    # a ring of fewer sensors than the model has: some other sensor is there
    assert RayRing.of(scene.model, slice(adr.start, adr.stop - 1), sites[:-1]) is None
