"""The kinematic tree of a URDF, as the simulator needs it: joint origins, axes, limits, mimics.

The sim builds its MuJoCo bodies from the same URDF the overlay's Pinocchio model reads (the rig
file's ``robot.urdf``), so one file fixes every link frame in both; geometry and inertia are the
sim's own primitives (meshes are not needed and not shipped). Pinocchio is not used here because it
merges fixed joints into frames and drops mimic tags, both of which the MJCF needs explicitly.
"""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from pathlib import Path

from vt_sim.errors import SimModelError

JOINT_TYPES = ('revolute', 'continuous', 'prismatic', 'fixed')


@dataclasses.dataclass(frozen=True)
class UrdfJoint:
    """One URDF joint: the child link's frame is ``origin`` in the parent's, then the joint motion.

    :param xyz: origin translation, metres, parent link frame.
    :param rpy: origin rotation, URDF fixed-axis roll-pitch-yaw, radians.
    :param axis: unit motion axis in the child frame (ignored for fixed joints).
    :param lower: lower limit (radians or metres); ``None`` for continuous/fixed joints.
    :param upper: upper limit, as ``lower``.
    :param effort: effort limit (N m or N), 0 when the URDF has none.
    :param mimic: ``(driver joint, multiplier, offset)`` or ``None``.
    """

    name: str
    type: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float]
    lower: float | None
    upper: float | None
    effort: float
    mimic: tuple[str, float, float] | None


@dataclasses.dataclass(frozen=True)
class UrdfChain:
    """The tree: every joint by child link, and the children of each link in file order."""

    source: str
    root: str
    links: tuple[str, ...]
    joints: tuple[UrdfJoint, ...]

    def joint(self, name: str) -> UrdfJoint:
        for joint in self.joints:
            if joint.name == name:
                return joint
        raise SimModelError(f'{self.source}: no joint named {name!r}')

    def children(self, link: str) -> list[UrdfJoint]:
        return [j for j in self.joints if j.parent == link]

    def moving_joints(self) -> list[UrdfJoint]:
        return [j for j in self.joints if j.type != 'fixed']


def _floats(text: str | None, count: int, default: tuple[float, ...], where: str) -> tuple[float, ...]:
    if text is None:
        return default
    try:
        values = tuple(float(v) for v in text.split())
    except ValueError:
        raise SimModelError(f'{where}: expected {count} numbers, got {text!r}') from None
    if len(values) != count:
        raise SimModelError(f'{where}: expected {count} numbers, got {text!r}')
    return values


def _parse_joint(element: ET.Element, source: str) -> UrdfJoint:
    name = element.get('name', '')
    where = f'{source}: joint {name!r}'
    kind = element.get('type', '')
    if kind not in JOINT_TYPES:
        raise SimModelError(f'{where}: type {kind!r} is not one of {", ".join(JOINT_TYPES)}')
    parent, child = element.find('parent'), element.find('child')
    if parent is None or child is None or not parent.get('link') or not child.get('link'):
        raise SimModelError(f'{where}: needs <parent link=...> and <child link=...>')
    origin = element.find('origin')
    xyz = _floats(origin.get('xyz') if origin is not None else None, 3, (0.0, 0.0, 0.0), f'{where}: origin xyz')
    rpy = _floats(origin.get('rpy') if origin is not None else None, 3, (0.0, 0.0, 0.0), f'{where}: origin rpy')
    axis_el = element.find('axis')
    axis = _floats(axis_el.get('xyz') if axis_el is not None else None, 3, (1.0, 0.0, 0.0), f'{where}: axis')
    norm = sum(a * a for a in axis) ** 0.5
    if kind != 'fixed' and norm < 1e-9:
        raise SimModelError(f'{where}: axis {axis!r} has zero length')
    axis = tuple(a / norm for a in axis) if norm else axis
    limit = element.find('limit')
    lower = upper = None
    effort = 0.0
    if limit is not None:
        effort = float(limit.get('effort', '0'))
        if kind in ('revolute', 'prismatic'):
            lower, upper = float(limit.get('lower', '0')), float(limit.get('upper', '0'))
            if lower > upper:
                raise SimModelError(f'{where}: limit lower {lower} > upper {upper}')
    elif kind in ('revolute', 'prismatic'):
        raise SimModelError(f'{where}: a {kind} joint needs <limit lower upper>')
    mimic_el = element.find('mimic')
    mimic = None
    if mimic_el is not None:
        if not mimic_el.get('joint'):
            raise SimModelError(f'{where}: <mimic> without joint=')
        mimic = (mimic_el.get('joint', ''), float(mimic_el.get('multiplier', '1')), float(mimic_el.get('offset', '0')))
    return UrdfJoint(name, kind, parent.get('link', ''), child.get('link', ''), xyz, rpy, axis,  # type: ignore[arg-type]
                     lower, upper, effort, mimic)


def parse_urdf(text: str, source: str = 'urdf') -> UrdfChain:
    """Parse URDF XML into a :class:`UrdfChain`.

    :raises SimModelError: naming the source and joint, for XML errors, a missing link, a joint type
        the sim does not model (floating, planar), a link with two parents, or a mimic of a non-joint.
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise SimModelError(f'{source}: not valid URDF XML: {exc}') from None
    if root.tag != 'robot':
        raise SimModelError(f'{source}: the root element is <{root.tag}>, not <robot>')
    links = tuple(link.get('name', '') for link in root.findall('link'))
    joints = tuple(_parse_joint(j, source) for j in root.findall('joint'))
    known = set(links)
    parent_of: dict[str, str] = {}
    for joint in joints:
        for link in (joint.parent, joint.child):
            if link not in known:
                raise SimModelError(f'{source}: joint {joint.name!r} refers to link {link!r}, which is not defined')
        if joint.child in parent_of:
            raise SimModelError(f'{source}: link {joint.child!r} has two parent joints')
        parent_of[joint.child] = joint.name
    names = {j.name for j in joints}
    for joint in joints:
        if joint.mimic is not None and joint.mimic[0] not in names:
            raise SimModelError(f'{source}: joint {joint.name!r} mimics {joint.mimic[0]!r}, which is not a joint')
    roots = [link for link in links if link not in parent_of]
    if len(roots) != 1:
        raise SimModelError(f'{source}: expected one root link, found {roots!r}')
    return UrdfChain(source, roots[0], links, joints)


def load_urdf(path: str | Path) -> UrdfChain:
    """Read and parse a URDF file; :raises SimModelError: naming the file when it cannot be read."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise SimModelError(f'{path}: cannot read the URDF: {exc.strerror}') from None
    return parse_urdf(text, path.name)
