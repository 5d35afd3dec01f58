"""What the simulated scene holds beyond the rig file: table, object, physics and drive gains.

The rig file (``config/rig/sim_xarm7.yaml``) fixes everything the overlay also sees (URDF, pads,
cameras); this module fixes what only the simulator needs. Defaults give a 40 mm box that the xArm
gripper closes on at about drive_joint 0.5 and lifts reliably.
"""

from __future__ import annotations

import dataclasses

#: The arm's joints in command order (URDF names).
ARM_JOINTS = ('joint1', 'joint2', 'joint3', 'joint4', 'joint5', 'joint6', 'joint7')
#: The gripper's actuated joint (0 = open .. 0.85 = closed); the other five finger joints mimic it.
GRIPPER_JOINT = 'drive_joint'


@dataclasses.dataclass(frozen=True)
class ObjectConfig:
    """The graspable object, a box resting on the table.

    :param half_size: half extents (x, y, z) in metres, world axes; the gripper closes along y.
    :param xy: centre position on the table, metres, ``link_base`` frame.
    :param mass: kilograms.
    :param friction: sliding friction coefficient (MuJoCo combines pairs with max()).
    """

    half_size: tuple[float, float, float] = (0.02, 0.02, 0.03)
    xy: tuple[float, float] = (0.42, 0.0)
    mass: float = 0.08
    friction: float = 1.0
    rgba: tuple[float, float, float, float] = (0.62, 0.8, 0.52, 1.0)  # pale green: the cyan and magenta pads stand out


@dataclasses.dataclass(frozen=True)
class TableConfig:
    """The table the robot base stands on: its top is the plane z = ``top_z`` of ``link_base``.

    :param x_range: extent along x, metres. :param y_range: extent along y, metres.
    """

    top_z: float = 0.0
    x_range: tuple[float, float] = (-0.35, 0.9)
    y_range: tuple[float, float] = (-0.6, 0.6)
    thickness: float = 0.04
    height: float = 0.75
    rgba: tuple[float, float, float, float] = (0.55, 0.45, 0.35, 1.0)


@dataclasses.dataclass(frozen=True)
class PadPhysics:
    """Contact properties of the elastomer pads (the only finger surfaces that should touch).

    :param thickness: pad geom thickness behind the contact surface, metres.
    :param margin: pad surface beyond the outermost taxel cells (half a pitch around each taxel), metres.
    :param friction: sliding friction; the skin is anti-slip, so above the object's.
    :param solref: MuJoCo contact (timeconst s, dampratio): a little soft, like silicone.
    """

    thickness: float = 0.004
    margin: float = 0.0005
    friction: float = 1.5
    solref: tuple[float, float] = (0.01, 1.0)


@dataclasses.dataclass(frozen=True)
class DriveConfig:
    """Joint position servos (MuJoCo ``position`` actuators) and the gripper servo.

    :param arm_kp: stiffness per arm joint, N m / rad (gravity is compensated separately).
    :param arm_damping_ratio: actuator damping as a ratio of critical damping.
    :param gripper_kp: drive_joint stiffness, N m / rad; the closing torque saturates at
        ``gripper_torque`` so the grip force on a 40 mm box is about 10 N per pad.
    """

    arm_kp: tuple[float, ...] = (1500.0, 1500.0, 800.0, 800.0, 400.0, 400.0, 200.0)
    arm_damping_ratio: float = 1.0
    arm_armature: float = 0.1
    gripper_kp: float = 6.0
    gripper_torque: float = 1.2
    gripper_damping: float = 0.05
    #: MuJoCo equality (timeconst s, dampratio) for the five mimic joints: stiff, >= 2 timesteps.
    mimic_solref: tuple[float, float] = (0.004, 1.0)


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """Everything the simulator adds to the rig file.

    :param timestep: physics step, seconds (500 Hz: stable grasps with elliptic cones).
    :param home: arm joint positions (radians) at reset: gripper 30 cm above the table, pointing down.
    """

    timestep: float = 0.002
    home: tuple[float, ...] = (0.0, -0.5706, 0.0, 0.5039, 0.0, 1.0745, 0.0)
    table: TableConfig = dataclasses.field(default_factory=TableConfig)
    object: ObjectConfig = dataclasses.field(default_factory=ObjectConfig)
    pads: PadPhysics = dataclasses.field(default_factory=PadPhysics)
    drive: DriveConfig = dataclasses.field(default_factory=DriveConfig)
