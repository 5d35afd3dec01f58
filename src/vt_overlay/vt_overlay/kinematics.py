"""Pinocchio forward kinematics from a URDF file or URDF text (``/robot_description``).

The model is built once and treated as read-only; every consumer (one overlay engine, one test)
creates its own ``data`` scratch space, and FK is a pure function ``(model, data, q) ->
placements``. Transforms are named by frame pair: ``base_M_link`` is the pose of ``link`` in the
base frame. Only API present in both pin 2.7 (numpy 1.26) and pin 4.x is used.

Pinocchio lists a URDF's ``<mimic>`` joints as independent joints, so the mimic table is parsed
from the URDF text here and mimic coordinates are filled from their driver joint
(``q = multiplier * q_driver + offset``): the xArm gripper's five finger joints follow
``drive_joint``.
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from vt_msgs_py.errors import ConfigError, VtError


class KinematicsError(VtError):
    """A URDF cannot be used for forward kinematics; the message names its source."""


class JointStateError(VtError):
    """Joint positions are missing or too old for this frame; the message names the joint."""

    def __init__(self, joint: str, problem: str) -> None:
        self.joint = joint
        super().__init__(f'joint {joint!r}: {problem}')


@dataclasses.dataclass(frozen=True)
class Mimic:
    """``joint`` follows ``driver``: q_joint = multiplier * q_driver + offset (radians or metres)."""

    joint: str
    driver: str
    multiplier: float
    offset: float


@dataclasses.dataclass(frozen=True)
class _Coordinate:
    idx_q: int
    nq: int  # 1 for revolute/prismatic, 2 for continuous (cos, sin)


def _parse_urdf_tables(text: str, source: str) -> tuple[list[str], dict[str, str], dict[str, Mimic]]:
    """Links, joint types and mimic table from the URDF XML (Pinocchio does not expose mimics)."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise KinematicsError(f'{source}: not valid URDF XML: {exc}') from None
    if root.tag != 'robot':
        raise KinematicsError(f'{source}: the root element is <{root.tag}>, not <robot>')
    links = [link.get('name', '') for link in root.findall('link')]
    types: dict[str, str] = {}
    mimics: dict[str, Mimic] = {}
    for joint in root.findall('joint'):
        name = joint.get('name', '')
        types[name] = joint.get('type', '')
        tag = joint.find('mimic')
        if tag is None:
            continue
        try:
            mimics[name] = Mimic(
                joint=name,
                driver=tag.attrib['joint'],
                multiplier=float(tag.get('multiplier', '1')),
                offset=float(tag.get('offset', '0')),
            )
        except (KeyError, ValueError):
            raise KinematicsError(f'{source}: joint {name!r}: bad <mimic> {tag.attrib!r}') from None
    for mimic in mimics.values():
        if mimic.driver not in types:
            raise KinematicsError(f'{source}: joint {mimic.joint!r} mimics {mimic.driver!r}, which is not a joint')
        if mimic.driver in mimics:
            raise KinematicsError(f'{source}: joint {mimic.joint!r} mimics {mimic.driver!r}, itself a mimic joint')
    return links, types, mimics


