"""Observation schemas as data: which inputs fill which openpi keys, and what the action means.

A schema is a YAML file (the presets ship in ``vt_policy_bridge/config/schemas/``); the bridge
loads one by preset name or path. It says, per observation key,

* images: the topic (any image topic: a camera, the overlay output, the Tac-View image), the
  allowed age, the size after openpi's ``resize_with_pad`` and an optional ROT180/FLIPUD;
* vectors: dtype and the concatenated components (``ee_position`` 3, ``ee_axis_angle`` 3,
  ``gripper`` 1, ``joint_positions`` len(arm_joints), ``contact_wrench`` 12);
* the prompt key;

and the action: key, kind (``ee_delta`` or ``joint_velocity``), chunk shape, steps executed per
chunk, per-field units, and the gripper channel with its hysteresis thresholds.

Loading fails once, naming file, field and value: ``droid.yaml: action.horizon: 0 is not >= 1``.
"""

from __future__ import annotations

import dataclasses
from importlib import resources
from pathlib import Path
from typing import Any

from vt_msgs_py.errors import ConfigError
from vt_msgs_py.yaml_file import load_yaml

PRESETS = ('visible_touch_xarm', 'visible_touch_xarm_proprio', 'visible_touch_xarm_tacview', 'droid')
TRANSFORMS = ('none', 'rot180', 'flipud')
COMPONENT_KINDS = ('ee_position', 'ee_axis_angle', 'gripper', 'joint_positions', 'contact_wrench')
GRIPPER_ENCODINGS = ('pm1', 'closure')
ACTION_KINDS = ('ee_delta', 'joint_velocity')
VECTOR_DTYPES = ('float32', 'float64')
#: Size of each component; ``joint_positions`` depends on the robot's arm joints.
COMPONENT_SIZES = {'ee_position': 3, 'ee_axis_angle': 3, 'gripper': 1, 'contact_wrench': 12}


@dataclasses.dataclass(frozen=True)
class ImageSlot:
    """One image key: ``topic`` -> RGB uint8 (height, width, 3) after ``transform`` and letterboxing."""

    key: str
    topic: str
    max_age_ms: float
    height: int
    width: int
    transform: str = 'none'


@dataclasses.dataclass(frozen=True)
class Component:
    """One block of a state vector; ``encoding`` applies to ``gripper`` (pm1: -1..1, closure: 0..1)."""

    kind: str
    encoding: str = 'pm1'


@dataclasses.dataclass(frozen=True)
class VectorKey:
    """One vector key: the concatenation of its components, as ``dtype``."""

    key: str
    dtype: str
    components: tuple[Component, ...]

    def size(self, n_arm_joints: int) -> int:
        return sum(n_arm_joints if c.kind == 'joint_positions' else COMPONENT_SIZES[c.kind] for c in self.components)


@dataclasses.dataclass(frozen=True)
class ContactSource:
    """Where the contact wrench comes from: a normalized TaxelArray topic and the taxel grid."""

    topic: str
    max_age_ms: float
    rows: int
    cols: int
    pitch_m: float


@dataclasses.dataclass(frozen=True)
class ActionField:
    name: str
    unit: str
    meaning: str


@dataclasses.dataclass(frozen=True)
class GripperChannel:
    """The gripper channel of an action and its hysteresis (close above, open below)."""

    index: int
    encoding: str
    close_above: float
    open_below: float


@dataclasses.dataclass(frozen=True)
class ActionSpec:
    """What the server's reply means: ``key`` holds a (horizon, dim) chunk of ``kind`` actions."""

    key: str
    kind: str
    horizon: int
    dim: int
    steps_per_chunk: int
    fields: tuple[ActionField, ...]
    gripper: GripperChannel
    max_joint_delta_rad: float = 0.2


@dataclasses.dataclass(frozen=True)
class ObservationSchema:
    """A complete preset: inputs, prompt key, control rate and action definition."""

    name: str
    description: str
    control_rate_hz: float
    joint_state_max_age_ms: float
    images: tuple[ImageSlot, ...]
    vectors: tuple[VectorKey, ...]
    prompt_key: str
    action: ActionSpec
    contact: ContactSource | None = None
    source: str = ''

    def keys(self) -> list[str]:
        """Every observation key the bridge sends, in schema order (prompt last)."""
        return [s.key for s in self.images] + [v.key for v in self.vectors] + [self.prompt_key]

    def needs(self, kind: str) -> bool:
        return any(c.kind == kind for v in self.vectors for c in v.components)

    def with_image_topics(self, overrides: dict[str, str]) -> ObservationSchema:
        """A copy with image topics replaced by key (``{'observation/image': '/vt/tac_view'}``).

        :raises ConfigError: for a key the schema does not have.
        """
        known = {s.key for s in self.images}
        for key in overrides:
            if key not in known:
                raise ConfigError(self.source or self.name, f'image_topics[{key}]',
                                  f'not an image key of this schema ({", ".join(sorted(known))})')
        images = tuple(dataclasses.replace(s, topic=overrides.get(s.key, s.topic)) for s in self.images)
        return dataclasses.replace(self, images=images)


def preset_path(name: str) -> Path:
    """The YAML file of a shipped preset."""
    if name not in PRESETS:
        raise ConfigError('observation schema', 'preset', f'{name!r} is not one of {", ".join(PRESETS)}')
    return Path(str(resources.files('vt_policy_bridge').joinpath(f'config/schemas/{name}.yaml')))


def load_schema(name_or_path: str) -> ObservationSchema:
    """Load a preset by name (``'droid'``) or a schema file by path."""
    path = preset_path(name_or_path) if name_or_path in PRESETS else Path(name_or_path)
    return parse_schema(load_yaml(path, 'observation schema'), path.name)


