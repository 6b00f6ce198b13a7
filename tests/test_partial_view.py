"""The partial-world view of the replanner: the static map plus the scan hits the
map does not explain (``Replanner.view``, knowledge ``partial``).

A hit within ``tuning.partial_map_tolerance`` of a mapped obstacle or of the
world border is the map's own obstacle and is dropped; a hit farther away -- a
moving obstacle, or one missing from the map -- is kept as a sensed point.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from apf_mujoco.planning.perception import Scan, ring_directions, simulate_scan
from apf_mujoco.planning.replanning import Replanner
from apf_mujoco.planning.scenario import Cylinder, Tuning, scenario_from_dict

ROBOT = (5.0, 5.0)
FACE_X = 7.8  # west face of the mapped box, 2.8 m east of the robot
TOL = Tuning().partial_map_tolerance


def _scenario(knowledge: str = "partial"):
    return scenario_from_dict(
        {
            "format": 1,
            "name": "partial",
            "world": {"size": [20.0, 20.0]},
            "obstacles": [{"type": "box", "center": [8.0, 5.0], "size": [0.4, 4.0]}],
            "moving_obstacles": [
                {"type": "cylinder", "radius": 0.4, "path": [[5.0, 8.0], [5.0, 12.0]], "speed": 0.3}
            ],
            "cases": [
                {"name": "c", "start": list(ROBOT), "goal": [15.0, 5.0], "knowledge": knowledge}
            ],
        }
    )


def _replanner(tuning: Tuning | None = None, knowledge: str = "partial") -> Replanner:
    scn = _scenario(knowledge)
    return Replanner(scn, scn.cases[0], tuning=tuning)


def _east_scan(distance: float) -> Scan:
    """8 rays from the robot: the east one hits at ``distance``, the others nothing."""
    d = np.full(8, math.inf)
    d[0] = distance
    return Scan(np.asarray(ROBOT), ring_directions(8), d, 6.0)


def _kept(rp: Replanner, scan: Scan) -> np.ndarray:
    view = rp.view(0.0, scan)
    assert view.boxes == rp.static_view.boxes  # the map itself is always there
    return view.points


def test_hits_of_the_map_are_dropped_and_a_moving_obstacle_is_kept():
    rp = _replanner()
    scn = rp.scenario
    mover = scn.moving_obstacles[0].shape_at(0.0)
    box = scn.obstacles[0]
    scan = simulate_scan(ROBOT, [box, mover], 6.0, 180, world_size=scn.world_size)
    hits = scan.points[scan.hit]
    on_mover = np.abs(np.hypot(*(hits - mover.center).T) - mover.radius) < 1e-6
    assert on_mover.sum() > 5 and (~on_mover).sum() > 20  # the box and the border are seen too
    kept = _kept(rp, scan)
    np.testing.assert_array_equal(kept, hits[on_mover])  # exactly the mover's hits
    assert rp.view(0.0, scan).n_groups == 1  # one obstacle


def test_an_obstacle_missing_from_the_map_is_kept():
    rp = _replanner()
    missing = Cylinder((3.0, 3.0), 0.3)
    scan = simulate_scan(ROBOT, [rp.scenario.obstacles[0], missing], 6.0, 180)
    kept = _kept(rp, scan)
    assert len(kept) > 5
    np.testing.assert_allclose(np.hypot(*(kept - missing.center).T), missing.radius, atol=1e-9)


@pytest.mark.parametrize(
    ("beyond_face", "kept"), [(TOL - 1e-6, False), (TOL + 1e-6, True), (0.0, False)]
)
def test_the_filter_works_at_the_partial_map_tolerance(beyond_face, kept):
    # a hit ``beyond_face`` in front of the mapped box (towards the robot)
    rp = _replanner()
    scan = _east_scan(FACE_X - ROBOT[0] - beyond_face)
    assert len(_kept(rp, scan)) == (1 if kept else 0)


def test_the_tolerance_is_the_tuning_value():
    scan = _east_scan(FACE_X - ROBOT[0] - 0.3)  # 0.3 m in front of the box
    assert len(_kept(_replanner(), scan)) == 1  # default 0.05: unexplained
    assert len(_kept(_replanner(Tuning(partial_map_tolerance=0.5)), scan)) == 0


def test_the_border_is_part_of_the_map():
    rp = _replanner()
    d = np.full(8, math.inf)
    d[4] = ROBOT[0] - 0.01  # west, 1 cm from the border at x = 0
    d[6] = ROBOT[1] - 0.3  # south, 0.3 m from the border at y = 0
    kept = _kept(rp, Scan(np.asarray(ROBOT), ring_directions(8), d, 6.0))
    np.testing.assert_allclose(kept, [[5.0, 0.3]], atol=1e-12)


def test_without_a_scan_the_view_is_the_map():
    rp = _replanner()
    assert rp.view(0.0, None) is rp.static_view
    # and a known world uses its full geometry (the mover at its place), not the scan
    known = _replanner(knowledge="known")
    view = known.view(0.0, _east_scan(1.0))
    assert len(view.points) == 0
    assert len(view.circles) == 1 and view.circles[0].center == (5.0, 8.0)