class RobotModel:
    """A Pinocchio model plus what the URDF says that Pinocchio does not keep (mimic joints).

    :param urdf_text: the URDF XML.
    :param source: the file name or topic, for error messages.
    """

    def __init__(self, urdf_text: str, source: str = 'robot_description') -> None:
        self.source = source
        self.link_names, joint_types, self.mimics = _parse_urdf_tables(urdf_text, source)
        try:
            self.model = pin.buildModelFromXML(urdf_text)
        except (ValueError, RuntimeError) as exc:
            raise KinematicsError(f'{source}: Pinocchio cannot build a model: {exc}') from None
        self._coords: dict[str, _Coordinate] = {}
        for jid in range(1, self.model.njoints):
            name = self.model.names[jid]
            joint = self.model.joints[jid]
            if joint_types.get(name) == 'floating' or joint.nq > 2:
                raise KinematicsError(f'{source}: joint {name!r} is floating or planar; only 1-DoF joints are supported')
            self._coords[name] = _Coordinate(int(joint.idx_q), int(joint.nq))
        for mimic in self.mimics.values():
            if mimic.driver not in self._coords:
                raise KinematicsError(f'{source}: joint {mimic.joint!r} mimics {mimic.driver!r}, which does not move')
        #: joints whose positions must come from JointState, in model order.
        self.actuated = tuple(n for n in self._coords if n not in self.mimics)
        self._neutral = pin.neutral(self.model)
        # vectorised fill for the common case (every joint 1-DoF): q[idx] = values; mimics from drivers
        self._simple = all(self._coords[n].nq == 1 for n in self._coords)
        self._act_idx = np.array([self._coords[n].idx_q for n in self.actuated], dtype=np.intp)
        mimics = list(self.mimics.values())
        self._mimic_idx = np.array([self._coords[m.joint].idx_q for m in mimics], dtype=np.intp)
        self._driver_idx = np.array([self._coords[m.driver].idx_q for m in mimics], dtype=np.intp)
        self._mimic_mul = np.array([m.multiplier for m in mimics])
        self._mimic_off = np.array([m.offset for m in mimics])
        self._neutral_list: list[float] = self._neutral.tolist()
        self._act_list: list[int] = self._act_idx.tolist()
        self._mimic_list = [(int(i), int(d), float(m), float(o)) for i, d, m, o in zip(
            self._mimic_idx.tolist(), self._driver_idx.tolist(), self._mimic_mul.tolist(), self._mimic_off.tolist(), strict=True)]

    @classmethod
    def from_file(cls, path: str | Path) -> RobotModel:
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as exc:
            raise KinematicsError(f'{path}: cannot read the URDF: {exc.strerror}') from None
        return cls(text, path.name)

    def create_data(self) -> pin.Data:
        """A fresh scratch space: one per consumer, never shared between threads."""
        return self.model.createData()

    def frame_id(self, link: str, field: str = '', source: str | None = None) -> int:
        """Pinocchio frame id of a URDF link (``getFrameId`` alone would return ``nframes`` on a typo).

        :raises ConfigError: naming ``field`` (e.g. ``cameras[1].parent``) when the link does not exist.
        """
        if link not in self.link_names or not self.model.existFrame(link, pin.FrameType.BODY):
            raise ConfigError(source or self.source, field or 'link', f'{link!r} is not a URDF link')
        return int(self.model.getFrameId(link, pin.FrameType.BODY))

    def q_from_positions(self, positions: Mapping[str, float], out: np.ndarray | None = None) -> np.ndarray:
        """Configuration vector from joint positions by URDF name (radians / metres); mimics filled.

        :param positions: at least every joint in :attr:`actuated`; extra names are ignored.
        :param out: optional buffer of length ``model.nq`` reused across calls.
        :raises JointStateError: naming the first actuated joint without a (finite) position.
        """
        q = self._neutral.copy() if out is None else out
        try:
            values = [positions[name] for name in self.actuated]
        except KeyError as exc:
            raise JointStateError(str(exc.args[0]), 'no position received') from None
        if not self._simple:
            return self._fill_general(q, positions)
        if not math.isfinite(sum(values)):  # one Python sum catches any NaN or infinity
            name = next(n for n, v in zip(self.actuated, values, strict=True) if not math.isfinite(v))
            raise JointStateError(name, f'non-finite position {positions[name]!r}')
        full = self._neutral_list.copy()  # built in Python, handed to numpy once: cheaper than fancy indexing
        for index, value in zip(self._act_list, values, strict=True):
            full[index] = value
        for index, driver, multiplier, offset in self._mimic_list:
            full[index] = multiplier * full[driver] + offset
        q[:] = full
        return q

    def _fill_general(self, q: np.ndarray, positions: Mapping[str, float]) -> np.ndarray:
        """Joint by joint, for models with continuous joints (two coordinates each)."""
        for name in self.actuated:
            value = float(positions[name])
            if not math.isfinite(value):
                raise JointStateError(name, f'non-finite position {value!r}')
            self._set(q, name, value)
        for mimic in self.mimics.values():
            self._set(q, mimic.joint, mimic.multiplier * float(positions[mimic.driver]) + mimic.offset)
        return q

    def _set(self, q: np.ndarray, name: str, value: float) -> None:
        coord = self._coords[name]
        if coord.nq == 1:
            q[coord.idx_q] = value
        else:  # continuous joint: (cos, sin)
            q[coord.idx_q] = math.cos(value)
            q[coord.idx_q + 1] = math.sin(value)


