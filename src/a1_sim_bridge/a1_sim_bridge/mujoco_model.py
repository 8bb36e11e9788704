"""Build the MuJoCo A1 on a stepping-stone course from the same URDF Pinocchio loads.

What :func:`build_sim_model` makes (world frame: x forward, z up, metres; 1 ms timestep):

- The robot: example-robot-data's ``a1.urdf`` parsed by ``mujoco.MjSpec`` with visuals discarded
  (no mesh is ever loaded), a free joint ``root`` on the URDF's ``base`` link and MuJoCo's
  ``fusestatic`` merging every fixed-jointed link into its parent: ``base`` + ``trunk`` +
  ``imu_link`` become one body (the trunk body, :attr:`SimModel.trunk_body_id`, still called
  ``base``) and each foot is fused into its calf. Exactly as Pinocchio does.
- The trunk body's mass, CoM and inertia are replaced by
  :func:`a1_robot.robot_description.trunk_body_inertial` for the chosen variant (the URDF
  ``trunk`` and ``imu_link`` inertials are zeroed and the merged value set on ``base``), so the
  MuJoCo robot's total mass equals Pinocchio's exactly: 12 kg for the nominal robot.
- 12 torque motors, one per joint, in SDK motor order, ``ctrl`` = torque in N m, control and
  force limited to +- the URDF effort (33.5 N m). Joint ranges are the URDF's (limited). The
  URDF's velocity limit (21 rad/s) is not enforced by MuJoCo; the PD bridge's safety layer
  owns it. No joint damping, friction or rotor armature: the URDF states none, and Pinocchio
  and the planar model must see the same robot. Nothing writes them but
  :class:`a1_sim_bridge.sim_core.SimCore`, which turns them into the A1's motor law (one path
  for every simulated command, from a LowCmd).
- An IMU site ``imu`` at the URDF's ``imu_link`` with sensors ``imu_quat`` (framequat, w x y z),
  ``imu_gyro`` (rad/s, site frame) and ``imu_accelerometer`` (m/s^2, site frame, includes
  gravity as a real accelerometer does).
- Terrain: a floor plane :data:`FLOOR_DEPTH_M` below the lowest stone top (a foot that misses a
  stone falls into the gap), each stone a box column from the floor up to its top, and the
  optional box under the front feet on the start stone. With ``flat_ground`` courses the floor
  is at z = 0 and there are no columns (see ``a1_robot.course``).
- Payload (``course.payload_kg > 0``): a solid box of :data:`PAYLOAD_SIZE_M` lying on top of the
  trunk's collision box, centred above the trunk body's CoM, rigidly fixed (fused into the trunk
  body). It also collides with the terrain, as part of the trunk.
- Contacts: robot geoms (trunk, hips, thighs, calves, feet, payload) collide with terrain geoms
  only, never with each other (contype/conaffinity bits). All of them use the sliding friction
  ``friction`` (default: ``robot.yaml``'s ``foot_stone_friction``, 1.0), torsional 0.005,
  rolling 0.0001 (MuJoCo's defaults), so every foot-terrain pair has exactly that friction, and
  the contact time constant ``robot.yaml``'s ``foot_stone_contact_time_constant_s`` (solref,
  damping ratio 1; MuJoCo's default 0.02 s lets a landing foot sink 15-18 mm).

Joint orders: the MuJoCo hinge order is whatever the URDF lists (reported in
:attr:`SimModel.joint_names_mujoco`, mapped with :attr:`SimModel.joint_order`); everything
indexed "_sdk" is in SDK motor order (FR, FL, RR, RL x hip, thigh, calf).

The robot standing on a stone (its designed pose and command, its placement) is
:mod:`a1_sim_bridge.standing`'s.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from a1_robot.course import Course, Stone, stone_top_length_m
from a1_robot.joint_order import LEGS_SDK, SDK_JOINT_NAMES, JointOrderMap
from a1_robot.robot_config import RobotConfig, load_robot_config
from a1_robot.robot_description import RobotVariant, trunk_body_inertial, variant_by_name
from a1_robot.urdf import JointLimit, a1_urdf_path, urdf_joint_limits

TIMESTEP_S = 0.001
MIN_CONTACT_TIME_CONSTANT_S = 2.0 * TIMESTEP_S
"""MuJoCo's floor on a contact's time constant: its ``refsafe`` flag (on by default) clamps
shorter ones."""
CONTACT_DAMPING_RATIO = 1.0
"""solref's damping ratio: critically damped, MuJoCo's default."""
FLOOR_DEPTH_M = 1.0
"""Depth of the gaps: the floor lies this far below the lowest stone top."""
PAYLOAD_SIZE_M = (0.15, 0.10, 0.04)
"""Full size (x, y, z) of the payload box; its mass comes from the course."""
TORSIONAL_FRICTION = 0.005
ROLLING_FRICTION = 0.0001
STONE_RGBA = (0.45, 0.42, 0.38, 1.0)
"""Colour (r, g, b, alpha in 0..1) of the stones, in MuJoCo and in ``sim_node``'s markers."""

