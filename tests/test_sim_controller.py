"""PathTracker: unit checks in numpy and closed-loop tracking in MuJoCo (issue: MuJoCo closed loop).

Measured (MuJoCo, omni_base.xml, 20 Hz control, 500 Hz physics, 1 m/s, 2 m/s^2):
the L-shaped path below is driven within ~4 mm of the polyline (bound asserted: 5 cm),
and the robot stops ~5 mm from the end.
"""

from __future__ import annotations

import numpy as np
import pytest

from apf_mujoco.planning.scenario import scenario_from_dict
from apf_mujoco.sim.controller import PathTracker, polyline_distance
from apf_mujoco.sim.scene import build_scene

L_PATH = np.array([[1.0, 1.0], [8.0, 1.0], [8.0, 8.0]])
CONTROL_DT = 0.05
SUBSTEPS = 25  # physics steps of 2 ms per control step


def _empty_world(start, goal, max_speed: float = 1.0):
    return scenario_from_dict(
        {
            "format": 1,
            "name": "empty",
            "world": {"size": [10.0, 10.0]},
            "robot": {"max_speed": max_speed},
            "cases": [{"name": "c", "start": list(start), "goal": list(goal)}],
        }
    )


def _track_in_mujoco(path, max_speed=1.0, goal_tol=0.1, seconds=40.0):
    """Drive ``path`` with a PathTracker; return (positions, speeds, qpos log, tracker, scene)."""
    path = np.asarray(path, float)
    scn = _empty_world(path[0], path[-1], max_speed)
    scene = build_scene(scn, scn.cases[0])
    tracker = PathTracker(path, max_speed, 2.0, goal_tol, control_dt=CONTROL_DT)
    positions, speeds, qpos = [scene.robot_xy()], [0.0], [scene.data.qpos.copy()]
    for _ in range(int(seconds / CONTROL_DT)):
        scene.set_command(*tracker.command(scene.robot_xy()))
        for _ in range(SUBSTEPS):
            scene.step(sense=False)
            positions.append(scene.robot_xy())
            speeds.append(float(np.linalg.norm(scene.robot_velocity())))
            qpos.append(scene.data.qpos.copy())
        if tracker.done:
            break
    return np.array(positions), np.array(speeds), np.array(qpos), tracker, scene


# ----------------------------------------------------------------- numpy-only checks


def _kinematic_run(tracker: PathTracker, start, steps=2000):
    """Perfect velocity tracking: p += v dt. Returns positions and commands."""
    p = np.asarray(start, float)
    ps, cs = [p.copy()], []
    for _ in range(steps):
        c = tracker.command(p)
        cs.append(c)
        p = p + c * tracker.control_dt
        ps.append(p.copy())
        if tracker.done:
            break
    return np.array(ps), np.array(cs)


def test_polyline_distance():
    line = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    pts = np.array([[1.0, 0.5], [3.0, 1.0], [-1.0, 0.0], [2.0, 3.0], [1.0, 0.0]])
    np.testing.assert_allclose(polyline_distance(pts, line), [0.5, 1.0, 1.0, 1.0, 0.0])
    np.testing.assert_allclose(polyline_distance(pts[:1], line[:1]), [np.hypot(1.0, 0.5)])


def test_commands_respect_speed_and_acceleration_limits():
    zigzag = np.array([[0, 0], [3, 0], [0, 2], [3, 4], [3, 0.5], [6, 6]], float)
    tracker = PathTracker(zigzag, 1.2, 2.0, 0.1, control_dt=CONTROL_DT)
    ps, cs = _kinematic_run(tracker, zigzag[0])
    assert tracker.done
    assert np.linalg.norm(ps[-1] - zigzag[-1]) < 0.01
    assert np.linalg.norm(cs, axis=1).max() <= 1.2 + 1e-12
    dv = np.linalg.norm(np.diff(np.vstack([[0, 0], cs]), axis=0), axis=1)
    assert dv.max() <= 2.0 * CONTROL_DT + 1e-12
    assert polyline_distance(ps, zigzag).max() < 0.05


def test_degenerate_paths_and_reset():
    tracker = PathTracker([[1.0, 1.0]], 1.0, control_dt=CONTROL_DT)  # a single point
    ps, _ = _kinematic_run(tracker, (0.5, 1.2))
    assert np.linalg.norm(ps[-1] - [1.0, 1.0]) < 0.01
    dup = [[0, 0], [0, 0], [1, 0], [1, 0], [1, 1]]
    tracker = PathTracker(dup, 1.0, control_dt=CONTROL_DT)
    assert len(tracker.path) == 3 and tracker.length == pytest.approx(2.0)
    # replanning: a new path keeps the current velocity (no jump in the command)
    tracker.command((0.0, 0.0))
    before = tracker.last_command
    tracker.reset([[0.0, 0.0], [0.0, 3.0]])
    after = tracker.command((0.0, 0.0))
    assert np.linalg.norm(after - before) <= 2.0 * CONTROL_DT + 1e-12
    assert tracker.progress == 0.0 and not tracker.done
    with pytest.raises(ValueError):
        PathTracker(np.zeros((0, 2)), 1.0)
    with pytest.raises(ValueError):
        PathTracker([[0, 0], [np.nan, 1]], 1.0)


def test_progress_does_not_jump_to_a_nearby_later_part_of_the_path():
    # out along y = 0 and back along y = 0.3: the return leg passes 0.3 m away
    hairpin = np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 0.3], [0.0, 0.3]])
    tracker = PathTracker(hairpin, 1.0, control_dt=CONTROL_DT)
    ps, _ = _kinematic_run(tracker, hairpin[0])
    assert tracker.done and np.linalg.norm(ps[-1] - hairpin[-1]) < 0.01
    assert polyline_distance(ps, hairpin).max() < 0.05


# -------------------------------------------------------------- closed loop in MuJoCo


def test_l_path_tracked_closely_in_mujoco():
    positions, speeds, _, tracker, scene = _track_in_mujoco(L_PATH)
    deviation = polyline_distance(positions, L_PATH).max()
    assert deviation < 0.05, deviation  # measured: ~0.004 m
    assert speeds.max() <= 1.0 + 1e-9  # the drives never exceed max_speed
    assert speeds.max() > 0.99  # ... but reach it on the straights
    assert tracker.done
    assert np.linalg.norm(positions[-1] - L_PATH[-1]) < tracker.goal_tol  # measured ~0.005 m
    assert np.linalg.norm(scene.robot_velocity()) < 0.05
    assert scene.time < 20.0  # 14 m of path at <= 1 m/s, with a slow corner


def test_slow_robot_and_fine_polyline():
    # an APF-like path: a sampled arc with 0.1 m steps, at max_speed 0.5 m/s
    theta = np.linspace(0.0, np.pi, 80)
    arc = np.c_[5.0 + 3.0 * np.cos(theta), 2.0 + 3.0 * np.sin(theta)]
    positions, speeds, _, tracker, _ = _track_in_mujoco(arc, max_speed=0.5)
    assert polyline_distance(positions, arc).max() < 0.05
    assert speeds.max() <= 0.5 + 1e-9
    assert tracker.done


def test_tracking_is_deterministic():
    path = np.array([[1.0, 1.0], [6.0, 2.0], [3.0, 7.0]])
    *_, qpos_a, _, _ = _track_in_mujoco(path, seconds=6.0)
    *_, qpos_b, _, _ = _track_in_mujoco(path, seconds=6.0)
    assert qpos_a.shape == qpos_b.shape
    assert np.array_equal(qpos_a, qpos_b)  # bit for bit
