"""PathTracker: unit checks in numpy and closed-loop tracking in MuJoCo (issue: MuJoCo closed loop).

Measured (MuJoCo, omni_base.xml, 20 Hz control, 500 Hz physics, 1 m/s, 2 m/s^2):
the L-shaped path below is driven within ~4 mm of the polyline (bound asserted: 5 cm),
and the robot stops ~5 mm from the end.
"""

from __future__ import annotations

import numpy as np
import pytest

from apf_mujoco.planning.perception import simulate_scan
from apf_mujoco.planning.scenario import Box, scenario_from_dict
from apf_mujoco.sim.clearance_filter import (
    _nearest_admissible,
    between_rays_factor,
    sensed_clearances,
)
from apf_mujoco.sim.controller import (
    PathTracker,
    approach_speed_limit,
    limit_approach,
    moving_clearances,
    polyline_distance,
    simplify_path,
)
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


def test_back_and_forth_points_do_not_stall_the_tracker():
    # an APF sequence that oscillates: 3.9, 4.0, 4.1, 4.0, 4.1, ... then turns away
    # (traps "collinear"); the progress used to stay pinned at the first cusp
    xs = [3.0, 3.5, 3.9, 4.0] + [4.1, 4.0] * 5 + [4.3]
    pts = [[x, 1.0] for x in xs] + [[4.3, 0.9], [4.3, 0.0], [6.0, 0.0]]
    tracker = PathTracker(pts, 1.0, control_dt=CONTROL_DT)
    ps, _ = _kinematic_run(tracker, pts[0])
    assert tracker.done and np.linalg.norm(ps[-1] - pts[-1]) < 0.01
    assert polyline_distance(ps, np.array(pts)).max() < 0.02
    assert len(ps) * CONTROL_DT < 12.0


def test_progress_is_monotone_through_a_cusp():
    tracker = PathTracker([[0.0, 0.0], [1.0, 0.0], [0.2, 0.0], [0.2, 1.0]], 1.0)
    ps, _ = _kinematic_run(tracker, (0.0, 0.0))
    assert tracker.done and np.linalg.norm(ps[-1] - [0.2, 1.0]) < 0.01


def test_approach_speed_limit_stops_at_the_gap():
    gap, a, delay = 0.001, 1.4, 0.085
    c = np.array([0.0, 0.001, 0.01, 0.1, 1.0])
    u = approach_speed_limit(c, gap, a, delay)
    assert u[0] == 0.0 and u[1] == 0.0
    assert np.all(np.diff(u[1:]) > 0.0)
    # u * delay + u^2 / (2 a) is exactly the room left
    np.testing.assert_allclose(u * delay + u**2 / (2 * a), np.maximum(c - gap, 0.0), atol=1e-12)


def test_limit_approach_is_the_nearest_admissible_velocity():
    rng = np.random.default_rng(3)
    for _ in range(300):
        k = int(rng.integers(1, 4))
        ang = rng.uniform(0, 2 * np.pi, k)
        normals = np.c_[np.cos(ang), np.sin(ang)]
        limits = rng.uniform(0.0, 0.5, k) * (rng.random(k) < 0.7)
        v = rng.uniform(-1.5, 1.5, 2)
        x = limit_approach(v, normals, limits)
        assert np.all(-normals @ x <= limits + 1e-9)  # admissible
        assert np.linalg.norm(x) <= np.linalg.norm(v) + 1e-12  # never faster
        # no admissible velocity on a fine grid (and 0) is nearer
        g = np.stack(np.meshgrid(*[np.linspace(-2.2, 2.2, 177)] * 2), -1).reshape(-1, 2)
        g = np.vstack([g, [0.0, 0.0]])
        ok = np.all(-(g @ normals.T) <= limits + 1e-12, axis=1)
        assert np.linalg.norm(x - v) <= np.linalg.norm(g[ok] - v, axis=1).min() + 1e-9
    v = np.array([0.3, -0.2])
    assert np.array_equal(limit_approach(v, np.array([[0.0, 1.0]]), np.array([0.5])), v)


