"""The MuJoCo scene builder (issue: MuJoCo closed loop): names, sizes, contacts, clearance."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest
from conftest import EXAMPLE_DIR, NO_CONTRACT_REASON, contract_files

from apf_mujoco.planning.scenario import Box, Cylinder, load_scenario, scenario_from_dict
from apf_mujoco.sim.scene import OBSTACLE_HEIGHT, RAY_HEIGHT, build_scene

EXAMPLE_FILES = sorted(EXAMPLE_DIR.glob("*.yaml"))
#: The contract files of ../shared/scenarios, when they are beside the repository.
CONTRACT_FILES = contract_files()
SCENARIO_FILES = [
    *(pytest.param(p, id=f"example-{p.stem}") for p in EXAMPLE_FILES),
    *(pytest.param(p, id=f"contract-{p.stem}") for p in CONTRACT_FILES),
]
if not CONTRACT_FILES:
    SCENARIO_FILES.append(
        pytest.param(None, id="contract", marks=pytest.mark.skip(reason=NO_CONTRACT_REASON))
    )


def _custom(**overrides):
    data = {
        "format": 1,
        "name": "custom",
        "world": {"size": [10.0, 8.0]},
        "robot": {"radius": 0.35, "max_speed": 0.7},
        "sensing": {"range": 2.5, "rays": 36},
        "obstacles": [
            {"type": "box", "center": [5.0, 4.0], "size": [2.0, 1.0], "yaw": 0.5},
            {"type": "cylinder", "center": [2.0, 6.0], "radius": 0.5},
        ],
        "moving_obstacles": [
            {
                "type": "box",
                "size": [0.6, 0.4],
                "yaw": 0.3,
                "path": [[8, 1], [8, 7]],
                "speed": 0.5,
                "loop": True,
            },
        ],
        "cases": [{"name": "c", "start": [1.0, 1.0], "goal": [9.0, 7.0]}],
    }
    data.update(overrides)
    return scenario_from_dict(data)


def _names(model: mujoco.MjModel, obj: mujoco.mjtObj, n: int) -> list[str]:
    return [mujoco.mj_id2name(model, obj, i) or "" for i in range(n)]


def test_example_scenario_files_exist():
    assert [p.stem for p in EXAMPLE_FILES] == [
        "dynamic",
        "paper_like",
        "sensed_rules",
        "traps",
        "unreachable",
    ]


@pytest.mark.parametrize("path", SCENARIO_FILES)
def test_builds_every_scenario_file(path):
    scn = load_scenario(path)
    case = scn.cases[0]
    scene = build_scene(scn, case)
    m = scene.model
    bodies = _names(m, mujoco.mjtObj.mjOBJ_BODY, m.nbody)
    geoms = _names(m, mujoco.mjtObj.mjOBJ_GEOM, m.ngeom)
    for names in (bodies, geoms):
        assert all(names), names
        assert len(set(names)) == len(names), names
    assert {"world", "target", "robot/base"} <= set(bodies)
    expected_geoms = {"floor", "target", "robot/disc"}
    expected_geoms |= {f"wall_{s}" for s in ("north", "south", "east", "west")}
    expected_geoms |= {f"obstacle_{i}" for i in range(len(scn.obstacles))}
    expected_geoms |= {f"moving_obstacle_{i}" for i in range(len(scn.moving_obstacles))}
    assert expected_geoms <= set(geoms)
    assert {f"moving_obstacle_{i}" for i in range(len(scn.moving_obstacles))} <= set(bodies)
    # robot from the scenario
    assert scene.robot_radius == pytest.approx(scn.robot.radius)
    for a in (scene.actuator_x, scene.actuator_y):
        np.testing.assert_allclose(
            m.actuator_ctrlrange[a], [-scn.robot.max_speed, scn.robot.max_speed]
        )
    rf = m.sensor_type == mujoco.mjtSensor.mjSENS_RANGEFINDER
    assert rf.sum() == scn.sensing.rays == scene.n_rays
    np.testing.assert_allclose(m.sensor_cutoff[rf], scn.sensing.range)
    np.testing.assert_allclose(scene.robot_xy(), case.start)
    np.testing.assert_allclose(scene.target_xy(), case.goal)
    # cameras, offscreen buffer
    cams = _names(m, mujoco.mjtObj.mjOBJ_CAMERA, m.ncam)
    assert {"top_down", "robot/tracking"} <= set(cams)
    assert m.vis.global_.offwidth >= 1280 and m.vis.global_.offheight >= 960
    assert m.nlight >= 1
    assert scene.min_clearance() > 0.0
    assert not scene.in_collision()


def test_robot_settings_follow_the_scenario():
    scn = _custom()
    scene = build_scene(scn, scn.cases[0])
    m = scene.model
    assert m.geom_size[scene.robot_geom_id, 0] == pytest.approx(0.35)
    assert m.geom_type[scene.robot_geom_id] == mujoco.mjtGeom.mjGEOM_CYLINDER
    np.testing.assert_allclose(m.actuator_ctrlrange[scene.actuator_x], [-0.7, 0.7])
    assert scene.n_rays == 36 and scene.sensing_range == pytest.approx(2.5)
    # the robot came in through MjSpec.attach: everything of it carries the prefix
    assert m.body(scene.robot_body_id).name == "robot/base"
    assert [m.actuator(i).name for i in range(m.nu)] == ["robot/vx", "robot/vy", "robot/yaw_hold"]
    # commands are clipped to the actuator range
    scene.set_command(5.0, -5.0)
    np.testing.assert_allclose(scene.data.ctrl[[scene.actuator_x, scene.actuator_y]], [0.7, -0.7])
    # the base floats: no z joint, its disc stays clear of the floor
    assert m.njnt == 3
    assert scene.data.geom_xpos[scene.robot_geom_id, 2] == pytest.approx(RAY_HEIGHT)


def test_obstacle_geometry_matches_the_scenario():
    scn = _custom()
    scene = build_scene(scn, scn.cases[0])
    m, d = scene.model, scene.data
    box = scn.obstacles[0]
    g = scene.static_obstacle_geom_ids
    np.testing.assert_allclose(m.geom_size[g[0]], [1.0, 0.5, OBSTACLE_HEIGHT / 2])
    np.testing.assert_allclose(d.geom_xpos[g[0]], [5.0, 4.0, OBSTACLE_HEIGHT / 2])
    xaxis = d.geom_xmat[g[0]].reshape(3, 3)[:, 0]
    assert math.atan2(xaxis[1], xaxis[0]) == pytest.approx(box.yaw)
    np.testing.assert_allclose(m.geom_size[g[1], :2], [0.5, OBSTACLE_HEIGHT / 2])
    assert m.geom_type[g[1]] == mujoco.mjtGeom.mjGEOM_CYLINDER
    for gid in [*scene.obstacle_geom_ids, scene.robot_geom_id]:
        assert m.geom_contype[gid] == 1 and m.geom_conaffinity[gid] == 1
    for name in ("target", "floor"):
        gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)
        assert m.geom_contype[gid] == 0 and m.geom_conaffinity[gid] == 0
    # walls: inner faces on the world border
    w, h = scn.world_size
    for name, (axis, face) in {
        "wall_south": (1, 0.0),
        "wall_north": (1, h),
        "wall_west": (0, 0.0),
        "wall_east": (0, w),
    }.items():
        gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)
        centre, half = d.geom_xpos[gid, axis], m.geom_size[gid, axis]
        assert min(abs(centre - half - face), abs(centre + half - face)) < 1e-12


def test_moving_obstacles_follow_shape_at():
    scn = _custom()
    scene = build_scene(scn, scn.cases[0])
    mov = scn.moving_obstacles[0]
    gid = scene.moving_obstacle_geom_ids[0]
    for t in (0.0, 3.3, 14.0):
        scene.set_moving_obstacles(t)
        shape = mov.shape_at(t)
        np.testing.assert_allclose(scene.data.geom_xpos[gid, :2], shape.center, atol=1e-12)
        xaxis = scene.data.geom_xmat[gid].reshape(3, 3)[:, 0]
        assert math.atan2(xaxis[1], xaxis[0]) == pytest.approx(shape.yaw)
    # animated stepping moves it with time
    scene.reset()
    scene.step(500, animate=True)
    np.testing.assert_allclose(scene.data.geom_xpos[gid, :2], mov.shape_at(scene.time).center)


def _expected_clearance(scn, p, t=0.0) -> float:
    """Independent planar clearance: shapely polygons of every shape, walls as the border."""
    from shapely.geometry import Point, Polygon

    r = scn.robot.radius
    w, h = scn.world_size
    best = min(p[0], p[1], w - p[0], h - p[1]) - r
    shapes = [*scn.obstacles, *(m.shape_at(t) for m in scn.moving_obstacles)]
    for s in shapes:
        if isinstance(s, Cylinder):
            gap = math.dist(p, s.center) - s.radius
        else:
            poly = Polygon(Box.corners(s))
            gap = poly.exterior.distance(Point(p))
            if poly.contains(Point(p)):
                gap = -gap
        best = min(best, gap - r)
    return best


def test_min_clearance_is_exact():
    scn = _custom()
    scene = build_scene(scn, scn.cases[0])
    rng = np.random.default_rng(7)
    for p in rng.uniform([0.4, 0.4], [9.6, 7.6], size=(60, 2)):
        scene.place_robot(p)
        assert scene.min_clearance() == pytest.approx(_expected_clearance(scn, p), abs=1e-9)
    # and agrees with MuJoCo's own distance query where the robot is near the box
    scene.place_robot((5.0, 5.2))
    g = int(scene.static_obstacle_geom_ids[0])
    dist = mujoco.mj_geomDistance(scene.model, scene.data, scene.robot_geom_id, g, 10.0, None)
    assert scene.obstacle_clearances()[4] == pytest.approx(dist, abs=1e-6)


def test_obstacle_gap_normals_are_the_gradient_of_the_gaps():
    # the tracker's clearance filter steers by these normals
    scn = _custom()
    scene = build_scene(scn, scn.cases[0])
    rng = np.random.default_rng(11)
    dx, dy = np.array([1e-6, 0.0]), np.array([0.0, 1e-6])
    for p in rng.uniform([-0.5, -0.5], [10.5, 8.5], size=(80, 2)):
        gaps, normals = scene.obstacle_gaps(p)
        np.testing.assert_allclose(gaps, scene.obstacle_clearances(p))
        np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0)
        fd = np.stack(
            [
                (scene.obstacle_gaps(p + dx)[0] - gaps) / 1e-6,
                (scene.obstacle_gaps(p + dy)[0] - gaps) / 1e-6,
            ],
            axis=1,
        )
        np.testing.assert_allclose(fd, normals, atol=1e-4)
    scene.place_robot((1.0, 1.0))
    np.testing.assert_allclose(scene.obstacle_gaps()[0], scene.obstacle_clearances())
    # omni_base.xml: 5 kg on velocity drives with kv = 500 -> 10 ms
    assert scene.drive_time_constant == pytest.approx(0.01)


def test_contacts_with_obstacles_walls_and_moving_obstacles():
    scn = _custom()
    scene = build_scene(scn, scn.cases[0])
    scene.place_robot((1.0, 1.0))
    assert scene.robot_contacts() == [] and not scene.in_collision()
    scene.place_robot((2.0, 6.0 - 0.5 - 0.34))  # overlaps the cylinder by 1 cm
    assert ("robot/disc", "obstacle_1") in scene.robot_contacts()
    assert scene.in_collision()
    scene.place_robot((5.0, 4.0))  # inside the rotated box
    assert ("robot/disc", "obstacle_0") in scene.robot_contacts()
    scene.place_robot((10.0 - 0.34, 4.0))
    assert scene.robot_contacts() == [("robot/disc", "wall_east")]
    # above the (rotated) moving box at t = 0: 1 cm overlap, then 1 cm apart
    for gap, touching in ((-0.01, True), (0.01, False)):
        lo, hi = 1.0, 3.0  # bisect the height with that clearance
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if _expected_clearance(scn, (8.0, mid)) < gap else (lo, mid)
        scene.place_robot((8.0, hi))
        assert scene.min_clearance() == pytest.approx(gap, abs=1e-9)
        assert scene.in_collision() is touching
        if touching:
            assert scene.robot_contacts() == [("robot/disc", "moving_obstacle_0")]


def test_actuators_drive_the_robot_and_stop_at_a_wall():
    scn = _custom()
    scene = build_scene(scn, scn.cases[0])
    scene.place_robot((1.0, 7.0))  # a free lane towards the east wall
    scene.set_command(0.7, 0.0)
    scene.step(500)  # 1 s: reaches the commanded speed within a few time constants
    np.testing.assert_allclose(scene.robot_velocity(), [0.7, 0.0], atol=1e-6)
    assert scene.robot_xy()[0] == pytest.approx(1.0 + 0.7 * 1.0, abs=0.02)
    assert abs(scene.robot_yaw()) < 1e-9
    # head-on into the east wall: the run stops at the first contact
    scene.set_command(0.7, 0.0)
    taken = scene.step(20_000, stop_on_contact=True)
    assert taken < 20_000
    assert scene.robot_contacts() == [("robot/disc", "wall_east")]
    assert scene.robot_xy()[0] > 10.0 - 0.35 - 0.01


def test_min_clearance_from_the_near_geoms_is_the_least_over_every_geom():
    """:class:`~apf_mujoco.sim.nearest_gap.NearestGap` measures only the geoms
    near the robot: along a random walk with jumps through a 30 m grid world
    (500 boxes) with a moving obstacle, it gives exactly the least gap over
    every geom, and measures them all only rarely."""
    from apf_mujoco.bench.families import family_scenario

    scn = family_scenario("grid", size=30.0, seed=3, n_cases=1, movers=1)
    scene = build_scene(scn, scn.cases[0])
    rng = np.random.default_rng(0)
    xy = np.array(scn.cases[0].start, dtype=float)
    queries = 0
    for k in range(2000):
        step = rng.normal(0.0, 0.05, 2) if rng.random() > 0.02 else rng.uniform(-10, 10, 2)
        xy = np.clip(xy + step, 0.05, 29.95)
        scene.place_robot(xy)
        if k % 40 == 0:
            scene.set_moving_obstacles(k * 0.05)
        assert scene.min_clearance() == float(np.min(scene.obstacle_clearances()))
        queries += 1
    assert len(scene.obstacle_geom_ids) > 400
    assert scene._nearest.full_measures <= 0.05 * queries


def test_static_geoms_are_not_recomputed_and_the_motion_is_the_same():
    """:func:`~apf_mujoco.sim.scene.skip_static_kinematics`: on in every built
    scene, a static geom's pose is not recomputed by a step (a geom moved in the
    model after the build stays where it was made; the robot and the mocap
    movers move), with it off every step recomputes it; and a partially known
    episode (rays, the clearance check, a moving obstacle) drives the same to
    the bit either way."""
    from apf_mujoco.sim.episode import run_episode
    from apf_mujoco.sim.scene import skip_static_kinematics

    scn = _custom()
    scene = build_scene(scn, scn.cases[0])
    m, d = scene.model, scene.data
    from apf_mujoco.sim.scene import SLEEP_SKIPS_STATIC_FROM, _version

    if _version(mujoco.__version__) < SLEEP_SKIPS_STATIC_FROM:
        assert not skip_static_kinematics(m)
        pytest.skip(f"MuJoCo {mujoco.__version__}: static poses computed every step")
    assert m.opt.enableflags & int(mujoco.mjtEnableBit.mjENBL_SLEEP)  # on in every scene
    box = int(scene.static_obstacle_geom_ids[0])
    made = d.geom_xpos[box].copy()
    m.geom_pos[box, 0] += 1.0
    scene.set_command(0.5, 0.0)
    scene.step(5)
    assert np.array_equal(d.geom_xpos[box], made)
    assert scene.robot_xy()[0] > 1.0
    skip_static_kinematics(m, on=False)
    scene.step(1)
    assert d.geom_xpos[box][0] == pytest.approx(made[0] + 1.0)

    case = dataclasses.replace(scn.cases[0], knowledge="partial", time_limit=30.0)
    runs = []
    for on in (True, False):
        scene = build_scene(scn, case)
        skip_static_kinematics(scene.model, on=on)
        runs.append(run_episode(scn, case, scene=scene, record_rangefinders=True))
    assert runs[0].success and runs[0].sim_time_s > 5.0
    assert runs[0].path == runs[1].path
    assert runs[0].contacts == runs[1].contacts
    assert runs[0].rangefinder_log == runs[1].rangefinder_log


def test_static_geoms_are_computed_every_step_before_the_checked_mujoco(monkeypatch):
    """Before :data:`~apf_mujoco.sim.scene.SLEEP_SKIPS_STATIC_FROM` the scene steps
    as it always did: sleeping stays off."""
    from apf_mujoco.sim.scene import skip_static_kinematics

    monkeypatch.setattr(mujoco, "__version__", "4.1.9")
    scn = _custom()
    scene = build_scene(scn, scn.cases[0])
    assert not skip_static_kinematics(scene.model)
    flag = getattr(mujoco.mjtEnableBit, "mjENBL_SLEEP", 0)
    assert not scene.model.opt.enableflags & int(flag)