ROOT_JOINT = "root"
TRUNK_BODY = "base"
"""The URDF's base link, into which trunk and imu_link are fused."""
URDF_TRUNK_LINK = "trunk"
URDF_IMU_LINK = "imu_link"
IMU_SITE = "imu"
IMU_QUAT_SENSOR = "imu_quat"
IMU_GYRO_SENSOR = "imu_gyro"
IMU_ACCELEROMETER_SENSOR = "imu_accelerometer"
FLOOR_GEOM = "floor"
FRONT_BOX_GEOM = "front_box"
PAYLOAD_GEOM = "payload"
FOOT_GEOMS_SDK = tuple(f"{leg}_foot" for leg in LEGS_SDK)
"""Foot geom names in SDK leg order; every robot geom is named after its URDF link."""

ROBOT_CONTYPE, ROBOT_CONAFFINITY = 1, 2
TERRAIN_CONTYPE, TERRAIN_CONAFFINITY = 2, 1
"""Robot-terrain pairs collide (1 & 1); robot-robot (1 & 2) and terrain-terrain (2 & 1) do not."""

def stone_geom_name(index: int) -> str:
    """Return the geom name of stone ``index``."""
    return f"stone_{index}"


@dataclass(frozen=True, eq=False)
class SimModel:
    """A compiled MuJoCo model of the A1 on a course, with the indices a simulator needs.

    All index arrays are read-only. ``-1`` marks an absent optional geom.

    Attributes:
        model: the compiled model (1 ms timestep).
        course: the course it was built for.
        stones: the course's stones for ``robot.foot_span_m``.
        robot: the robot config it was built with.
        variant: the mass variant of the trunk body.
        friction: sliding friction of every robot-terrain contact.
        joint_names_sdk: ``a1_robot.joint_order.SDK_JOINT_NAMES``.
        joint_names_mujoco: the 12 hinge names in MuJoCo joint order.
        joint_order: maps 12-vectors between MuJoCo and SDK order.
        qpos_adr_sdk: (12,) ``qpos`` index of each joint, SDK order.
        dof_adr_sdk: (12,) ``qvel``/``qfrc`` index of each joint, SDK order.
        actuator_id_sdk: (12,) ``ctrl`` index of each joint's motor, SDK order.
        torque_limit_nm_sdk: (12,) motor torque limit [N m], SDK order: the URDF effort, the
            one source of every motor clamp (the motors' control and force ranges, SimCore's
            motor law).
        root_qpos_adr: ``qpos`` index of the free joint (x y z qw qx qy qz follow).
        root_dof_adr: ``qvel`` index of the free joint (world linear, then local angular).
        trunk_body_id: the trunk body (base + trunk + imu_link (+ payload)).
        imu_site_id: the IMU site on the trunk body.
        foot_geom_ids_sdk_legs: (4,) foot sphere geoms, FR, FL, RR, RL.
        robot_geom_ids: every collision geom of the robot.
        body_geom_ids: the robot geoms that are not feet (must never touch terrain).
        terrain_geom_ids: floor, stone columns and the box.
        stone_geom_ids: (n_stones,) one column per stone; empty for ``flat_ground`` courses.
        floor_geom_id: the floor plane.
        front_box_geom_id: the box under the front feet, or -1.
        payload_geom_id: the payload box, or -1.
    """

    model: mujoco.MjModel
    course: Course
    stones: tuple[Stone, ...]
    robot: RobotConfig
    variant: RobotVariant
    friction: float
    joint_names_sdk: tuple[str, ...]
    joint_names_mujoco: tuple[str, ...]
    joint_order: JointOrderMap
    qpos_adr_sdk: np.ndarray
    dof_adr_sdk: np.ndarray
    actuator_id_sdk: np.ndarray
    torque_limit_nm_sdk: np.ndarray
    root_qpos_adr: int
    root_dof_adr: int
    trunk_body_id: int
    imu_site_id: int
    foot_geom_ids_sdk_legs: np.ndarray
    robot_geom_ids: np.ndarray
    body_geom_ids: np.ndarray
    terrain_geom_ids: np.ndarray
    stone_geom_ids: np.ndarray
    floor_geom_id: int
    front_box_geom_id: int
    payload_geom_id: int