def _nearest_admissible_reference(v, normals, b):
    """The plain-Python enumeration the vectorised filter replaced: every candidate
    (0, the projections onto violated lines, the corners of two lines) one by one."""
    slack = normals @ v - b
    if len(b) == 0 or slack.min() >= 0.0:
        return v
    cands = [np.zeros(2)] if b.max() <= 0.0 else []
    cands += [v - slack[i] * normals[i] for i in np.flatnonzero(slack < 0.0)]
    for i in range(len(b)):
        for j in range(i + 1, len(b)):
            m = np.array([normals[i], normals[j]])
            if abs(np.linalg.det(m)) > 1e-9:
                cands.append(np.linalg.solve(m, np.array([b[i], b[j]])))
    best, best_d = None, np.inf
    for x in cands:
        if np.all(normals @ x - b >= -1e-12) and float((x - v) @ (x - v)) < best_d:
            best, best_d = x, float((x - v) @ (x - v))
    return best


def test_vectorised_filter_equals_the_plain_reference():
    """The sensed filter's tens of constraints are solved at once; the answer is
    the one-by-one enumeration's, infeasible cases included."""
    rng = np.random.default_rng(11)
    infeasible = 0
    for _ in range(800):
        k = int(rng.integers(0, 20))
        ang = rng.uniform(0, 2 * np.pi, k)
        normals = np.c_[np.cos(ang), np.sin(ang)]
        b = rng.normal(-0.3, 0.4, k)
        v = rng.normal(0.0, 1.0, 2)
        want = _nearest_admissible_reference(v, normals, b)
        got = _nearest_admissible(v, normals, b)
        if want is None:
            infeasible += 1
            assert got is None
        else:
            np.testing.assert_allclose(got, want, atol=1e-9)
    assert infeasible > 0  # both branches were met


def test_between_rays_factor_bounds_the_corner_between_two_rays():
    """A box corner whose tip falls between two of 72 rays is nearer than every hit;
    the hits' distances cut by the factor never exceed the true distance."""
    n = 72
    f = between_rays_factor(2 * np.pi / n)
    assert between_rays_factor(0.0) == 1.0 and 0.95 < f < 0.96
    box = Box((0.0, 0.0), (1.0, 0.6))  # half sides 0.5 and 0.3
    rng = np.random.default_rng(5)
    missed = 0
    for _ in range(1500):
        ang, r = rng.uniform(0, 2 * np.pi), rng.uniform(0.25, 2.5)
        o = np.array([0.5 + r * np.cos(ang), 0.3 + r * np.sin(ang)])
        if abs(o[0]) <= 0.5 and abs(o[1]) <= 0.3:
            continue
        scan = simulate_scan(o, [box], 3.0, n, yaw=float(rng.uniform(0, 2 * np.pi)))
        d = scan.distances[scan.hit]
        true = float(np.hypot(*np.maximum(np.abs(o) - [0.5, 0.3], 0.0)))
        missed += d.min() > true + 1e-6  # the nearest point fell between rays
        assert d.min() * f <= true + 1e-9
    assert missed > 300  # corners between rays were met: the factor matters


def test_sensed_clearances_keep_the_nearest_per_sector():
    p = np.array([0.0, 0.0])
    pts = np.array([[0.3, 0.0], [0.35, 0.01], [-0.32, 0.0], [0.0, 2.0], [0.0, 0.25]])
    gaps, normals = sensed_clearances(p, pts, 0.2)
    np.testing.assert_allclose(np.sort(gaps), [0.05, 0.1, 0.12])  # 2 m away: out of reach
    f = between_rays_factor(0.1)
    cut, _ = sensed_clearances(p, pts, 0.2, ray_spacing=0.1)
    np.testing.assert_allclose(np.sort(cut), np.sort([0.25, 0.3, 0.32]) * f - 0.2)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0)


def test_limit_approach_never_asks_more_than_max_speed():
    """An obstacle closing in fast (a negative limit of -1.5 m/s) asks the robot to
    move away faster than it can: with ``max_speed`` the command keeps within it
    and still obeys the static gaps, so the drive's per-axis clipping cannot bend
    it into a wall (the case of a 40 m warehouse grid that touched a box corner)."""
    normals = np.array([[0.766, 0.643], [0.174, 0.985], [0.259, -0.966], [0.174, 0.985]])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    limits = np.array([0.64, 0.32, 0.17, -1.51])
    v = np.array([1.0, 0.0])
    free = limit_approach(v, normals, limits)
    assert np.linalg.norm(free) > 2.0  # what the filter asked for before
    x = limit_approach(v, normals, limits, max_speed=1.0)
    assert np.linalg.norm(x) <= 1.0 + 1e-12
    assert np.all(-normals[:3] @ x <= limits[:3] + 1e-9)
    rng = np.random.default_rng(8)
    for _ in range(500):
        k = int(rng.integers(1, 6))
        ang = rng.uniform(0, 2 * np.pi, k)
        n = np.c_[np.cos(ang), np.sin(ang)]
        lim = rng.uniform(-2.0, 0.6, k)
        x = limit_approach(rng.uniform(-0.7, 0.7, 2), n, lim, max_speed=1.0)
        assert np.linalg.norm(x) <= 1.0 + 1e-12
        static = lim >= 0.0
        assert np.all(-n[static] @ x <= lim[static] + 1e-9)  # never into a wall


