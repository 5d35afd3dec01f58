"""Generate the MuJoCo model (MJCF XML) of the rig from the URDF, the rig file and :class:`SimConfig`.

* Bodies: one per URDF link, placed exactly at the URDF joint origin and moving about the URDF
  axis, so MuJoCo's body poses are the URDF link frames Pinocchio computes (tested).
* Gripper: the URDF's four-bar is kept joint for joint. ``drive_joint`` is actuated; the five
  mimic joints follow it through MuJoCo joint equalities (q = offset + multiplier * q_drive), which
  is the URDF ``<mimic>`` semantics, so the finger frames at any drive_joint are the URDF's (and
  stay parallel to ``link_eef``). The loop itself is not closed (the inner knuckles only follow):
  with every joint slaved that would be redundant.
* Geometry: primitives. Arm links are visual capsules (no self-collision: the demo is scripted
  and the arm never touches the table); the finger tips and the two pads collide. Each pad geom is
  placed from the rig file's pad pose (its contact surface is the pad frame's z = 0 plane), so
  the overlay and the contact extraction agree on where the pad is by construction.
* Cameras: from the rig file (optical frames, intrinsics in pixels; MuJoCo's camera looks along
  its -z with y up, i.e. the optical frame turned by pi about x).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import mujoco
import numpy as np

from vt_overlay.geometry import rpy_matrix
from vt_overlay.rig import CameraConfig, Rig
from vt_sim.config import GRIPPER_JOINT, SimConfig
from vt_sim.errors import SimModelError
from vt_sim.urdf_chain import UrdfChain, UrdfJoint

#: MuJoCo camera axes in the optical frame (x right, y up, z backwards).
OPTICAL_M_MJCAM = np.diag([1.0, -1.0, -1.0])
#: Capsule radius per arm link (metres); links not listed get ``_DEFAULT_RADIUS``.
_LINK_RADIUS = {'link_base': 0.06, 'link1': 0.05, 'link2': 0.05, 'link3': 0.045, 'link4': 0.045,
                'link5': 0.04, 'link6': 0.04, 'link7': 0.035}
_DEFAULT_RADIUS = 0.035
_ARM_RGBA = '0.92 0.92 0.92 1'
_JOINT_RGBA = '0.35 0.35 0.38 1'
_GRIPPER_RGBA = '0.2 0.2 0.22 1'
_PAD_RGBA = '0.05 0.05 0.05 1'
#: Collision groups: bit 0 = things that touch (table, object, finger tips, pads).
_COLLIDE = {'contype': '1', 'conaffinity': '1'}
_VISUAL = {'contype': '0', 'conaffinity': '0', 'group': '1'}


def _fmt(values: object) -> str:
    return ' '.join(f'{float(v):.9g}' for v in np.ravel(values))  # type: ignore[arg-type]


def quat_of(rotation: np.ndarray) -> np.ndarray:
    """MuJoCo quaternion (w, x, y, z) of a 3x3 rotation."""
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rotation, dtype=float).reshape(9))
    return quat


def pad_geom_name(pad: str) -> str:
    """Name of the collision geom of pad ``pad`` (e.g. ``left_pad_geom``)."""
    return f'{pad}_pad_geom'


def pad_site_name(pad: str) -> str:
    """Name of the site at the pad frame (origin = contact-surface centre, z = outward normal)."""
    return f'{pad}_pad'


def camera_intrinsic_attributes(camera: CameraConfig) -> dict[str, str]:
    """MJCF camera attributes reproducing the rig's pinhole K exactly (pixels, OpenCV centres).

    MuJoCo places the principal point at the image centre, (w - 1) / 2 in OpenCV pixel coordinates,
    shifted by ``principalpixel`` (x: towards -u, y: towards +v; measured in the tests).
    """
    intr = camera.intrinsics
    if intr is None:
        raise SimModelError(f'cameras {camera.name!r}: the sim needs intrinsics {{width, height, K}} in the rig file')
    if intr.distortion_model not in ('none', '') and np.any(np.abs(intr.D) > 1e-12):
        raise SimModelError(f'cameras {camera.name!r}: MuJoCo renders an ideal pinhole; set D to zeros')
    k = intr.K
    if abs(k[0, 1]) > 1e-12:
        raise SimModelError(f'cameras {camera.name!r}: K has skew {k[0, 1]}; MuJoCo cameras have none')
    width, height = intr.width, intr.height
    principal = ((width - 1) / 2 - k[0, 2], k[1, 2] - (height - 1) / 2)
    return {
        'resolution': f'{width} {height}',
        'focalpixel': _fmt((k[0, 0], k[1, 1])),
        'principalpixel': _fmt(principal),
        # Any sensor size works once focal length and principal point are given in pixels.
        'sensorsize': _fmt((width * 1e-5, height * 1e-5)),
    }


def _cell_half(positions: np.ndarray) -> float:
    """Half the taxel pitch (the half-width of one taxel's cell), 4.5 mm for a single taxel."""
    if len(positions) < 2:
        return 0.0045
    diff = np.sqrt(np.sum((positions[:, None, :] - positions[None, :, :]) ** 2, axis=2))
    return float(np.min(diff[diff > 1e-9])) / 2


class _Builder:
    def __init__(self, chain: UrdfChain, rig: Rig, config: SimConfig) -> None:
        self.chain, self.rig, self.config = chain, rig, config
        self.pads_by_link: dict[str, list] = {}
        for pad in rig.sensor.pads:
            self.pads_by_link.setdefault(pad.link, []).append(pad)
        self.cameras_by_link: dict[str, list[CameraConfig]] = {}
        for camera in rig.cameras:
            self.cameras_by_link.setdefault(camera.parent, []).append(camera)
        known = set(chain.links)
        for field, link in rig.links():
            if link not in known:
                raise SimModelError(f'{rig.source.name}: {field}: {link!r} is not a link of {chain.source}')

    # --- top level ---------------------------------------------------------------------------
    def build(self) -> str:
        cfg = self.config
        root = ET.Element('mujoco', model='vt_sim_xarm7')
        ET.SubElement(root, 'compiler', angle='radian', autolimits='true')
        ET.SubElement(root, 'option', timestep=f'{cfg.timestep:g}', integrator='implicitfast',
                      cone='elliptic', impratio='10')
        visual = ET.SubElement(root, 'visual')
        ET.SubElement(visual, 'quality', shadowsize='0', offsamples='0')
        ET.SubElement(visual, 'headlight', ambient='0.35 0.35 0.35', diffuse='0.45 0.45 0.45', specular='0 0 0')
        width = max([c.intrinsics.width for c in self.rig.cameras if c.intrinsics] + [640])
        height = max([c.intrinsics.height for c in self.rig.cameras if c.intrinsics] + [480])
        ET.SubElement(visual, 'global', offwidth=str(width), offheight=str(height))
        ET.SubElement(visual, 'rgba', haze='0.6 0.65 0.7 1')
        world = ET.SubElement(root, 'worldbody')
        ET.SubElement(world, 'light', name='sun', directional='true', pos='0 0 3', dir='-0.3 0.2 -1',
                      diffuse='0.55 0.55 0.55', castshadow='false')
        self._scene(world)
        self._link(world, self.chain.root, None)
        self._object(world)
        self._equalities(root)
        self._actuators(root)
        ET.indent(root)
        return ET.tostring(root, encoding='unicode')

    def _scene(self, world: ET.Element) -> None:
        table = self.config.table
        ET.SubElement(world, 'geom', name='floor', type='plane', size='3 3 0.1',
                      pos=_fmt((0, 0, table.top_z - table.height)), rgba='0.78 0.78 0.76 1', **_COLLIDE)
        (x0, x1), (y0, y1) = table.x_range, table.y_range
        floor_z = table.top_z - table.height
        # Walls behind and beside the robot, so the external view has a background instead of black.
        ET.SubElement(world, 'geom', name='wall_back', type='plane', size='3 1.5 0.1', pos=_fmt((x0 - 0.6, 0, floor_z + 1.5)),
                      quat=_fmt(quat_of(rpy_matrix((0.0, math.pi / 2, 0.0)))), rgba='0.86 0.87 0.9 1', **_VISUAL)
        for name, y, roll in (('wall_left', y1 + 0.8, math.pi / 2), ('wall_right', y0 - 0.8, -math.pi / 2)):
            ET.SubElement(world, 'geom', name=name, type='plane', size='3 1.5 0.1', pos=_fmt((0, y, floor_z + 1.5)),
                          quat=_fmt(quat_of(rpy_matrix((roll, 0.0, 0.0)))), rgba='0.9 0.88 0.84 1', **_VISUAL)
        ET.SubElement(world, 'geom', name='table', type='box',
                      size=_fmt(((x1 - x0) / 2, (y1 - y0) / 2, table.thickness / 2)),
                      pos=_fmt(((x0 + x1) / 2, (y0 + y1) / 2, table.top_z - table.thickness / 2)),
                      rgba=_fmt(table.rgba), friction='1 0.005 0.0001', **_COLLIDE)
        for i, (x, y) in enumerate(((x0, y0), (x0, y1), (x1, y0), (x1, y1))):
            leg_h = table.height - table.thickness
            ET.SubElement(world, 'geom', name=f'table_leg{i}', type='box', size=_fmt((0.025, 0.025, leg_h / 2)),
                          pos=_fmt((x + math.copysign(0.05, -x), y + math.copysign(0.05, -y),
                                    table.top_z - table.thickness - leg_h / 2)),
                          rgba=_fmt(table.rgba), **_VISUAL)

    def _object(self, world: ET.Element) -> None:
        obj, table = self.config.object, self.config.table
        body = ET.SubElement(world, 'body', name='object',
                             pos=_fmt((obj.xy[0], obj.xy[1], table.top_z + obj.half_size[2])))
        ET.SubElement(body, 'freejoint', name='object_free')
        ET.SubElement(body, 'geom', name='object', type='box', size=_fmt(obj.half_size), mass=f'{obj.mass:g}',
                      rgba=_fmt(obj.rgba), friction=f'{obj.friction:g} 0.01 0.0001', condim='4', **_COLLIDE)

    # --- robot -------------------------------------------------------------------------------
    def _link(self, parent_el: ET.Element, link: str, joint: UrdfJoint | None) -> None:
        if joint is None and link == 'world':
            # URDF's conventional 'world' root is MuJoCo's worldbody (the name is reserved there).
            for child in self.chain.children(link):
                self._link(parent_el, child.child, child)
            return
        if joint is None:
            body = ET.SubElement(parent_el, 'body', name=link, pos='0 0 0')
        else:
            body = ET.SubElement(parent_el, 'body', name=link, pos=_fmt(joint.xyz),
                                 quat=_fmt(quat_of(rpy_matrix(joint.rpy))))
        body.set('gravcomp', '1')
        if joint is not None and joint.type != 'fixed':
            self._joint(body, joint)
        children = self.chain.children(link)
        self._geoms(body, link, children)
        for pad in self.pads_by_link.get(link, []):
            self._pad(body, pad)
        for camera in self.cameras_by_link.get(link, []):
            self._camera(body, camera)
        for child in children:
            self._link(body, child.child, child)

    def _joint(self, body: ET.Element, joint: UrdfJoint) -> None:
        kind = 'slide' if joint.type == 'prismatic' else 'hinge'
        attrs = {'name': joint.name, 'type': kind, 'axis': _fmt(joint.axis)}
        if joint.lower is not None and joint.upper is not None:
            attrs['range'] = _fmt((joint.lower, joint.upper))
        gripper = joint.name == GRIPPER_JOINT or joint.mimic is not None
        drive = self.config.drive
        attrs['armature'] = '0.001' if gripper else f'{drive.arm_armature:g}'
        attrs['damping'] = f'{drive.gripper_damping:g}' if gripper else '0.5'
        ET.SubElement(body, 'joint', **attrs)

    def _geoms(self, body: ET.Element, link: str, children: list[UrdfJoint]) -> None:
        if 'finger' in link:
            return  # finger geometry is built around the pad (see _pad)
        if 'knuckle' in link:
            self._knuckle(body, link)
            return
        if 'gripper_base' in link:
            ET.SubElement(body, 'geom', name=f'{link}_geom', type='box', size='0.028 0.045 0.035',
                          pos='0 0 0.035', rgba=_GRIPPER_RGBA, **_VISUAL)
            return
        radius = _LINK_RADIUS.get(link)
        if radius is None:
            return  # frames without geometry (link_eef, link_tcp, ...)
        ET.SubElement(body, 'geom', name=f'{link}_hub', type='sphere', size=f'{radius * 1.05:g}',
                      rgba=_JOINT_RGBA, **_VISUAL)
        for child in children:
            end = np.asarray(child.xyz)
            if np.linalg.norm(end) > 0.01:
                ET.SubElement(body, 'geom', name=f'{link}_to_{child.child}', type='capsule', size=f'{radius:g}',
                              fromto=_fmt(np.concatenate([np.zeros(3), end])), rgba=_ARM_RGBA, **_VISUAL)

    def _knuckle(self, body: ET.Element, link: str) -> None:
        side = link.split('_')[0]
        # Both bars of the four-bar have the outer knuckle -> finger offset (a parallelogram).
        finger_joints = [j for j in self.chain.joints if j.parent == f'{side}_outer_knuckle']
        if not finger_joints:
            return
        end = np.asarray(finger_joints[0].xyz)
        ET.SubElement(body, 'geom', name=f'{link}_bar', type='capsule', size='0.006',
                      fromto=_fmt(np.concatenate([np.zeros(3), end])), rgba=_GRIPPER_RGBA, **_VISUAL)

    def _pad(self, body: ET.Element, pad) -> None:
        """Pad geom + site (rig pose), and the finger tip block behind it, in the finger link frame."""
        phys = self.config.pads
        positions = self.rig.sensor.positions
        cell = _cell_half(positions)
        half_x = float(np.max(np.abs(positions[:, 0]))) + cell + phys.margin
        half_y = float(np.max(np.abs(positions[:, 1]))) + cell + phys.margin
        rotation = rpy_matrix(pad.rpy)
        origin = np.asarray(pad.xyz, dtype=float)
        quat = _fmt(quat_of(rotation))
        normal = rotation[:, 2]
        ET.SubElement(body, 'site', name=pad_site_name(pad.name), pos=_fmt(origin), quat=quat, size='0.002',
                      rgba='0 1 0 0.5', group='4')
        ET.SubElement(body, 'geom', name=pad_geom_name(pad.name), type='box',
                      size=_fmt((half_x, half_y, phys.thickness / 2)),
                      pos=_fmt(origin - normal * phys.thickness / 2), quat=quat, rgba=_PAD_RGBA,
                      friction=f'{phys.friction:g} 0.02 0.0001', condim='4', solref=_fmt(phys.solref),
                      priority='1', **_COLLIDE)
        tip_depth = 0.016
        tip_centre = origin - normal * (phys.thickness + tip_depth / 2)
        ET.SubElement(body, 'geom', name=f'{pad.name}_fingertip', type='box',
                      size=_fmt((half_x + 0.002, half_y + 0.002, tip_depth / 2)), pos=_fmt(tip_centre), quat=quat,
                      rgba=_GRIPPER_RGBA, friction='0.6 0.005 0.0001', **_COLLIDE)
        ET.SubElement(body, 'geom', name=f'{pad.name}_finger_bar', type='capsule', size='0.008',
                      fromto=_fmt(np.concatenate([np.zeros(3), tip_centre])), rgba=_GRIPPER_RGBA, **_VISUAL)

    def _camera(self, body: ET.Element, camera: CameraConfig) -> None:
        rotation = rpy_matrix(camera.rpy) @ OPTICAL_M_MJCAM
        ET.SubElement(body, 'camera', name=camera.name, pos=_fmt(camera.xyz), quat=_fmt(quat_of(rotation)),
                      **camera_intrinsic_attributes(camera))

    def _equalities(self, root: ET.Element) -> None:
        mimics = [j for j in self.chain.joints if j.mimic is not None]
        if not mimics:
            return
        equality = ET.SubElement(root, 'equality')
        for joint in mimics:
            driver, multiplier, offset = joint.mimic  # type: ignore[misc]
            ET.SubElement(equality, 'joint', name=f'mimic_{joint.name}', joint1=joint.name, joint2=driver,
                          polycoef=_fmt((offset, multiplier, 0, 0, 0)),
                          solref=_fmt(self.config.drive.mimic_solref), solimp='0.95 0.99 0.001')

    def _actuators(self, root: ET.Element) -> None:
        drive = self.config.drive
        actuator = ET.SubElement(root, 'actuator')
        arm = [j for j in self.chain.moving_joints() if j.mimic is None and j.name != GRIPPER_JOINT]
        if len(arm) != len(drive.arm_kp):
            raise SimModelError(f'{self.chain.source}: {len(arm)} arm joints, but {len(drive.arm_kp)} arm_kp gains')
        for joint, kp in zip(arm, drive.arm_kp, strict=True):
            attrs = {'name': joint.name, 'joint': joint.name, 'kp': f'{kp:g}',
                     'dampratio': f'{drive.arm_damping_ratio:g}'}
            if joint.effort > 0:
                attrs['forcerange'] = _fmt((-joint.effort, joint.effort))
            if joint.lower is not None and joint.upper is not None:
                attrs['ctrlrange'] = _fmt((joint.lower, joint.upper))
            ET.SubElement(actuator, 'position', **attrs)
        grip = self.chain.joint(GRIPPER_JOINT)
        ET.SubElement(actuator, 'position', name=GRIPPER_JOINT, joint=GRIPPER_JOINT, kp=f'{drive.gripper_kp:g}',
                      forcerange=_fmt((-drive.gripper_torque, drive.gripper_torque)),
                      ctrlrange=_fmt((grip.lower, grip.upper)))


def build_mjcf(chain: UrdfChain, rig: Rig, config: SimConfig | None = None) -> str:
    """MJCF XML of the rig: robot from ``chain``, pads and cameras from ``rig``, the rest from ``config``.

    :raises SimModelError: naming the rig field or URDF element the sim cannot model.
    """
    return _Builder(chain, rig, config or SimConfig()).build()