def _read_only(values: list[int] | np.ndarray, dtype: type = np.intp) -> np.ndarray:
    array = np.array(values, dtype=dtype)
    array.setflags(write=False)
    return array


def _set_trunk_body_inertial(spec: mujoco.MjSpec, variant: RobotVariant) -> None:
    """Give the fused trunk body exactly the inertial Pinocchio's root body has."""
    inertial = trunk_body_inertial(variant)
    for name in (URDF_TRUNK_LINK, URDF_IMU_LINK):
        link = spec.body(name)
        link.explicitinertial = True
        link.mass = 0.0
        link.ipos = [0.0, 0.0, 0.0]
        link.inertia = [0.0, 0.0, 0.0]
        link.fullinertia = [np.nan] + [0.0] * 5  # NaN: "not given", as MuJoCo's URDF import does
    base = spec.body(TRUNK_BODY)
    i = inertial.inertia_kg_m2
    base.explicitinertial = True
    base.mass = inertial.mass_kg
    base.ipos = inertial.com_m.tolist()
    base.fullinertia = [i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]


@dataclass(frozen=True)
class _Contact:
    """What every robot and terrain geom shares: its contact's friction and stiffness."""

    friction: float
    time_constant_s: float

    def apply(self, geom: mujoco.MjsGeom) -> None:
        """Give ``geom`` this contact (MuJoCo mixes two geoms' values: equal ones stay)."""
        geom.friction = [self.friction, TORSIONAL_FRICTION, ROLLING_FRICTION]
        geom.solref = [self.time_constant_s, CONTACT_DAMPING_RATIO]


def _prepare_robot_geoms(spec: mujoco.MjSpec, contact: _Contact) -> None:
    """Name every robot collision geom after its link, drop the IMU's dummy box, set contacts."""
    imu_link = spec.body(URDF_IMU_LINK)
    for geom in list(imu_link.geoms):
        spec.delete(geom)
    seen: set[str] = set()
    for geom in spec.geoms:
        if geom.type == mujoco.mjtGeom.mjGEOM_MESH:
            raise ValueError("URDF import kept a mesh geom; visuals must be discarded")
        name = geom.parent.name
        if name in seen:
            raise ValueError(f"URDF link {name} has more than one collision geom")
        seen.add(name)
        geom.name = name
        geom.contype, geom.conaffinity = ROBOT_CONTYPE, ROBOT_CONAFFINITY
        contact.apply(geom)
    missing = [g for g in FOOT_GEOMS_SDK if g not in seen]
    if missing:
        raise ValueError(f"URDF has no collision sphere for {missing}")


def _add_motors(
    spec: mujoco.MjSpec, limits: dict[str, JointLimit], torque_limit_nm_sdk: np.ndarray
) -> None:
    """Add a motor per joint, ctrl and force limited to ``torque_limit_nm_sdk``; limit joints."""
    for joint, limit_nm in zip(SDK_JOINT_NAMES, torque_limit_nm_sdk, strict=True):
        effort = float(limit_nm)
        motor = spec.add_actuator()
        motor.name = joint.removesuffix("_joint") + "_motor"
        motor.target = joint
        motor.trntype = mujoco.mjtTrn.mjTRN_JOINT
        motor.gear = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        motor.ctrlrange = [-effort, effort]
        motor.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        motor.forcerange = [-effort, effort]
    for joint in SDK_JOINT_NAMES:
        lim = limits[joint]
        spec_joint = spec.joint(joint)
        spec_joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        spec_joint.range = [lim.lower_rad, lim.upper_rad]


def _add_imu(spec: mujoco.MjSpec) -> None:
    spec.body(URDF_IMU_LINK).add_site(name=IMU_SITE)
    for name, sensor_type in (
        (IMU_QUAT_SENSOR, mujoco.mjtSensor.mjSENS_FRAMEQUAT),
        (IMU_GYRO_SENSOR, mujoco.mjtSensor.mjSENS_GYRO),
        (IMU_ACCELEROMETER_SENSOR, mujoco.mjtSensor.mjSENS_ACCELEROMETER),
    ):
        sensor = spec.add_sensor()
        sensor.name = name
        sensor.type = sensor_type
        sensor.objtype = mujoco.mjtObj.mjOBJ_SITE
        sensor.objname = IMU_SITE