def test_limit_approach_with_obstacles_coming_closer():
    # a negative limit (an obstacle closing in): the nearest velocity that backs off
    x = limit_approach(np.array([0.0, 0.5]), np.array([[1.0, 0.0]]), np.array([-0.3]))
    np.testing.assert_allclose(x, [0.3, 0.5])
    # squeezed against a wall on the other side: nothing is admissible, the closing
    # obstacle's limit is taken as 0 (no driving into the wall)
    two = np.array([[1.0, 0.0], [-1.0, 0.0]])
    x = limit_approach(np.array([0.4, 0.5]), two, np.array([-0.3, 0.0]))
    np.testing.assert_allclose(x, [0.0, 0.5])
    # random negative limits: the nearest admissible velocity, or if there is none
    # (a fine grid finds none), the nearest with the negative limits taken as 0
    rng = np.random.default_rng(5)
    g = np.stack(np.meshgrid(*[np.linspace(-2.5, 2.5, 201)] * 2), -1).reshape(-1, 2)
    infeasible = 0
    for _ in range(300):
        k = int(rng.integers(1, 4))
        ang = rng.uniform(0, 2 * np.pi, k)
        normals = np.c_[np.cos(ang), np.sin(ang)]
        limits = rng.uniform(-0.6, 0.5, k)
        v = rng.uniform(-1.5, 1.5, 2)
        x = limit_approach(v, normals, limits)
        ok = np.all(-(g @ normals.T) <= limits + 1e-12, axis=1)
        if np.all(-normals @ x <= limits + 1e-9):
            if ok.any():
                assert np.linalg.norm(x - v) <= np.linalg.norm(g[ok] - v, axis=1).min() + 1e-9
        else:
            infeasible += 1
            assert not ok.any()
            assert np.all(-normals @ x <= np.maximum(limits, 0.0) + 1e-9)
    assert 0 < infeasible < 300


def test_moving_clearances_nearest_hit_per_obstacle_and_closing_speed():
    moving = np.array(
        [
            [2.3, 0.0, -0.5, 0.0, 0],  # obstacle 0, ahead, coming at 0.5 m/s
            [2.0, 0.0, -0.5, 0.0, 0],  # ... its hit nearest the robot
            [0.0, -1.0, 0.0, -0.4, 1],  # obstacle 1, below, moving away
        ]
    )
    gaps, normals, closing = moving_clearances(np.zeros(2), moving, 0.2)
    np.testing.assert_allclose(gaps, [1.8, 0.8])
    np.testing.assert_allclose(normals, [[-1.0, 0.0], [0.0, 1.0]])
    np.testing.assert_allclose(closing, [0.5, -0.4])
    empty = moving_clearances(np.zeros(2), np.zeros((0, 5)), 0.2)
    assert [len(a) for a in empty] == [0, 0, 0]


@pytest.mark.parametrize("gives_way", [True, False])
def test_clearance_filter_gives_way_to_a_moving_obstacle(gives_way):
    # a robot parked at its goal; a cylinder (r 0.25) crosses its spot at 0.4 m/s
    tracker = PathTracker([[0.0, 0.0], [0.0, 0.3]], 1.0, control_dt=CONTROL_DT)
    p, radius, least = np.zeros(2), 0.2, np.inf
    centre, vel, r_obs = np.array([-2.0, 0.3]), np.array([0.4, 0.0]), 0.25
    for _ in range(160):
        rel = p - centre
        d = float(np.hypot(*rel))
        hit = centre + r_obs * rel / d  # the rangefinders see its near side
        row = np.array([[*hit, *vel, 0.0]])
        gaps, normals, closing = moving_clearances(p, row, radius)
        clear = (gaps, normals, closing) if gives_way else (gaps, normals)
        c = tracker.command(p, clearances=clear)
        p = p + c * CONTROL_DT
        centre = centre + vel * CONTROL_DT
        least = min(least, float(np.hypot(*(p - centre))) - radius - r_obs)
    if gives_way:  # it backed off ahead of the cylinder, never touched
        assert least > 0.0 and p[0] > 0.5
    else:  # held as a standing obstacle, the robot waits to be hit
        assert least < 0.0


