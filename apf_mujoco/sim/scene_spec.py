"""The MJCF scene of a case, built with MuJoCo's ``MjSpec``: the robot template
(``models/omni_base.xml``: planar omni base, slide x / slide y / hinge yaw with
velocity actuators, the ring of rangefinders), the box and cylinder obstacles,
the border walls, the mocap target, and the floor, lights and top-down camera.

:func:`apf_mujoco.sim.scene.build_scene` compiles it into a running
:class:`~apf_mujoco.sim.scene.Scene`.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np

from apf_mujoco.planning.scenario import Box, Case, Cylinder, Scenario


def _default_robot_xml() -> Path:
    """``models/omni_base.xml``, installed as the package data ``apf_mujoco.models``.

    Found through :mod:`importlib.resources` in any install (wheel, editable);
    a source tree put on ``sys.path`` without installing falls back to the
    repository's ``models/`` folder.
    """
    from importlib import resources

    try:
        found = resources.files("apf_mujoco.models") / "omni_base.xml"
    except ModuleNotFoundError:
        found = None
    if found is not None and found.is_file():
        # installed as files (never zipped), so this is a real path
        return Path(str(found))
    return Path(__file__).resolve().parents[2] / "models" / "omni_base.xml"


#: The robot template: ``models/omni_base.xml`` at the repository's top level,
#: shipped in the wheel as the package data ``apf_mujoco.models``.
DEFAULT_ROBOT_XML = _default_robot_xml()
#: Name prefix of everything that comes from the robot model.
ROBOT_PREFIX = "robot/"
#: Height of every obstacle and wall (m); obstacles span z in [0, OBSTACLE_HEIGHT].
OBSTACLE_HEIGHT = 0.5
#: Thickness of the border walls (m), which lie just outside the world rectangle.
WALL_THICKNESS = 0.2

#: Overlap (m) below which geoms merely touch: MuJoCo reports a robot placed
#: exactly against two border walls (a corner start) at -2e-13 m.
CONTACT_TOLERANCE = 1e-9
#: Height of the sensor plane above the floor: the base origin of omni_base.xml (m).
RAY_HEIGHT = 0.15
#: Offscreen framebuffer size (the video recorder renders up to this size).
OFFSCREEN_SIZE = (1280, 960)
#: Radius of the target marker (visual only).
TARGET_MARKER_RADIUS = 0.25

#: The compiler's limit on a camera's fovy is "< 180"; the spec stays below it.
_SPEC_FOVY_MAX = 179.0
_COLLIDE = 1  # contype/conaffinity bit shared by the robot, obstacles and walls
_DIST_ONLY = 1 << int(mujoco.mjtRayDataField.mjRAYDATA_DIST)


def _yaw_quat(yaw: float) -> list[float]:
    """Unit quaternion (w, x, y, z) of a rotation by ``yaw`` about +z."""
    return [math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0)]


def _ray_quat(angle: float) -> np.ndarray:
    """Quaternion turning a site's +z axis to the horizontal direction ``angle``."""
    q_y = np.array([math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0])  # z -> x
    q_z = np.array(_yaw_quat(angle))
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, q_z, q_y)
    return out


def _world_geom(spec: mujoco.MjSpec, name: str, shape: Box | Cylinder, rgba: list[float]) -> None:
    """Add a static collision geom for a scenario shape to the world body."""
    half_h = OBSTACLE_HEIGHT / 2.0
    pos = [shape.center[0], shape.center[1], half_h]
    if isinstance(shape, Box):
        spec.worldbody.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[shape.size[0] / 2.0, shape.size[1] / 2.0, half_h],
            pos=pos,
            quat=_yaw_quat(shape.yaw),
            rgba=rgba,
            contype=_COLLIDE,
            conaffinity=_COLLIDE,
        )
    else:
        spec.worldbody.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[shape.radius, half_h, 0.0],
            pos=pos,
            rgba=rgba,
            contype=_COLLIDE,
            conaffinity=_COLLIDE,
        )


