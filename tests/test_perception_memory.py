"""ObstacleMemory forgetting: a remembered hit point is forgotten when a ray of a
newer scan passes through where it was, and kept otherwise (occluded, out of
range, seen again, or still hit).

Hand-made scans: 8 rays from the origin (ray 0 east, ray 2 north, ...), range 5 m;
and ideal scans of a moving cylinder beside a static box."""

from __future__ import annotations

import math

import numpy as np
import pytest

from apf_mujoco.planning.perception import ObstacleMemory, Scan, ring_directions, simulate_scan
from apf_mujoco.planning.scenario import Box, Cylinder

N_RAYS = 8
RANGE = 5.0
INF = math.inf


def _scan(distances, origin=(0.0, 0.0)) -> Scan:
    return Scan(np.asarray(origin, float), ring_directions(N_RAYS), np.asarray(distances), RANGE)


def _readings(**rays: float) -> list[float]:
    """Distances of the 8 rays: ``r0=2.0`` sets ray 0; the others read nothing."""
    d = [INF] * N_RAYS
    for name, v in rays.items():
        d[int(name[1:])] = v
    return d


def _remembered(mem: ObstacleMemory) -> set[tuple[float, float]]:
    return {(round(float(x), 9), round(float(y), 9)) for x, y in mem.points}


@pytest.fixture
def mem() -> ObstacleMemory:
    m = ObstacleMemory(cell=0.1)
    m.update(_scan(_readings(r0=2.0, r2=3.0)))  # (2, 0) east, (0, 3) north
    assert _remembered(m) == {(2.0, 0.0), (0.0, 3.0)}
    return m


def test_a_ray_passing_through_a_remembered_point_forgets_it(mem):
    mem.update(_scan(_readings(r2=3.0)))  # ray 0 now reads nothing: free all the way
    assert _remembered(mem) == {(0.0, 3.0)}
    mem.update(_scan(_readings(r2=4.5)))  # ray 2 reads beyond (0, 3): it moved away
    assert _remembered(mem) == {(0.0, 4.5)}


def test_a_point_not_crossed_is_kept(mem):
    # ray 0 hits something nearer (the point is occluded), ray 2 hits the point again
    mem.update(_scan(_readings(r0=1.0, r2=3.0)))
    assert _remembered(mem) == {(2.0, 0.0), (0.0, 3.0), (1.0, 0.0)}
    # a scan from far away: both points beyond the range of its rays
    mem.update(_scan([INF] * N_RAYS, origin=(9.0, 9.0)))
    assert len(mem) == 3


def _margin(r: float, cell: float = 0.1) -> float:
    """How far beyond a point at range ``r`` a reading may be and still count as
    that point: one cell, plus how far off a ray's axis a point it covers can be
    (half the angle between rays)."""
    return cell + r * math.sin(math.pi / N_RAYS)


def test_forgetting_needs_a_reading_beyond_the_margin():
    mem = ObstacleMemory(cell=0.1)
    mem.update(_scan(_readings(r0=1.95, r2=2.95)))
    mem.update(_scan(_readings(r0=1.95 + _margin(1.95) - 1e-6, r2=2.95 + _margin(2.95) + 1e-6)))
    kept = _remembered(mem)
    assert (1.95, 0.0) in kept  # within the margin: kept
    assert (0.0, 2.95) not in kept  # beyond it: the ray went through, forgotten
    assert len(kept) == 3  # and the two new hits (in other cells)


def test_a_point_between_rays_is_judged_by_the_nearest_ray():
    mem = ObstacleMemory(cell=0.1)
    # one ray ring rotated by 10 degrees: its ray 0 hits a point off the later ring's axes
    a = math.radians(10.0)
    mem.update(Scan(np.zeros(2), ring_directions(N_RAYS, a), np.array(_readings(r0=2.0)), RANGE))
    (p,) = mem.points
    assert p == pytest.approx((2 * math.cos(a), 2 * math.sin(a)))
    # the standard ring: ray 0 (0 deg) is nearest; ray 1 (45 deg) is not
    mem.update(_scan(_readings(r0=1.0, r1=INF)))  # ray 0 occluded -> kept
    assert len(mem) == 2
    mem.update(_scan(_readings(r0=INF, r1=1.0)))  # ray 0 passes -> forgotten
    assert _remembered(mem) == {(round(math.cos(math.pi / 4), 9), round(math.sin(math.pi / 4), 9))}


def test_a_moving_obstacle_leaves_no_ghost_and_a_static_one_stays():
    box = Box((4.0, 0.0), (0.4, 2.0))  # east of the robot, static
    before, after = Cylinder((0.0, 3.0), 0.4), Cylinder((-3.0, 0.0), 0.4)  # north, then west
    mem = ObstacleMemory()
    mem.update(simulate_scan((0.0, 0.0), [box, before], RANGE, 180))

    def near(shape, tol=0.05):
        c = np.asarray(shape.center)
        d = np.hypot(*(mem.points - c).T)
        if isinstance(shape, Cylinder):
            return int(np.sum(np.abs(d - shape.radius) <= tol))
        return int(np.sum(np.abs(mem.points[:, 0] - (c[0] - shape.size[0] / 2)) <= tol))

    n_box, n_before = near(box), near(before)
    assert n_box > 5 and n_before > 5
    assert n_box + n_before == len(mem)
    mem.update(simulate_scan((0.0, 0.0), [box, after], RANGE, 180))
    assert near(before) == 0  # its place is seen free now: forgotten
    assert near(after) > 5
    assert near(box) >= n_box  # seen all the time: kept
    assert near(box) + near(after) == len(mem)