def forward_kinematics(
    model: pin.Model, data: pin.Data, q: np.ndarray, frame_ids: Sequence[int], base_id: int
) -> np.ndarray:
    """Poses of ``frame_ids`` in the frame ``base_id``: a (K, 4, 4) array, metres.

    Pure in the sense that matters: the result depends only on ``q``; ``data`` is scratch space.
    Only the requested frames are updated (cheaper than ``updateFramePlacements``).
    """
    pin.forwardKinematics(model, data, q)
    out = np.empty((len(frame_ids), 4, 4))
    base_inv = pin.updateFramePlacement(model, data, base_id).inverse()
    for k, fid in enumerate(frame_ids):
        out[k] = (base_inv * pin.updateFramePlacement(model, data, fid)).homogeneous
    return out


def _parent_joint(model: pin.Model, frame_id: int) -> int:
    """The joint a frame hangs on (``parentJoint`` since pin 3, ``parent`` in pin 2.7)."""
    frame = model.frames[frame_id]
    return int(frame.parentJoint if hasattr(frame, 'parentJoint') else frame.parent)


class FrameSet:
    """The links one consumer needs, resolved to frame ids once, with its own ``data``.

    :param robot: the shared read-only model.
    :param links: (field, link) pairs, the field naming where the link came from in the rig file.
    :param base_frame: the frame poses are expressed in.
    :param source: the file the links came from (the rig file), for error messages.
    """

    def __init__(
        self,
        robot: RobotModel,
        links: Iterable[tuple[str, str]],
        base_frame: str,
        source: str | None = None,
        base_field: str = 'robot.base_frame',
    ) -> None:
        self.robot = robot
        self.data = robot.create_data()
        self.base_id = robot.frame_id(base_frame, base_field, source)
        self.links: list[str] = []
        ids: list[int] = []
        for field, link in links:
            fid = robot.frame_id(link, field, source)
            if link not in self.links:
                self.links.append(link)
                ids.append(fid)
        self.ids = ids
        self._q = pin.neutral(robot.model)
        self.index = {link: k for k, link in enumerate(self.links)}
        # Frames on no joint (fixed to the universe) never move: computed once, here.
        model = robot.model
        self._static = [_parent_joint(model, fid) == 0 for fid in ids]
        self._base_static = _parent_joint(model, self.base_id) == 0
        self._template = forward_kinematics(model, self.data, self._q, ids, self.base_id)
        if self._base_static:
            self._base_inv = pin.updateFramePlacement(model, self.data, self.base_id).inverse()
            # the usual case: the base frame is the URDF's root (or fixed to it at the origin)
            self._base_identity = bool(np.array_equal(self._base_inv.homogeneous, np.eye(4)))
        #: per row: (frame id, None) for a moving link, (-1, its pose) for one fixed to the universe
        self._rows = [(-1, self._template[k]) if fixed_ else (fid, None)
                      for k, (fid, fixed_) in enumerate(zip(ids, self._static, strict=True))]
        #: links whose pose in the base frame does not depend on q (static camera mounts).
        self.static_links = {link for link, fixed_ in zip(self.links, self._static, strict=True) if fixed_ and self._base_static}

    def static_pose(self, link: str) -> np.ndarray:
        """``base_M_link`` of a link in :attr:`static_links` (independent of q)."""
        if link not in self.static_links:
            raise ValueError(f'{link!r} moves with the joints; use compute()')
        return self._template[self.index[link]].copy()

    def compute(self, positions: Mapping[str, float]) -> np.ndarray:
        """(K, 4, 4) ``base_M_link`` for :attr:`links` in order, from joint positions by URDF name."""
        q = self.robot.q_from_positions(positions, self._q)
        if not self._base_static:
            return forward_kinematics(self.robot.model, self.data, q, self.ids, self.base_id)
        model, data, base_inv = self.robot.model, self.data, self._base_inv
        pin.forwardKinematics(model, data, q)
        update = pin.updateFramePlacement
        if self._base_identity:  # one array from the rows: moving links updated, fixed ones as computed once
            return np.array([update(model, data, fid).homogeneous if fid >= 0 else fixed for fid, fixed in self._rows])
        return np.array([(base_inv * update(model, data, fid)).homogeneous if fid >= 0 else fixed for fid, fixed in self._rows])