def _robot_spec(path: Path, scenario: Scenario) -> mujoco.MjSpec:
    """Load the robot template and apply the scenario's robot and sensing settings."""
    child = mujoco.MjSpec.from_file(str(path))
    base = child.body("base")
    disc = child.geom("disc")
    if base is None or disc is None:
        raise ValueError(f"{path}: the robot model needs a body 'base' with a geom 'disc'")
    for jname in ("x", "y", "yaw"):
        if child.joint(jname) is None:
            raise ValueError(f"{path}: the robot model needs a joint {jname!r}")
    disc.size[0] = scenario.robot.radius
    vmax = scenario.robot.max_speed
    for aname in ("vx", "vy"):
        act = child.actuator(aname)
        if act is None:
            raise ValueError(f"{path}: the robot model needs an actuator {aname!r}")
        act.ctrllimited = True
        act.ctrlrange = [-vmax, vmax]
    n = scenario.sensing.rays
    for i in range(n):
        angle = 2.0 * math.pi * i / n
        base.add_site(
            name=f"ray_{i:03d}",
            pos=[0.0, 0.0, 0.0],
            quat=_ray_quat(angle),
            size=[0.01, 0.0, 0.0],
            rgba=[1.0, 0.8, 0.1, 0.0],  # sites are not geoms: invisible, never hit
            group=4,
        )
        child.add_sensor(
            name=f"range_{i:03d}",
            type=mujoco.mjtSensor.mjSENS_RANGEFINDER,
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            objname=f"ray_{i:03d}",
            cutoff=scenario.sensing.range,
            intprm=[_DIST_ONLY, 0, 0],
        )
    return child


def _add_visuals(spec: mujoco.MjSpec, width: float, height: float) -> None:
    """Floor material, lights, the top-down camera and the offscreen buffer size."""
    spec.visual.global_.offwidth = max(spec.visual.global_.offwidth, OFFSCREEN_SIZE[0])
    spec.visual.global_.offheight = max(spec.visual.global_.offheight, OFFSCREEN_SIZE[1])
    # Software GL (OSMesa) renders fast only without multisampling and shadows.
    spec.visual.quality.offsamples = 0
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.25, 0.25, 0.25]
    spec.visual.headlight.specular = [0.0, 0.0, 0.0]
    spec.add_texture(
        name="floor_grid",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.82, 0.84, 0.86],
        rgb2=[0.74, 0.76, 0.78],
        width=256,
        height=256,
    )
    textures = [""] * int(mujoco.mjtTextureRole.mjNTEXROLE)
    textures[int(mujoco.mjtTextureRole.mjTEXROLE_RGB)] = "floor_grid"
    # One checker square per metre: texrepeat counts repeats per unit length (texuniform).
    spec.add_material(name="floor_mat", textures=textures, texrepeat=[0.5, 0.5], texuniform=True)

    cx, cy = width / 2.0, height / 2.0
    # a slanted sun and a straight-down fill light, both without shadows
    for name, direction, diffuse in (
        ("sun", [0.3, 0.4, -1.0], [0.35, 0.35, 0.35]),
        ("fill", [0.0, 0.0, -1.0], [0.15, 0.15, 0.15]),
    ):
        spec.worldbody.add_light(
            name=name,
            type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
            pos=[cx, cy, 10.0],
            dir=direction,
            diffuse=diffuse,
            castshadow=False,
        )
    # Orthographic top-down view: identity orientation looks along -z with image x = world
    # x and image y = world y; fovy is the visible height in metres. The compiler rejects
    # any fovy >= 180 (it checks degrees, whatever the projection), so the spec holds a
    # capped placeholder and build_scene writes the real height into the compiled model.
    spec.worldbody.add_camera(
        name="top_down",
        pos=[cx, cy, max(width, height) + 5.0],
        quat=[1.0, 0.0, 0.0, 0.0],
        proj=mujoco.mjtProjection.mjPROJ_ORTHOGRAPHIC,
        fovy=min(top_down_height(width, height), _SPEC_FOVY_MAX),
    )


