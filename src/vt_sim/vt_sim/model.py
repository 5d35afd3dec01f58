"""The simulated rig at run time: one MuJoCo model + data, addressed by URDF and rig names.

:class:`SimRig` is built from a rig file (``config/rig/sim_xarm7.yaml``): the URDF it names gives
the bodies and joints, its pads and cameras are placed exactly where the overlay will draw them,
and :class:`~vt_sim.config.SimConfig` adds the table, the object and the servo gains. Everything
here is single-threaded: one owner steps the physics and reads the state (the sim node's timer).

Example::

    rig = SimRig.from_rig_file('config/rig/sim_xarm7.yaml')
    rig.set_gripper_target(0.85)
    rig.step(500)                      # one second of sim time
    rig.joint_positions()['drive_joint']
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path

import mujoco
import numpy as np

from vt_overlay.rig import Rig, load_rig
from vt_sim.config import ARM_JOINTS, GRIPPER_JOINT, SimConfig
from vt_sim.errors import SimModelError
from vt_sim.mjcf import build_mjcf, pad_geom_name, pad_site_name
from vt_sim.urdf_chain import UrdfChain, load_urdf

#: The joints published on /joint_states, in this order (arm, then the gripper's drive joint).
PUBLISHED_JOINTS = (*ARM_JOINTS, GRIPPER_JOINT)


def _pose(pos: np.ndarray, mat: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = np.asarray(mat).reshape(3, 3)
    out[:3, 3] = pos
    return out


@dataclasses.dataclass(frozen=True)
class _JointIndex:
    qpos: int
    dof: int


class SimRig:
    """MuJoCo model and state of the rig, with name-based access.

    :param rig: the loaded rig file (pads, cameras, URDF path).
    :param chain: the URDF tree the bodies are built from.
    :param config: table, object, physics and servo settings.
    """

    def __init__(self, rig: Rig, chain: UrdfChain, config: SimConfig | None = None) -> None:
        self.rig, self.chain = rig, chain
        self.config = config or SimConfig()
        self.xml = build_mjcf(chain, rig, self.config)
        try:
            self.model = mujoco.MjModel.from_xml_string(self.xml)
        except ValueError as exc:
            raise SimModelError(f'{rig.source.name}: MuJoCo rejected the generated model: {exc}') from None
        self.data = mujoco.MjData(self.model)
        self._joints = {name: self._joint_index(name) for name in PUBLISHED_JOINTS}
        self._mimics = [(self._joint_index(j.name), self._joints[j.mimic[0]], j.mimic[1], j.mimic[2])
                        for j in chain.joints if j.mimic is not None]
        self._arm_act = np.array([self._actuator(name) for name in ARM_JOINTS])
        self._grip_act = self._actuator(GRIPPER_JOINT)
        self.pad_names = tuple(p.name for p in rig.sensor.pads)
        self.pad_geoms = np.array([self._id(mujoco.mjtObj.mjOBJ_GEOM, pad_geom_name(p)) for p in self.pad_names])
        self.pad_sites = np.array([self._id(mujoco.mjtObj.mjOBJ_SITE, pad_site_name(p)) for p in self.pad_names])
        self.object_body = self._id(mujoco.mjtObj.mjOBJ_BODY, 'object')
        self.object_geom = self._id(mujoco.mjtObj.mjOBJ_GEOM, 'object')
        self.base_body = self._id(mujoco.mjtObj.mjOBJ_BODY, rig.robot.base_frame)
        if len(self.config.home) != len(ARM_JOINTS):
            raise SimModelError(f'SimConfig.home: expected {len(ARM_JOINTS)} joint positions, got {self.config.home!r}')
        self.reset()

    @classmethod
    def from_rig_file(cls, path: str | Path, config: SimConfig | None = None) -> SimRig:
        """Load the rig file and its URDF and build the model.

        :raises ConfigError: for a bad rig file (from :func:`vt_overlay.rig.load_rig`).
        :raises SimModelError: when the URDF or rig cannot be simulated.
        """
        rig = load_rig(path)
        if rig.robot.urdf is None:
            raise SimModelError(f'{rig.source.name}: robot.urdf: the sim needs a URDF file, not a topic')
        return cls(rig, load_urdf(rig.robot.urdf), config)

    # --- name lookups --------------------------------------------------------------------------
    def _id(self, kind: mujoco.mjtObj, name: str) -> int:
        index = mujoco.mj_name2id(self.model, kind, name)
        if index < 0:
            raise SimModelError(f'the generated model has no {kind.name[6:].lower()} named {name!r}')
        return int(index)

    def _joint_index(self, name: str) -> _JointIndex:
        jid = self._id(mujoco.mjtObj.mjOBJ_JOINT, name)
        return _JointIndex(int(self.model.jnt_qposadr[jid]), int(self.model.jnt_dofadr[jid]))

    def _actuator(self, name: str) -> int:
        return self._id(mujoco.mjtObj.mjOBJ_ACTUATOR, name)

    # --- state -----------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Simulated time since :meth:`reset`, seconds."""
        return float(self.data.time)

    def reset(self, arm: Sequence[float] | None = None, gripper: float = 0.0) -> None:
        """Put the arm at ``arm`` (default: the configured home) and the object at its start pose, at rest."""
        mujoco.mj_resetData(self.model, self.data)
        q = np.asarray(self.config.home if arm is None else arm, dtype=float)
        self.set_joint_positions(dict(zip(ARM_JOINTS, q, strict=True)) | {GRIPPER_JOINT: gripper})
        self.set_arm_target(q)
        self.set_gripper_target(gripper)
        mujoco.mj_forward(self.model, self.data)

    def set_joint_positions(self, positions: Mapping[str, float]) -> None:
        """Teleport joints (radians), mimic joints included; velocities are zeroed. For resets and tests."""
        for name, value in positions.items():
            index = self._joints.get(name)
            if index is None:
                raise SimModelError(f'no published joint named {name!r}; known: {", ".join(PUBLISHED_JOINTS)}')
            self.data.qpos[index.qpos] = value
            self.data.qvel[index.dof] = 0.0
        for mimic, driver, multiplier, offset in self._mimics:
            self.data.qpos[mimic.qpos] = offset + multiplier * self.data.qpos[driver.qpos]
            self.data.qvel[mimic.dof] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def joint_positions(self) -> dict[str, float]:
        """Positions of :data:`PUBLISHED_JOINTS` (radians), by URDF name."""
        return {name: float(self.data.qpos[i.qpos]) for name, i in self._joints.items()}

    def joint_velocities(self) -> dict[str, float]:
        return {name: float(self.data.qvel[i.dof]) for name, i in self._joints.items()}

    def arm_positions(self) -> np.ndarray:
        return np.array([self.data.qpos[self._joints[name].qpos] for name in ARM_JOINTS])

    # --- commands --------------------------------------------------------------------------------
    def set_arm_target(self, q: Sequence[float]) -> None:
        """Joint position targets for joint1..joint7 (radians), clipped to the joint limits."""
        q = np.asarray(q, dtype=float)
        if q.shape != (len(ARM_JOINTS),) or not np.isfinite(q).all():
            raise SimModelError(f'arm target must be {len(ARM_JOINTS)} finite joint positions, got {q!r}')
        lo, hi = self.model.actuator_ctrlrange[self._arm_act].T
        self.data.ctrl[self._arm_act] = np.clip(q, lo, hi)

    def set_gripper_target(self, drive: float) -> None:
        """drive_joint target, radians: 0 = open .. 0.85 = closed (clipped)."""
        lo, hi = self.model.actuator_ctrlrange[self._grip_act]
        self.data.ctrl[self._grip_act] = float(np.clip(drive, lo, hi))

    def arm_target(self) -> np.ndarray:
        return self.data.ctrl[self._arm_act].copy()

    def gripper_target(self) -> float:
        return float(self.data.ctrl[self._grip_act])

    def step(self, steps: int = 1) -> None:
        """Advance the physics by ``steps`` timesteps (``config.timestep`` seconds each)."""
        mujoco.mj_step(self.model, self.data, nstep=int(steps))

    # --- poses (link_base frame, metres) ---------------------------------------------------------
    def _in_base(self, world_m: np.ndarray) -> np.ndarray:
        base = _pose(self.data.xpos[self.base_body], self.data.xmat[self.base_body])
        out = np.linalg.inv(base) @ world_m
        return out

    def body_pose(self, name: str) -> np.ndarray:
        """4x4 pose of body (URDF link) ``name`` in the base frame."""
        bid = self._id(mujoco.mjtObj.mjOBJ_BODY, name)
        return self._in_base(_pose(self.data.xpos[bid], self.data.xmat[bid]))

    def pad_pose(self, pad: str | int) -> np.ndarray:
        """4x4 pose of a pad frame (rig definition) in the base frame."""
        index = self.pad_names.index(pad) if isinstance(pad, str) else int(pad)
        sid = self.pad_sites[index]
        return self._in_base(_pose(self.data.site_xpos[sid], self.data.site_xmat[sid]))

    def object_pose(self) -> np.ndarray:
        """4x4 pose of the object in the base frame."""
        return self._in_base(_pose(self.data.xpos[self.object_body], self.data.xmat[self.object_body]))

    def set_object_pose(self, base_M_object: np.ndarray) -> None:  # noqa: N803
        """Teleport the object to a 4x4 pose in the base frame (metres), at rest. For resets and tests."""
        base = _pose(self.data.xpos[self.base_body], self.data.xmat[self.base_body])
        world = base @ np.asarray(base_M_object, dtype=float)
        adr = int(self.model.jnt_qposadr[self.model.body_jntadr[self.object_body]])
        dof = int(self.model.jnt_dofadr[self.model.body_jntadr[self.object_body]])
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, np.ascontiguousarray(world[:3, :3]).reshape(9))
        self.data.qpos[adr:adr + 3] = world[:3, 3]
        self.data.qpos[adr + 3:adr + 7] = quat
        self.data.qvel[dof:dof + 6] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def object_height(self) -> float:
        """Height of the object's bottom face centre above the table top, metres (0 when resting)."""
        obj, table = self.config.object, self.config.table
        return float(self.object_pose()[2, 3] - obj.half_size[2] - table.top_z)