def test_clearance_filter_keeps_the_gap_in_front_of_a_wall():
    # kinematic robot driving at a wall 1 m ahead (its gap decreases with x)
    tracker = PathTracker([[0.0, 0.0], [3.0, 0.0]], 1.0, control_dt=CONTROL_DT)
    p, least = np.zeros(2), np.inf
    for _ in range(200):
        gap = 1.0 - p[0]
        c = tracker.command(p, clearances=(np.array([gap]), np.array([[-1.0, 0.0]])))
        p = p + c * CONTROL_DT
        least = min(least, 1.0 - p[0])
    assert tracker.safety_gap - 1e-9 <= least < tracker.safety_gap + 1e-3
    # sliding along the wall stays free
    tracker.reset([[p[0], 0.0], [p[0], 2.0]])
    for _ in range(60):
        c = tracker.command(p, clearances=(np.array([1.0 - p[0]]), np.array([[-1.0, 0.0]])))
        p = p + c * CONTROL_DT
    assert p[1] > 1.9 and 1.0 - p[0] >= tracker.safety_gap - 1e-9


def _clearance_of(boxes):
    """segment clearance against axis-aligned boxes (x0, y0, x1, y1), robot radius 0."""
    from apf_mujoco.planning.scenario import Box
    from apf_mujoco.planning.world import WorldView

    shapes = [Box(((x0 + x1) / 2, (y0 + y1) / 2), (x1 - x0, y1 - y0)) for x0, y0, x1, y1 in boxes]
    return WorldView.from_shapes((20.0, 20.0), 0.2, shapes)


def test_simplify_path_erases_loops_and_cusps():
    world = _clearance_of([(6.0, 6.0, 7.0, 7.0)])
    xs = [1.0, 2.0, 3.9, 4.0] + [4.1, 4.0] * 5 + [4.3]
    pts = np.array([[x, 2.0] for x in xs] + [[4.3, 3.0], [5.0, 3.2], [4.6, 3.3], [5.5, 4.0]])
    out = simplify_path(pts, world.segment_clearance, 0.05)
    assert np.array_equal(out[0], pts[0]) and np.array_equal(out[-1], pts[-1])
    steps = np.diff(out, axis=0)
    cos = np.einsum("ij,ij->i", steps[:-1], steps[1:]) / (
        np.linalg.norm(steps[:-1], axis=1) * np.linalg.norm(steps[1:], axis=1)
    )
    assert cos.min() > -0.5  # no reversal is left
    assert len(out) < len(pts) - 10
    assert world.path_clearances(out).min() >= world.path_clearances(pts).min()


def test_simplify_path_keeps_a_cusp_whose_shortcut_crosses_an_obstacle():
    # over the top of a thin wall and down the other side: the turn at the top is a
    # cusp (> 120 degrees), but the shortcut between its neighbours crosses the wall
    world = _clearance_of([(4.9, 0.0, 5.1, 6.0)])
    over = np.array([[3.0, 3.0], [5.0, 7.5], [7.0, 3.0]])
    assert world.path_clearances(over).min() > 0.0
    assert world.segment_clearance(over[0], over[2]) < 0.0
    np.testing.assert_allclose(simplify_path(over, world.segment_clearance, 0.05), over)
    # a loop round an obstacle that comes back next to where it was is a detour: cut
    loop = [[3.0, 3.5], [7.0, 3.5], [7.0, 6.5], [3.0, 6.5], [3.0, 3.55], [1.0, 3.55]]
    out = simplify_path(loop, _clearance_of([(4.0, 4.0, 6.0, 6.0)]).segment_clearance, 0.1)
    np.testing.assert_allclose(out, [[3.0, 3.5], [3.0, 3.55], [1.0, 3.55]])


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
