"""Presets give exactly the keys, shapes and dtypes the policies expect; bad files fail clearly."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from vt_msgs_py.convert import dict_to_joint_state, numpy_to_image, numpy_to_taxels
from vt_msgs_py.errors import ConfigError
from vt_policy_bridge.backends.dry_run import HOME_JOINTS
from vt_policy_bridge.kinematics import DEFAULT_ARM_JOINTS
from vt_policy_bridge.observation import ObservationBuilder, expected_shapes
from vt_policy_bridge.schemas import PRESETS, load_schema, parse_schema, preset_path

NOW = 5_000_000_000


def fill(builder: ObservationBuilder, stamp: int = NOW - 10_000_000) -> None:
    for slot in builder.schema.images:
        builder.on_image(slot.topic, numpy_to_image(np.zeros((480, 640, 3), np.uint8), 'rgb8', stamp_ns=stamp), stamp)
    builder.on_joint_state(dict_to_joint_state({**HOME_JOINTS, 'drive_joint': 0.425}, stamp), stamp)
    if builder.schema.contact is not None:
        readings = np.zeros((2, 9, 3))
        builder.on_taxels(numpy_to_taxels(readings, ['left', 'right'], True, stamp), stamp)


@pytest.mark.parametrize('preset', PRESETS)
def test_every_preset_loads(preset):
    schema = load_schema(preset)
    assert schema.name == preset and schema.keys()[-1] == 'prompt'


def test_visible_touch_xarm_keys_shapes_dtypes(kinematics):
    schema = load_schema('visible_touch_xarm')
    builder = ObservationBuilder(schema, kinematics, DEFAULT_ARM_JOINTS)
    fill(builder)
    obs = builder.build(NOW, 'pick up the cube').data
    assert list(obs) == ['observation/image', 'observation/wrist_image', 'observation/state', 'prompt']
    for key in ('observation/image', 'observation/wrist_image'):
        assert obs[key].shape == (224, 224, 3) and obs[key].dtype == np.uint8
    assert obs['observation/state'].shape == (8,) and obs['observation/state'].dtype == np.float64
    assert obs['prompt'] == 'pick up the cube'
    state = obs['observation/state']
    np.testing.assert_allclose(state[:3], [0.4, 0.0, 0.3], atol=2e-4)       # TCP of the home pose, metres
    assert abs(np.linalg.norm(state[3:6]) - np.pi) < 1e-3                   # pointing down: a half turn
    assert state[6] == state[7] == pytest.approx(0.0)                       # drive 0.425 of 0.85: half closed
    assert dict(expected_shapes(schema, 7)) == {k: (v.shape, str(v.dtype)) for k, v in obs.items() if k != 'prompt'}
    action = schema.action
    assert (action.key, action.kind, action.horizon, action.dim, action.steps_per_chunk) == ('actions', 'ee_delta', 10, 7, 10)
    assert [f.unit for f in action.fields] == ['m', 'm', 'm', 'rad', 'rad', 'rad', '1']
    assert action.gripper.index == 6 and schema.control_rate_hz == 10


def test_proprio_adds_the_12d_contact_wrench(kinematics):
    schema = load_schema('visible_touch_xarm_proprio')
    builder = ObservationBuilder(schema, kinematics, DEFAULT_ARM_JOINTS)
    fill(builder)
    readings = np.zeros((2, 9, 3))
    readings[0, :, 2] = 0.5           # left pad pressed uniformly along +z
    readings[1, 2, 0] = 0.2           # right pad: taxel 2 (row 0, col 2) pushed along +x
    builder.on_taxels(numpy_to_taxels(readings, ['left', 'right'], True, NOW - 1000), NOW - 1000)
    state = builder.build(NOW, 'p').data['observation/state']
    assert state.shape == (20,) and state.dtype == np.float64
    wrench = state[8:]
    np.testing.assert_allclose(wrench[:6], [0, 0, 4.5, 0, 0, 0], atol=1e-12)
    # taxel 2 at (+pitch, -pitch, 0): torque = p x f = (0, 0, pitch * 0.2)
    np.testing.assert_allclose(wrench[6:], [0.2, 0, 0, 0, 0, 0.009 * 0.2], atol=1e-12)


def test_droid_keys_shapes_dtypes_and_action(kinematics):
    schema = load_schema('droid')
    builder = ObservationBuilder(schema, kinematics, DEFAULT_ARM_JOINTS)
    fill(builder)
    obs = builder.build(NOW, 'put the marker in the cup').data
    assert list(obs) == ['observation/exterior_image_1_left', 'observation/wrist_image_left',
                         'observation/joint_position', 'observation/gripper_position', 'prompt']
    assert obs['observation/exterior_image_1_left'].shape == (224, 224, 3)
    assert obs['observation/wrist_image_left'].dtype == np.uint8
    assert obs['observation/joint_position'].shape == (7,) and obs['observation/joint_position'].dtype == np.float64
    np.testing.assert_allclose(obs['observation/joint_position'], [HOME_JOINTS[n] for n in DEFAULT_ARM_JOINTS])
    assert obs['observation/gripper_position'].shape == (1,)
    assert obs['observation/gripper_position'][0] == pytest.approx(0.5)
    action = schema.action
    assert (action.kind, action.horizon, action.dim, action.steps_per_chunk) == ('joint_velocity', 15, 8, 8)
    assert action.gripper.index == 7 and action.gripper.encoding == 'closure'
    assert schema.control_rate_hz == 15


def test_tacview_preset_carries_the_tac_view_stream():
    schema = load_schema('visible_touch_xarm_tacview')
    assert {s.key: s.topic for s in schema.images}['observation/tac_view_image'] == '/vt/tac_view'


def test_any_image_topic_can_fill_a_slot():
    schema = load_schema('visible_touch_xarm').with_image_topics({'observation/image': '/vt/tac_view'})
    assert schema.images[0].topic == '/vt/tac_view'
    with pytest.raises(ConfigError, match=r'image_topics\[observation/nope\]: not an image key'):
        schema.with_image_topics({'observation/nope': '/x'})


def test_rot180_option_is_applied(kinematics):
    doc = yaml.safe_load(preset_path('visible_touch_xarm').read_text())
    doc['images'][0]['transform'] = 'rot180'
    schema = parse_schema(doc, 'custom.yaml')
    builder = ObservationBuilder(schema, kinematics, DEFAULT_ARM_JOINTS)
    fill(builder)
    image = np.zeros((224, 224, 3), np.uint8)
    image[0, 0] = 255
    builder.on_image(schema.images[0].topic, numpy_to_image(image, 'rgb8', stamp_ns=NOW), NOW)
    builder.on_image(schema.images[1].topic, numpy_to_image(image, 'rgb8', stamp_ns=NOW), NOW)
    obs = builder.build(NOW, 'p').data
    assert obs['observation/image'][-1, -1, 0] == 255 and obs['observation/wrist_image'][0, 0, 0] == 255


@pytest.mark.parametrize(('edit', 'message'), [
    (lambda d: d['action'].update(horizon=0), r'custom.yaml: action.horizon: 0 is not >= 1'),
    (lambda d: d['action'].update(steps_per_chunk=11), r'action.steps_per_chunk: 11 exceeds the horizon 10'),
    (lambda d: d['images'][0].update(transform='fliplr'), r"images\[0\].transform: 'fliplr' is not one of"),
    (lambda d: d['images'][1].update(size=[224]), r'images\[1\].size: \[224\] is not \[height, width\]'),
    (lambda d: d['vectors'][0]['components'].append({'kind': 'contact_wrench'}), r'contact: a contact_wrench'),
    (lambda d: d['images'][1].update(key='observation/image'), r'used twice: observation/image'),
    (lambda d: d['action']['gripper'].update(open_below=0.9), r'no consistent hysteresis band'),
    (lambda d: d.pop('action'), r'custom.yaml: action: missing'),
    (lambda d: d['images'][0].update(max_age_ms='fast'), r"images\[0\].max_age_ms: 'fast' is not a float"),
])
def test_bad_schema_files_name_file_field_and_value(edit, message):
    doc = yaml.safe_load(preset_path('visible_touch_xarm').read_text())
    edit(doc)
    with pytest.raises(ConfigError, match=message):
        parse_schema(doc, 'custom.yaml')


def test_unknown_preset_and_missing_file(tmp_path):
    with pytest.raises(ConfigError, match='cannot read'):
        load_schema(str(tmp_path / 'nope.yaml'))
    (tmp_path / 'bad.yaml').write_text('a: [1,\n')
    with pytest.raises(ConfigError, match='bad.yaml: not valid YAML'):
        load_schema(str(tmp_path / 'bad.yaml'))
