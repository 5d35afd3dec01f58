"""Exports for the other schemas, on scripted recordings with known answers (npz: lossless frames).

* DROID (joint velocities + gripper position actions; joint_position / gripper_position state):
  the droid preset with its action resized to the scripted robot's five arm joints;
* the Proprio baseline (visible_touch_xarm_proprio): the 12-D contact wrench of the normalized taxels;
* the Tac-View baseline (visible_touch_xarm_tacview): the Tac-View image as a third image slot.

Keys, component order and shapes come from vt_policy_bridge's presets, never restated here.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from vt_dataset.errors import DatasetError
from vt_dataset.export import ExportOptions, export
from vt_dataset.synthetic import CONTACT_UT, SCALE_UT
from vt_msgs_py.errors import VtError
from vt_overlay.image_io import image_message
from vt_overlay.renderers.tac_view import TacView
from vt_overlay.rig import load_rig
from vt_policy_bridge.images import preprocess
from vt_policy_bridge.schemas import load_schema, preset_path


@pytest.fixture(scope='module')
def droid5(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The droid preset, its action for a five-joint arm (5 velocities + the gripper position)."""
    doc = yaml.safe_load(preset_path('droid').read_text())
    doc['action']['dim'] = 6
    doc['action']['fields'] = doc['action']['fields'][:5] + doc['action']['fields'][-1:]
    doc['action']['gripper']['index'] = 5
    path = tmp_path_factory.mktemp('schema') / 'droid5.yaml'
    path.write_text(yaml.safe_dump(doc))
    return path


def test_droid_state_and_joint_velocity_actions(demos, options: ExportOptions, droid5: Path, tmp_path: Path):
    opts = dataclasses.replace(options, schema=str(droid5), fmt='npz', variants=('none',))
    export([demos['good_cube']], opts, tmp_path, jobs=1, progress=False)
    data = np.load(tmp_path / 'none/episode_000000.npz')
    preset = load_schema('droid')
    assert [k.removeprefix('observation/') for k in preset.keys()[:-1]] == [
        'exterior_image_1_left', 'wrist_image_left', 'joint_position', 'gripper_position']
    assert data['exterior_image_1_left'].shape == data['wrist_image_left'].shape == (45, 224, 224, 3)
    # 15 Hz: the arm moves from tick 15 (1.0 s); 45 kept steps, frame j observes tick 15 + j
    q, grip, actions = data['joint_position'], data['gripper_position'], data['actions']
    assert q.shape == (45, 5) and grip.shape == (45, 1) and actions.shape == (45, 6)
    j = np.arange(45)
    expected = np.stack([0.3 + 0.02 * j / 15, 0 * j, 0.2 + 0 * j, 0.1 * j / 15, 0.5 + 0 * j], axis=1)
    assert q == pytest.approx(expected, abs=1e-6)
    # v = dq / max_joint_delta_rad (0.2 rad per step): 0.02 m/s and 0.1 rad/s at 15 Hz
    assert actions[:, :5] == pytest.approx(np.tile([0.02 / 15 / 0.2, 0, 0, 0.1 / 15 / 0.2, 0], (45, 1)), abs=1e-6)
    # the bridge's decoding, q + v / max(1, max|v|) * 0.2, reproduces the next state
    assert q[:-1] + actions[:-1, :5] * preset.action.max_joint_delta_rad == pytest.approx(q[1:], abs=1e-6)
    # gripper position action = the measured closure at the next tick (0 open .. 1 closed)
    assert actions[:-1, 5] == pytest.approx(grip[1:, 0], abs=1e-7)
    assert grip.max() == pytest.approx(1.0) and grip.min() == 0.0


def test_the_droid_preset_needs_seven_arm_joints(demos, options: ExportOptions, tmp_path: Path):
    with pytest.raises(DatasetError, match='need 7 arm joints, --arm-joints gives 5'):
        export([demos['good_cube']], dataclasses.replace(options, schema='droid', variants=('none',)), tmp_path,
               jobs=1, progress=False)


def test_proprio_state_carries_the_contact_wrench(demos, options: ExportOptions, tmp_path: Path):
    opts = dataclasses.replace(options, schema='visible_touch_xarm_proprio', fmt='lerobot', variants=('none',))
    export([demos['good_cube']], opts, tmp_path, jobs=1, progress=False)
    info = json.loads((tmp_path / 'none/meta/info.json').read_text())
    names = info['features']['state']['names']
    assert len(names) == 20 and names[8:14] == ['left_fx', 'left_fy', 'left_fz', 'left_tx', 'left_ty', 'left_tz']
    import pyarrow.parquet as pq

    state = np.asarray(pq.read_table(tmp_path / 'none/data/chunk-000/episode_000000.parquet')
                       .column('state').to_pylist())
    wrench = state[:, 8:]
    # closed (contact) for ticks 2.2 .. 3.5 s = frames 12 .. 25: every taxel reads 30 / 40 on z,
    # so each pad's force is 9 x 0.75 along z and the torques cancel on the symmetric grid
    pad = [0, 0, 9 * CONTACT_UT / SCALE_UT, 0, 0, 0]
    contact = np.flatnonzero(np.abs(wrench).max(axis=1) > 0).tolist()
    assert contact == list(range(12, 26))
    assert wrench[12:26] == pytest.approx(np.tile(pad + pad, (14, 1)), abs=1e-6)


def test_tac_view_slot_is_rendered_from_the_taxels(demos, options: ExportOptions, rig_dir: Path, tmp_path: Path):
    opts = dataclasses.replace(options, schema='visible_touch_xarm_tacview', fmt='npz', variants=('none',))
    summary = export([demos['good_cube']], opts, tmp_path, jobs=1, progress=False)
    assert not summary.report.failures
    data = np.load(tmp_path / 'none/episode_000000.npz')
    tac = data['tac_view_image']
    assert tac.shape == (30, 224, 224, 3)
    rig = load_rig(rig_dir / 'rig.yaml')
    view = TacView(rig.sensor.positions, [p.name for p in rig.sensor.pads], [p.color for p in rig.sensor.pads])

    def expected(z: float) -> np.ndarray:
        readings = np.zeros((2, 9, 3))
        readings[:, :, 2] = z
        return preprocess(image_message(view.render(readings).copy(), 'rgb8', 0, ''), 224, 224)

    # frame 2 = tick 1.2 s (open), frame 20 = tick 3.0 s (closed: z = 30 / 40 on every taxel)
    np.testing.assert_array_equal(tac[2], expected(0.0))
    np.testing.assert_array_equal(tac[20], expected(CONTACT_UT / SCALE_UT))
    assert not np.array_equal(tac[2], tac[20])


def test_a_slot_no_camera_feeds_is_refused(demos, options: ExportOptions, droid5: Path, tmp_path: Path):
    doc = yaml.safe_load(droid5.read_text())
    doc['images'][0]['topic'] = '/camera/side/color/image_raw'
    bad = tmp_path / 'bad.yaml'
    bad.write_text(yaml.safe_dump(doc))
    with pytest.raises(VtError, match='reads /camera/side/color/image_raw, which is no camera'):
        export([demos['good_cube']], dataclasses.replace(options, schema=str(bad)), tmp_path / 'o', jobs=1,
               progress=False)