def top_down_height(width: float, height: float, aspect: float | None = None) -> float:
    """Visible height (m) of the orthographic ``top_down`` camera: the world, its border
    walls and a margin fit both ways at image ``aspect`` (width / height; default
    the offscreen buffer's)."""
    if aspect is None:
        aspect = OFFSCREEN_SIZE[0] / OFFSCREEN_SIZE[1]
    margin = 2.0 * WALL_THICKNESS + 0.4
    return max(height + margin, (width + margin) / aspect)


def _build_spec(scenario: Scenario, case: Case, robot_xml: Path, timestep: float) -> mujoco.MjSpec:
    width, height = scenario.world_size
    spec = mujoco.MjSpec()
    spec.modelname = f"{scenario.name}.{case.name}"
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    _add_visuals(spec, width, height)

    spec.worldbody.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        pos=[width / 2.0, height / 2.0, 0.0],
        size=[width / 2.0 + 1.0, height / 2.0 + 1.0, 0.1],
        material="floor_mat",
        contype=0,
        conaffinity=0,
    )
    t = WALL_THICKNESS
    wall_rgba = [0.35, 0.35, 0.4, 1.0]
    walls = {
        "wall_south": Box(center=(width / 2.0, -t / 2.0), size=(width + 2 * t, t)),
        "wall_north": Box(center=(width / 2.0, height + t / 2.0), size=(width + 2 * t, t)),
        "wall_west": Box(center=(-t / 2.0, height / 2.0), size=(t, height + 2 * t)),
        "wall_east": Box(center=(width + t / 2.0, height / 2.0), size=(t, height + 2 * t)),
    }
    for name, shape in walls.items():
        _world_geom(spec, name, shape, wall_rgba)
    for i, shape in enumerate(scenario.obstacles):
        _world_geom(spec, f"obstacle_{i}", shape, [0.3, 0.3, 0.34, 1.0])

    half_h = OBSTACLE_HEIGHT / 2.0
    for i, mov in enumerate(scenario.moving_obstacles):
        shape0 = mov.shape_at(0.0)
        yaw = shape0.yaw if isinstance(shape0, Box) else 0.0
        body = spec.worldbody.add_body(
            name=f"moving_obstacle_{i}",
            mocap=True,
            pos=[shape0.center[0], shape0.center[1], half_h],
            quat=_yaw_quat(yaw),
        )
        if isinstance(shape0, Box):
            body.add_geom(
                name=f"moving_obstacle_{i}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[shape0.size[0] / 2.0, shape0.size[1] / 2.0, half_h],
                rgba=[0.85, 0.3, 0.25, 1.0],
                contype=_COLLIDE,
                conaffinity=_COLLIDE,
            )
        else:
            body.add_geom(
                name=f"moving_obstacle_{i}",
                type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                size=[shape0.radius, half_h, 0.0],
                rgba=[0.85, 0.3, 0.25, 1.0],
                contype=_COLLIDE,
                conaffinity=_COLLIDE,
            )

    target = spec.worldbody.add_body(
        name="target", mocap=True, pos=[case.goal[0], case.goal[1], 0.0]
    )
    target.add_geom(
        name="target",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[TARGET_MARKER_RADIUS, 0.004, 0.0],
        pos=[0.0, 0.0, 0.005],
        rgba=[0.1, 0.75, 0.2, 1.0],
        contype=0,
        conaffinity=0,
    )

    frame = spec.worldbody.add_frame(pos=[case.start[0], case.start[1], 0.0])
    spec.attach(_robot_spec(robot_xml, scenario), frame=frame, prefix=ROBOT_PREFIX)
    return spec
