"""Build the MuJoCo world of one scenario case and wrap it in a small :class:`Scene` API.

:func:`build_scene` assembles the model with :class:`mujoco.MjSpec`
(:mod:`apf_mujoco.sim.scene_spec`):

* a floor (visual only: ``contype = conaffinity = 0``; the base floats on its slide
  joints at a fixed height, so it needs no floor contact);
* four border walls ``wall_south/north/west/east``: boxes just outside
  ``[0, W] x [0, H]`` (their inner faces lie exactly on the world border);
* the static obstacles ``obstacle_<i>`` (boxes rotated by ``yaw``, vertical cylinders),
  all :data:`OBSTACLE_HEIGHT` tall, with collision;
* the moving obstacles: mocap bodies ``moving_obstacle_<i>`` with a collision geom of
  the same name, placed at ``shape_at(0)``;
* the target: a mocap body ``target`` with a flat visual-only disc on the floor (below
  the sensor plane, so the rangefinders never see it);
* the robot: ``models/omni_base.xml`` loaded with :meth:`mujoco.MjSpec.from_file`,
  customised (disc radius, actuator ctrlrange, a ring of ``sensing.rays``
  rangefinders with ``cutoff = sensing.range``) and attached with
  :meth:`mujoco.MjSpec.attach` under the prefix ``robot/`` at ``case.start``;
* cameras ``top_down`` (orthographic, covers the whole world at any size: its
  height in metres is set on the compiled model, as the compiler takes fovy for
  degrees and rejects 180 or more) and ``robot/tracking``
  (follows the robot), two lights, and an offscreen buffer of at least 1280x960.

Stepping uses the split :func:`mujoco.mj_step2` + :func:`mujoco.mj_step1` cycle, so that
after every :meth:`Scene.step` the contacts, sensor readings and body poses describe
the *current* state (a plain ``mj_step`` leaves them describing the state before the
last integration). Commands reach the robot only through its velocity actuators.

Rangefinder conventions: every ray starts at the robot centre (the sites sit at the
base origin), so a reading is the distance from the robot centre, not from the disc
edge. MuJoCo reports -1 for "nothing hit" and clips readings to the cutoff;
:meth:`Scene.rangefinder_distances` maps both cases to ``inf``. The rays ignore the
robot because MuJoCo excludes geoms of the body the sensor site is attached to.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from apf_mujoco.planning.scenario import Box, Case, Scenario
from apf_mujoco.sim.nearest_gap import NearestGap
from apf_mujoco.sim.ray_ring import RayRing
from apf_mujoco.sim.scene_spec import (
    CONTACT_TOLERANCE,
    DEFAULT_ROBOT_XML,
    OBSTACLE_HEIGHT,
    OFFSCREEN_SIZE,
    RAY_HEIGHT,
    ROBOT_PREFIX,
    TARGET_MARKER_RADIUS,
    WALL_THICKNESS,
    _build_spec,
    _default_robot_xml,  # noqa: F401 (re-exported: where the robot template is found)
    _yaw_quat,
    top_down_height,
)

__all__ = [
    "CONTACT_TOLERANCE",
    "DEFAULT_ROBOT_XML",
    "OBSTACLE_HEIGHT",
    "OFFSCREEN_SIZE",
    "RAY_HEIGHT",
    "ROBOT_PREFIX",
    "SLEEP_SKIPS_STATIC_FROM",
    "TARGET_MARKER_RADIUS",
    "WALL_THICKNESS",
    "Scene",
    "build_scene",
    "skip_static_kinematics",
    "top_down_height",
]


@dataclass
class Scene:
    """A compiled scenario case: MuJoCo model and data plus the ids the simulation needs.

    Positions are world-frame metres. The robot's x/y slide joints are zero at
    ``case.start``; :meth:`robot_xy` adds that origin back.
    """

    scenario: Scenario
    case: Case
    model: mujoco.MjModel
    data: mujoco.MjData
    #: World (x, y) of the robot when its slide joints read zero (``case.start``).
    robot_origin: np.ndarray
    #: qpos / qvel addresses of the robot joints, in the order x, y, yaw.
    robot_qpos_adr: np.ndarray
    robot_qvel_adr: np.ndarray
    robot_body_id: int
    robot_geom_id: int
    #: Actuator ids of the x and y velocity drives and the yaw hold servo.
    actuator_x: int
    actuator_y: int
    actuator_yaw: int
    #: ``data.sensordata[rangefinder_adr]`` holds the raw rangefinder readings, ray i first.
    rangefinder_adr: slice
    rangefinder_site_ids: np.ndarray
    target_mocap_id: int
    moving_obstacle_mocap_ids: tuple[int, ...]
    #: Geoms the robot must not touch: walls, static obstacles and moving obstacles.
    obstacle_geom_ids: np.ndarray
    wall_geom_ids: np.ndarray
    static_obstacle_geom_ids: np.ndarray
    moving_obstacle_geom_ids: np.ndarray
    _clearance_arrays: tuple[np.ndarray, ...] = field(init=False, repr=False)
    _moving_rows: np.ndarray = field(init=False, repr=False)
    _nearest: NearestGap = field(init=False, repr=False)
    _ring: RayRing | None = field(init=False, repr=False)

    def __post_init__(self) -> None:
        # Per obstacle geom: centre (x, y), in-plane axes (2x2), half sizes, rounding.
        # A cylinder is a zero-size "box" rounded by its radius; static rows never change.
        m, d = self.model, self.data
        ids = self.obstacle_geom_ids
        mujoco.mj_kinematics(m, d)
        is_box = m.geom_type[ids] == mujoco.mjtGeom.mjGEOM_BOX
        half = np.where(is_box[:, None], m.geom_size[ids, :2], 0.0)
        rounding = np.where(is_box, 0.0, m.geom_size[ids, 0])
        centre = d.geom_xpos[ids, :2].copy()
        axes = d.geom_xmat[ids].reshape(-1, 3, 3)[:, :2, :2].copy()
        self._clearance_arrays = (centre, axes, half, rounding)
        self._moving_rows = np.flatnonzero(np.isin(ids, self.moving_obstacle_geom_ids))
        self._ring = RayRing.of(m, self.rangefinder_adr, self.rangefinder_site_ids)
        self._nearest = NearestGap(
            centre, axes, half, rounding, self._moving_rows, self.robot_radius, self._gaps_of
        )

    # ------------------------------------------------------------------ properties
    @property
    def timestep(self) -> float:
        """Physics time step (s)."""
        return float(self.model.opt.timestep)

    @property
    def time(self) -> float:
        """Simulated time (s)."""
        return float(self.data.time)

    @property
    def robot_radius(self) -> float:
        return float(self.model.geom_size[self.robot_geom_id, 0])

    @property
    def max_speed(self) -> float:
        """Per-axis command limit of the x/y drives (= scenario ``robot.max_speed``)."""
        return float(self.model.actuator_ctrlrange[self.actuator_x, 1])

    @property
    def sensing_range(self) -> float:
        return float(self.model.sensor_cutoff[self.rangefinder_adr.start])

    @property
    def n_rays(self) -> int:
        return self.rangefinder_adr.stop - self.rangefinder_adr.start

    def geom_name(self, geom_id: int) -> str:
        return mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, geom_id) or ""

    # ------------------------------------------------------------------- robot state
    def robot_xy(self) -> np.ndarray:
        """Robot centre (x, y) in the world frame."""
        return self.robot_origin + self.data.qpos[self.robot_qpos_adr[:2]]

    def robot_yaw(self) -> float:
        return float(self.data.qpos[self.robot_qpos_adr[2]])

    def robot_velocity(self) -> np.ndarray:
        """Robot velocity (vx, vy) in the world frame."""
        return self.data.qvel[self.robot_qvel_adr[:2]].copy()

    # ----------------------------------------------------------------------- control
    def set_command(self, vx: float, vy: float) -> None:
        """Set the velocity set-points of the x/y drives (clipped to +-max_speed each)."""
        vmax = self.max_speed
        self.data.ctrl[self.actuator_x] = min(max(float(vx), -vmax), vmax)
        self.data.ctrl[self.actuator_y] = min(max(float(vy), -vmax), vmax)

    def step(
        self,
        n: int = 1,
        *,
        stop_on_contact: bool = False,
        animate: bool = False,
        sense: bool = True,
    ) -> int:
        """Advance ``n`` physics steps; return how many were taken.

        After the call, contacts and poses describe the current state, and so do the
        rangefinder readings if ``sense`` (they are computed on the last of the ``n``
        steps only: ray casting is most of the cost of a step). With ``animate`` the
        moving obstacles and the target (if the case gives it a motion) are put where
        their motions are at each new time, before contacts are computed. With
        ``stop_on_contact`` it stops right after the first step that ends with the
        robot touching something (sensors are then not refreshed).
        """
        m, d = self.model, self.data
        motion = self.case.target_motion
        flags = m.opt.disableflags
        no_sensors = flags | int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        cast = self._ring is not None  # the ring cast by mj_multiRay, not the sensor stage
        try:
            for k in range(n):
                sensed = sense and k == n - 1
                m.opt.disableflags = flags if (sensed and not cast) else no_sensors
                mujoco.mj_step2(m, d)
                if animate:
                    if self.moving_obstacle_mocap_ids:
                        self.set_moving_obstacles(d.time, refresh=False)
                    if motion is not None:
                        self.set_target(motion.position_at(d.time), refresh=False)
                mujoco.mj_step1(m, d)
                if sensed and cast:
                    self._ring.cast(m, d)
                if stop_on_contact and d.ncon and self.in_collision():
                    return k + 1
        finally:
            m.opt.disableflags = flags
        return n

    def forward(self) -> None:
        """Recompute contacts, sensors and poses for the current state (no time advance).

        Needed after writing mocap poses or qpos directly; :meth:`set_target` and
        :meth:`set_moving_obstacles` call it unless told not to.
        """
        mujoco.mj_step1(self.model, self.data)

    def reset(self) -> None:
        """Back to t = 0: robot at ``case.start`` at rest, target and obstacles at t = 0."""
        mujoco.mj_resetData(self.model, self.data)
        self.set_target(self.case.goal, refresh=False)
        self.set_moving_obstacles(0.0, refresh=False)
        self.forward()

    def place_robot(self, xy: tuple[float, float] | np.ndarray, yaw: float = 0.0) -> None:
        """Put the robot at ``xy`` at rest by writing qpos (tests and set-up only).

        The episode runner never calls this: it moves the robot only via actuators.
        """
        q = self.robot_qpos_adr
        self.data.qpos[q[0]] = float(xy[0]) - self.robot_origin[0]
        self.data.qpos[q[1]] = float(xy[1]) - self.robot_origin[1]
        self.data.qpos[q[2]] = yaw
        self.data.qvel[self.robot_qvel_adr] = 0.0
        self.forward()

    # ------------------------------------------------------------------ mocap bodies
    def set_target(self, xy: tuple[float, float] | np.ndarray, *, refresh: bool = True) -> None:
        """Move the target marker to ``xy`` (visual only)."""
        self.data.mocap_pos[self.target_mocap_id, :2] = (float(xy[0]), float(xy[1]))
        if refresh:
            self.forward()

    def target_xy(self) -> np.ndarray:
        return self.data.mocap_pos[self.target_mocap_id, :2].copy()

    def set_moving_obstacles(self, t: float, *, refresh: bool = True) -> None:
        """Place every moving obstacle where ``MovingObstacle.shape_at(t)`` says."""
        for mocap_id, mov in zip(
            self.moving_obstacle_mocap_ids, self.scenario.moving_obstacles, strict=True
        ):
            shape = mov.shape_at(t)
            self.data.mocap_pos[mocap_id, :2] = shape.center
            if isinstance(shape, Box):
                self.data.mocap_quat[mocap_id] = _yaw_quat(shape.yaw)
        if refresh and self.moving_obstacle_mocap_ids:
            self.forward()

    # -------------------------------------------------------------------- sensing
    def rangefinder_raw(self) -> np.ndarray:
        """MuJoCo's readings: distance from the robot centre, -1 or the cutoff if no hit."""
        return self.data.sensordata[self.rangefinder_adr].copy()

    def rangefinder_distances(self) -> np.ndarray:
        """Distance from the robot centre along each ray; ``inf`` where nothing is in range.

        Ray ``i`` points at world angle ``robot_yaw() + 2 pi i / n_rays``
        (see :meth:`ray_directions`). A raw reading of -1 (no hit) or >= the cutoff
        (MuJoCo clips farther hits to the cutoff) becomes ``inf``.
        """
        raw = self.rangefinder_raw()
        raw[(raw < 0.0) | (raw >= self.sensing_range)] = np.inf
        return raw

    def ray_origins(self) -> np.ndarray:
        """(n_rays, 2) world (x, y) of the ray origins (all at the robot centre)."""
        return self.data.site_xpos[self.rangefinder_site_ids, :2].copy()

    def ray_directions(self) -> np.ndarray:
        """(n_rays, 2) unit world-frame directions of the rays (site z axes)."""
        zaxis = self.data.site_xmat[self.rangefinder_site_ids].reshape(-1, 3, 3)[:, :, 2]
        return zaxis[:, :2] / np.linalg.norm(zaxis[:, :2], axis=1, keepdims=True)

    def rangefinder_hits(self) -> np.ndarray:
        """(K, 2) world-frame hit points of the K rays that hit something in range."""
        dist = self.rangefinder_distances()
        hit = np.isfinite(dist)
        return self.ray_origins()[hit] + dist[hit, None] * self.ray_directions()[hit]

    # ------------------------------------------------------------ contacts, clearance
    def in_collision(self) -> bool:
        """True if the robot geom is in contact with any geom (current state).

        A contact counts when the geoms overlap by more than
        :data:`CONTACT_TOLERANCE`: a robot placed exactly ``robot.radius`` from a
        wall (which SCENARIO.md allows) touches it at round-off depth only."""
        return bool(self.robot_contacts())

    def robot_contacts(self) -> list[tuple[str, str]]:
        """Geoms overlapping the robot by more than :data:`CONTACT_TOLERANCE`, as
        unique ``(robot geom name, other geom name)`` pairs.

        One pair per touching geom (MuJoCo may report several contact points per pair),
        in the order MuJoCo lists the contacts.
        """
        d = self.data
        out: list[tuple[str, str]] = []
        for i in range(d.ncon):
            if d.contact.dist[i] >= -CONTACT_TOLERANCE:
                continue  # touching at round-off depth: no contact
            g1, g2 = (int(g) for g in d.contact.geom[i])
            if g1 == self.robot_geom_id:
                pair = (self.geom_name(g1), self.geom_name(g2))
            elif g2 == self.robot_geom_id:
                pair = (self.geom_name(g2), self.geom_name(g1))
            else:
                continue
            if pair not in out:
                out.append(pair)
        return out

    def obstacle_clearances(self, xy: np.ndarray | None = None) -> np.ndarray:
        """Signed planar gap (m) between the robot disc and each geom of ``obstacle_geom_ids``.

        Computed analytically in the x-y plane from MuJoCo's current geom poses (so
        moving obstacles count where they are now): the signed distance from the robot
        centre (or ``xy``) to each rotated rectangle (boxes) or disc (cylinders), minus
        the robot radius. Negative means overlap.
        """
        q, _ = self._local(xy)
        return self._gap(q)

    def obstacle_gaps(self, xy: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`obstacle_clearances` and, per geom, the unit normal (n, 2) pointing from
        the geom to the robot: the direction in which that gap grows fastest (its gradient).
        """
        q, local = self._local(xy)
        sign = np.where(local >= 0.0, 1.0, -1.0)
        out = np.maximum(q, 0.0)
        outside = np.sqrt(np.sum(out**2, axis=1))
        # gradient in the geom frame: towards the nearest point outside, else the
        # axis of the nearest face inside (a cylinder is a point rounded by its radius)
        grad = np.where(
            (outside > 1e-12)[:, None],
            sign * out / np.maximum(outside, 1e-12)[:, None],
            sign * (np.arange(2)[None, :] == np.argmax(q, axis=1)[:, None]),
        )
        axes = self._clearance_arrays[1]
        return self._gap(q), np.einsum("nij,nj->ni", axes, grad)

    def _moved(self) -> tuple[np.ndarray, ...]:
        """The clearance rows, the moving geoms' where they are now."""
        d = self.data
        ids = self.obstacle_geom_ids
        centre, axes, _, _ = arrays = self._clearance_arrays
        moving = self._moving_rows
        if len(moving):
            centre[moving] = d.geom_xpos[ids[moving], :2]
            axes[moving] = d.geom_xmat[ids[moving]].reshape(-1, 3, 3)[:, :2, :2]
        return arrays

    def _local(
        self, xy: np.ndarray | None, rows: np.ndarray | slice = slice(None)
    ) -> tuple[np.ndarray, np.ndarray]:
        """Per geom (of ``rows``): ``|local| - half size`` and the robot centre (or
        ``xy``) in its frame."""
        centre, axes, half, _ = self._moved()
        rel = (self.robot_xy() if xy is None else np.asarray(xy, dtype=float)) - centre[rows]
        # rel in each geom's frame: local_j = sum_i R_ij rel_i (R's columns = geom axes)
        local = np.einsum("nij,ni->nj", axes[rows], rel)
        return np.abs(local) - half[rows], local

    def _gap(self, q: np.ndarray, rows: np.ndarray | slice = slice(None)) -> np.ndarray:
        outside = np.sqrt(np.sum(np.maximum(q, 0.0) ** 2, axis=1))
        inside = np.minimum(np.max(q, axis=1), 0.0)
        return outside + inside - self._clearance_arrays[3][rows] - self.robot_radius

    def _gaps_of(self, rows: np.ndarray, xy: np.ndarray) -> np.ndarray:
        """:meth:`obstacle_clearances` of the geoms of ``rows`` only."""
        return self._gap(self._local(xy, rows)[0], rows)

    @property
    def drive_time_constant(self) -> float:
        """Response time (s) of the x velocity drive: robot mass / kv (first order)."""
        m = self.model
        kv = float(m.actuator_gainprm[self.actuator_x, 0])
        mass = float(m.body_subtreemass[self.robot_body_id])
        return mass / kv if kv > 0 else 0.0

    def min_clearance(self) -> float:
        """Smallest gap (m) between the robot disc and any wall or obstacle; < 0 overlaps
        (exactly the least of :meth:`obstacle_clearances`, measured on the geoms
        near the robot: :class:`~apf_mujoco.sim.nearest_gap.NearestGap`)."""
        return self._nearest.least(self.robot_xy())


#: The MuJoCo release from which :func:`skip_static_kinematics` is used.
SLEEP_SKIPS_STATIC_FROM = (4, 2)


def _version(text: str) -> tuple[int, ...]:
    """``"4.2.0"`` -> ``(4, 2, 0)`` (a part that is not a number ends it)."""
    out = []
    for part in text.split("."):
        if not part.isdigit():
            break
        out.append(int(part))
    return tuple(out)


def skip_static_kinematics(model: mujoco.MjModel, on: bool = True) -> bool:
    """Let MuJoCo skip the static geoms' poses every step (``on``), or compute them all.

    The obstacles are geoms of the world body: without this, every physics step
    recomputes the pose of each of them (72 us a step for the 8000 cylinders of a
    200 m forest, most of the step). MuJoCo's sleeping (``mjENBL_SLEEP``) skips
    static bodies; no tree is allowed to sleep (``mjSLEEP_NEVER``), so nothing
    else changes and the motion is the same to the bit
    (``tests/test_sim_scene.py``). Static poses are computed when ``MjData`` is
    made and at every reset. Returns whether it is on: ``False`` before MuJoCo
    :data:`SLEEP_SKIPS_STATIC_FROM` (the first release checked here: the mocap
    movers are awake and the static poses kept; earlier sleeping skipped static
    bodies only while a tree slept), where every step computes every pose, as
    before."""
    flag = getattr(getattr(mujoco, "mjtEnableBit", None), "mjENBL_SLEEP", None)
    if flag is None or not hasattr(model, "tree_sleep_policy"):
        return False
    if _version(mujoco.__version__) < SLEEP_SKIPS_STATIC_FROM:
        return False
    if on:
        model.tree_sleep_policy[:] = mujoco.mjtSleepPolicy.mjSLEEP_NEVER
        model.opt.enableflags |= int(flag)
    else:
        model.opt.enableflags &= ~int(flag)
    return on


def build_scene(
    scenario: Scenario,
    case: Case,
    *,
    robot_xml: str | Path | None = None,
    timestep: float = 0.002,
) -> Scene:
    """Compile ``case`` of ``scenario`` into a MuJoCo :class:`Scene` at t = 0.

    ``robot_xml`` replaces ``models/omni_base.xml``; it must provide a body ``base``
    with joints ``x``, ``y``, ``yaw``, a cylinder geom ``disc`` and actuators ``vx``,
    ``vy`` (velocity) and ``yaw_hold``. ``timestep`` is the physics step (s).
    """
    path = Path(robot_xml) if robot_xml is not None else DEFAULT_ROBOT_XML
    spec = _build_spec(scenario, case, path, timestep)
    model = spec.compile()
    # the real view height (a 179.2 m world or larger needs fovy >= 180 m: model only)
    top = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "top_down")
    model.cam_fovy[top] = top_down_height(*scenario.world_size)
    skip_static_kinematics(model)
    data = mujoco.MjData(model)

    def rid(obj: mujoco.mjtObj, name: str) -> int:
        i = mujoco.mj_name2id(model, obj, ROBOT_PREFIX + name)
        if i < 0:
            raise ValueError(f"{path}: compiled robot has no {obj.name} {name!r}")
        return i

    joints = [rid(mujoco.mjtObj.mjOBJ_JOINT, j) for j in ("x", "y", "yaw")]
    n = scenario.sensing.rays
    sensor_ids = [rid(mujoco.mjtObj.mjOBJ_SENSOR, f"range_{i:03d}") for i in range(n)]
    adrs = model.sensor_adr[sensor_ids]
    if not np.array_equal(adrs, adrs[0] + np.arange(n)) or np.any(
        model.sensor_dim[sensor_ids] != 1
    ):
        raise RuntimeError("rangefinder readings are not contiguous in sensordata")

    def gid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)

    def mocap(name: str) -> int:
        return int(model.body_mocapid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)])

    walls = np.array([gid(w) for w in ("wall_south", "wall_north", "wall_west", "wall_east")])
    static = np.array([gid(f"obstacle_{i}") for i in range(len(scenario.obstacles))], dtype=int)
    moving = np.array(
        [gid(f"moving_obstacle_{i}") for i in range(len(scenario.moving_obstacles))], dtype=int
    )
    obstacles = np.concatenate([walls, static, moving]).astype(int)
    scene = Scene(
        scenario=scenario,
        case=case,
        model=model,
        data=data,
        robot_origin=np.array(case.start, dtype=float),
        robot_qpos_adr=model.jnt_qposadr[joints].astype(int),
        robot_qvel_adr=model.jnt_dofadr[joints].astype(int),
        robot_body_id=rid(mujoco.mjtObj.mjOBJ_BODY, "base"),
        robot_geom_id=rid(mujoco.mjtObj.mjOBJ_GEOM, "disc"),
        actuator_x=rid(mujoco.mjtObj.mjOBJ_ACTUATOR, "vx"),
        actuator_y=rid(mujoco.mjtObj.mjOBJ_ACTUATOR, "vy"),
        actuator_yaw=rid(mujoco.mjtObj.mjOBJ_ACTUATOR, "yaw_hold"),
        rangefinder_adr=slice(int(adrs[0]), int(adrs[0]) + n),
        rangefinder_site_ids=model.sensor_objid[sensor_ids].astype(int),
        target_mocap_id=mocap("target"),
        moving_obstacle_mocap_ids=tuple(
            mocap(f"moving_obstacle_{i}") for i in range(len(scenario.moving_obstacles))
        ),
        obstacle_geom_ids=obstacles,
        wall_geom_ids=walls,
        static_obstacle_geom_ids=static,
        moving_obstacle_geom_ids=moving,
    )
    scene.reset()
    return scene