class _Reader:
    """Typed access to one YAML mapping, every failure naming ``source: field``."""

    def __init__(self, source: str, doc: Any, where: str) -> None:
        if not isinstance(doc, dict):
            raise ConfigError(source, where or '(top level)', f'expected a mapping, got {type(doc).__name__}')
        self.source, self.doc, self.where = source, doc, where

    def _field(self, key: str) -> str:
        return f'{self.where}.{key}' if self.where else key

    def get(self, key: str, kind: type | tuple[type, ...], default: Any = dataclasses.MISSING) -> Any:
        if key not in self.doc:
            if default is dataclasses.MISSING:
                raise ConfigError(self.source, self._field(key), 'missing')
            return default
        value = self.doc[key]
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, kind) or (isinstance(value, bool) and kind in (int, float)):
            name = kind.__name__ if isinstance(kind, type) else '/'.join(k.__name__ for k in kind)
            raise ConfigError(self.source, self._field(key), f'{value!r} is not a {name}')
        return value

    def positive(self, key: str, kind: type, default: Any = dataclasses.MISSING, minimum: float = 1) -> Any:
        value = self.get(key, kind, default)
        if value < minimum:
            raise ConfigError(self.source, self._field(key), f'{value!r} is not >= {minimum:g}')
        return value

    def choice(self, key: str, choices: tuple[str, ...], default: Any = dataclasses.MISSING) -> str:
        value = self.get(key, str, default)
        if value not in choices:
            raise ConfigError(self.source, self._field(key), f'{value!r} is not one of {", ".join(choices)}')
        return value

    def items(self, key: str) -> list[_Reader]:
        value = self.get(key, list)
        return [_Reader(self.source, item, f'{self._field(key)}[{i}]') for i, item in enumerate(value)]

    def child(self, key: str) -> _Reader:
        return _Reader(self.source, self.get(key, dict), self._field(key))


def parse_schema(doc: Any, source: str) -> ObservationSchema:
    """Validate a loaded YAML document (see the module docstring for the layout)."""
    top = _Reader(source, doc, '')
    images = []
    for item in top.items('images'):
        size = item.get('size', list)
        if len(size) != 2 or not all(isinstance(n, int) and n > 0 for n in size):
            raise ConfigError(source, item._field('size'), f'{size!r} is not [height, width] in pixels')
        images.append(ImageSlot(item.get('key', str), item.get('topic', str), item.positive('max_age_ms', float),
                                size[0], size[1], item.choice('transform', TRANSFORMS, 'none')))
    vectors = []
    for item in top.items('vectors'):
        components = tuple(
            Component(c.choice('kind', COMPONENT_KINDS), c.choice('encoding', GRIPPER_ENCODINGS, 'pm1'))
            for c in item.items('components'))
        if not components:
            raise ConfigError(source, item._field('components'), 'empty')
        vectors.append(VectorKey(item.get('key', str), item.choice('dtype', VECTOR_DTYPES, 'float64'), components))
    contact = None
    if 'contact' in top.doc:
        c = top.child('contact')
        layout = c.child('layout')
        contact = ContactSource(c.get('topic', str), c.positive('max_age_ms', float), layout.positive('rows', int),
                                layout.positive('cols', int), layout.positive('pitch', float, minimum=0))
    action = _parse_action(top.child('action'), source)
    schema = ObservationSchema(
        name=top.get('name', str), description=top.get('description', str, ''),
        control_rate_hz=top.positive('control_rate_hz', float, minimum=0.1),
        joint_state_max_age_ms=top.positive('joint_state_max_age_ms', float),
        images=tuple(images), vectors=tuple(vectors), prompt_key=top.get('prompt_key', str, 'prompt'),
        action=action, contact=contact, source=source)
    keys = schema.keys()
    duplicates = sorted({k for k in keys if keys.count(k) > 1})
    if duplicates:
        raise ConfigError(source, 'keys', f'observation key(s) used twice: {", ".join(duplicates)}')
    if schema.needs('contact_wrench') and contact is None:
        raise ConfigError(source, 'contact', 'a contact_wrench component needs a contact: section')
    return schema


def _parse_action(reader: _Reader, source: str) -> ActionSpec:
    horizon = reader.positive('horizon', int)
    dim = reader.positive('dim', int)
    steps = reader.positive('steps_per_chunk', int)
    if steps > horizon:
        raise ConfigError(source, 'action.steps_per_chunk', f'{steps} exceeds the horizon {horizon}')
    fields = tuple(ActionField(f.get('name', str), str(f.get('unit', (str, int))), f.get('meaning', str, ''))
                   for f in reader.items('fields'))
    if len(fields) != dim:
        raise ConfigError(source, 'action.fields', f'{len(fields)} fields for dim {dim}')
    g = reader.child('gripper')
    gripper = GripperChannel(g.get('index', int), g.choice('encoding', GRIPPER_ENCODINGS),
                             g.get('close_above', float), g.get('open_below', float))
    if not 0 <= gripper.index < dim:
        raise ConfigError(source, 'action.gripper.index', f'{gripper.index} is outside [0, {dim - 1}]')
    if gripper.open_below > gripper.close_above:
        raise ConfigError(source, 'action.gripper', f'open_below {gripper.open_below} > close_above '
                                                     f'{gripper.close_above}: no consistent hysteresis band')
    kind = reader.choice('kind', ACTION_KINDS)
    if kind == 'ee_delta' and (dim != 7 or gripper.index != 6):
        raise ConfigError(source, 'action.dim', f'ee_delta actions are [dxyz, drotvec, grasp]: dim 7, got {dim}')
    return ActionSpec(reader.get('key', str, 'actions'), kind, horizon, dim, steps, fields, gripper,
                      reader.positive('max_joint_delta_rad', float, 0.2, minimum=0))