def _add_payload(
    spec: mujoco.MjSpec, mass_kg: float, contact: _Contact, variant: RobotVariant
) -> None:
    trunk_box = next(iter(spec.body(URDF_TRUNK_LINK).geoms))
    if trunk_box.type != mujoco.mjtGeom.mjGEOM_BOX:
        raise ValueError("expected the URDF trunk's collision geom to be a box")
    com = trunk_body_inertial(variant).com_m
    half = 0.5 * np.array(PAYLOAD_SIZE_M)
    top_z = float(trunk_box.pos[2] + trunk_box.size[2])
    body = spec.body(URDF_TRUNK_LINK).add_body(name="payload")
    body.pos = [float(com[0]), float(com[1]), top_z + half[2]]
    body.explicitinertial = True
    body.mass = mass_kg
    # The box's centre. Must be set: MjSpec's unset ipos puts the inertia at twice ``pos``.
    body.ipos = [0.0, 0.0, 0.0]
    sx, sy, sz = PAYLOAD_SIZE_M
    body.fullinertia = [
        mass_kg * (sy * sy + sz * sz) / 12.0,
        mass_kg * (sx * sx + sz * sz) / 12.0,
        mass_kg * (sx * sx + sy * sy) / 12.0,
        0.0,
        0.0,
        0.0,
    ]
    geom = body.add_geom(name=PAYLOAD_GEOM, type=mujoco.mjtGeom.mjGEOM_BOX, size=half.tolist())
    geom.contype, geom.conaffinity = ROBOT_CONTYPE, ROBOT_CONAFFINITY
    contact.apply(geom)
    geom.rgba = [0.8, 0.4, 0.1, 1.0]


def _add_terrain_geom(spec: mujoco.MjSpec, name: str, contact: _Contact, **kwargs: object) -> None:
    geom = spec.worldbody.add_geom(name=name, **kwargs)
    geom.contype, geom.conaffinity = TERRAIN_CONTYPE, TERRAIN_CONAFFINITY
    contact.apply(geom)


def _add_terrain(
    spec: mujoco.MjSpec, course: Course, stones: tuple[Stone, ...], contact: _Contact
) -> None:
    if course.flat_ground:
        floor_z = stones[0].top_z_m
    else:
        floor_z = min(s.top_z_m for s in stones) - FLOOR_DEPTH_M
        for stone in stones:
            half_height = 0.5 * (stone.top_z_m - floor_z)
            _add_terrain_geom(
                spec,
                stone_geom_name(stone.index),
                contact,
                type=mujoco.mjtGeom.mjGEOM_BOX,
                pos=[stone.center_x_m, 0.0, floor_z + half_height],
                size=[0.5 * stone.length_m, 0.5 * stone.width_m, half_height],
                rgba=list(STONE_RGBA),
            )
    _add_terrain_geom(
        spec,
        FLOOR_GEOM,
        contact,
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        pos=[0.0, 0.0, floor_z],
        size=[0.0, 0.0, 0.05],
        rgba=[0.2, 0.25, 0.3, 1.0],
    )
    if course.front_box_height_m > 0.0:
        start = stones[0]
        half_height = 0.5 * course.front_box_height_m
        box_length = stone_top_length_m(0.0, course.margin_m)
        _add_terrain_geom(
            spec,
            FRONT_BOX_GEOM,
            contact,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=[start.front_foothold_x_m, 0.0, start.top_z_m + half_height],
            size=[0.5 * box_length, 0.5 * start.width_m, half_height],
            rgba=[0.6, 0.5, 0.3, 1.0],
        )


def build_sim_model(
    course: Course,
    robot: RobotConfig | None = None,
    variant: RobotVariant | str | None = None,
    friction: float | None = None,
) -> SimModel:
    """Build and compile the MuJoCo A1 on ``course`` (see the module docstring).

    Args:
        course: the stepping-stone course (stones, payload, front box).
        robot: robot choices; default ``config/robot.yaml``.
        variant: trunk mass variant (object or name); default ``robot.variant``.
        friction: sliding friction of robot-terrain contacts; default
            ``robot.foot_stone_friction``.

    Raises:
        ValueError: non-positive friction, a contact time constant MuJoCo would clamp, unknown
            variant, or a URDF that breaks this builder's assumptions. ``CourseError`` if the
            course's stones overlap.
    """
    robot = load_robot_config() if robot is None else robot
    if variant is None:
        variant = robot.variant
    elif isinstance(variant, str):
        variant = variant_by_name(variant)
    friction = robot.foot_stone_friction if friction is None else float(friction)
    if not friction > 0.0:
        raise ValueError(f"friction must be positive, got {friction}")
    time_constant_s = robot.foot_stone_contact_time_constant_s
    if not time_constant_s >= MIN_CONTACT_TIME_CONSTANT_S:
        raise ValueError(
            f"{robot.path or 'robot config'}: foot_stone_contact_time_constant_s "
            f"{time_constant_s} s is below 2 timesteps ({MIN_CONTACT_TIME_CONSTANT_S} s), "
            "where MuJoCo clamps it")
    contact = _Contact(friction, time_constant_s)
    stones = course.stones(robot.foot_span_m)

    spec = mujoco.MjSpec.from_file(str(a1_urdf_path()))
    spec.compiler.discardvisual = True
    if spec.meshes:
        raise ValueError("URDF import kept mesh assets; visuals must be discarded")
    spec.compiler.fusestatic = True
    spec.modelname = f"a1_{course.name}"
    spec.option.timestep = TIMESTEP_S
    spec.body(TRUNK_BODY).add_freejoint(name=ROOT_JOINT)
    _set_trunk_body_inertial(spec, variant)
    _prepare_robot_geoms(spec, contact)
    limits = urdf_joint_limits()
    torque_limit_nm_sdk = _read_only(
        [limits[joint].effort_nm for joint in SDK_JOINT_NAMES], np.float64
    )
    _add_motors(spec, limits, torque_limit_nm_sdk)
    _add_imu(spec)
    if course.payload_kg > 0.0:
        _add_payload(spec, course.payload_kg, contact, variant)
    _add_terrain(spec, course, stones, contact)
    model = spec.compile()

    def geom_id(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)

    joint_ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in SDK_JOINT_NAMES]
    hinge_names = tuple(
        model.joint(j).name
        for j in range(model.njnt)
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
    )
    actuator_ids = [
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n.removesuffix("_joint") + "_motor")
        for n in SDK_JOINT_NAMES
    ]
    root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, ROOT_JOINT)
    robot_geoms = [g for g in range(model.ngeom) if model.geom_contype[g] == ROBOT_CONTYPE]
    terrain_geoms = [g for g in range(model.ngeom) if model.geom_contype[g] == TERRAIN_CONTYPE]
    feet = [geom_id(n) for n in FOOT_GEOMS_SDK]
    stone_geoms = [] if course.flat_ground else [geom_id(stone_geom_name(s.index)) for s in stones]
    return SimModel(
        model=model,
        course=course,
        stones=stones,
        robot=robot,
        variant=variant,
        friction=friction,
        joint_names_sdk=SDK_JOINT_NAMES,
        joint_names_mujoco=hinge_names,
        joint_order=JointOrderMap(hinge_names),
        qpos_adr_sdk=_read_only(model.jnt_qposadr[joint_ids]),
        dof_adr_sdk=_read_only(model.jnt_dofadr[joint_ids]),
        actuator_id_sdk=_read_only(actuator_ids),
        torque_limit_nm_sdk=torque_limit_nm_sdk,
        root_qpos_adr=int(model.jnt_qposadr[root]),
        root_dof_adr=int(model.jnt_dofadr[root]),
        trunk_body_id=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, TRUNK_BODY),
        imu_site_id=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, IMU_SITE),
        foot_geom_ids_sdk_legs=_read_only(feet),
        robot_geom_ids=_read_only(robot_geoms),
        body_geom_ids=_read_only([g for g in robot_geoms if g not in feet]),
        terrain_geom_ids=_read_only(terrain_geoms),
        stone_geom_ids=_read_only(stone_geoms),
        floor_geom_id=geom_id(FLOOR_GEOM),
        front_box_geom_id=geom_id(FRONT_BOX_GEOM),
        payload_geom_id=geom_id(PAYLOAD_GEOM),
    )


def joint_positions_sdk(sim: SimModel, data: mujoco.MjData) -> np.ndarray:
    """Return the (12,) joint angles in SDK order, rad."""
    return data.qpos[sim.qpos_adr_sdk].copy()
