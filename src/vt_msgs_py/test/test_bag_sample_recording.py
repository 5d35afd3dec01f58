"""The committed sample recording (data/sample) holds what issue 2 item 6 asks, and is exactly
what scripts/make_sample_recording.py produces."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
import yaml

from vt_msgs_py.bag import bag_info, open_bag
from vt_msgs_py.convert import (
    camera_info_to_intrinsics,
    compressed_to_numpy,
    image_to_numpy,
    joint_state_to_dict,
    taxels_to_numpy,
)
from vt_msgs_py.testing import shared_data

ROOT = Path(__file__).resolve().parents[3]
SAMPLE = ROOT / 'data' / 'sample'
SCRIPT = ROOT / 'scripts' / 'make_sample_recording.py'
CAMERA_YAML = shared_data('camera/d435_color_640x480.yaml')
EXPECTED = {
    '/camera/external/color/image_raw': ('sensor_msgs/msg/Image', 15),
    '/camera/external/color/camera_info': ('sensor_msgs/msg/CameraInfo', 15),
    '/camera/wrist/color/image_raw/compressed': ('sensor_msgs/msg/CompressedImage', 15),
    '/camera/wrist/color/camera_info': ('sensor_msgs/msg/CameraInfo', 15),
    '/joint_states': ('sensor_msgs/msg/JointState', 100),
    '/vt/taxels/raw': ('vt_msgs/msg/TaxelArray', 50),
    '/vt/taxels': ('vt_msgs/msg/TaxelArray', 50),
}


def load_script() -> ModuleType:
    spec = importlib.util.spec_from_file_location('make_sample_recording', SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up while the script loads
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope='module')
def decoded() -> dict[str, list[tuple[int, object]]]:
    out: dict[str, list[tuple[int, object]]] = {}
    for msg in open_bag(SAMPLE):
        out.setdefault(msg.topic, []).append((msg.log_time_ns, msg.decode()))
    return out


def stamp_ns(msg: object) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def test_bag_sample_layout_size_topics_and_rates() -> None:
    files = sorted(p.name for p in SAMPLE.iterdir())
    assert files == ['README.md', 'metadata.yaml', 'sample_0.mcap', 'scale.yaml']
    assert sum(p.stat().st_size for p in SAMPLE.iterdir()) < 5e6
    info = bag_info(SAMPLE)
    assert {t: (i.msgtype, i.count) for t, i in info.topics.items()} == {
        t: (msgtype, 3 * rate) for t, (msgtype, rate) in EXPECTED.items()
    }
    assert 2.9e9 < info.duration_ns < 3.1e9


def test_bag_sample_stamps_are_on_each_rate_grid(decoded: dict) -> None:
    for topic, (_, rate) in EXPECTED.items():
        stamps = np.array([stamp_ns(m) for _, m in decoded[topic]])
        assert np.all(np.abs(np.diff(stamps) - 1e9 / rate) <= 1), topic
        assert all(log > stamp_ns(m) for log, m in decoded[topic])  # recorded after it was sampled


def test_bag_sample_cameras(decoded: dict) -> None:
    doc = yaml.safe_load(CAMERA_YAML.read_text())
    k = np.array(doc['camera_matrix']['data']).reshape(3, 3)
    external = camera_info_to_intrinsics(decoded['/camera/external/color/camera_info'][0][1])
    assert (external.width, external.height) == (640, 480) and np.array_equal(external.K, k)
    wrist = camera_info_to_intrinsics(decoded['/camera/wrist/color/camera_info'][0][1])
    assert (wrist.width, wrist.height) == (424, 240)
    assert wrist.fx == pytest.approx(k[0, 0] * 424 / 640) and wrist.fy == pytest.approx(k[1, 1] * 240 / 480)
    frames = [image_to_numpy(m) for _, m in decoded['/camera/external/color/image_raw']]
    assert decoded['/camera/external/color/image_raw'][0][1].encoding == 'rgb8'
    assert all(f.shape == (480, 640, 3) for f in frames)
    moving = np.abs(frames[0].astype(int) - frames[12].astype(int)).sum(axis=2) > 30
    assert 500 < moving.sum() < 0.2 * moving.size  # something moves, most of the scene does not
    wrist_msg = decoded['/camera/wrist/color/image_raw/compressed'][0][1]
    assert 'jpeg' in wrist_msg.format
    assert compressed_to_numpy(wrist_msg).shape == (240, 424, 3)


def test_bag_sample_joint_states(decoded: dict) -> None:
    states = [(stamp_ns(m), joint_state_to_dict(m)) for _, m in decoded['/joint_states']]
    t0 = states[0][0]
    assert list(states[0][1]) == [f'joint{i}' for i in range(1, 8)] + ['drive_joint']
    q = np.array([[s[f'joint{i}'] for i in range(1, 8)] for _, s in states])
    assert np.abs(q - [0, -0.3, 0, 0.6, 0, 0.9, 0]).max() < 0.1
    assert np.abs(np.diff(q, axis=0)).max() < 0.01  # smooth at 100 Hz
    grip = {round((t - t0) / 1e7): s['drive_joint'] for t, s in states}  # key: centiseconds
    assert grip[0] == 0.0 and grip[79] == 0.0 and grip[120] == pytest.approx(0.6)
    assert grip[230] == pytest.approx(0.6) and grip[290] == pytest.approx(0.0)
    assert 0.0 < grip[100] < 0.6 and 0.0 < grip[260] < 0.6


def test_bag_sample_taxels_and_scale(decoded: dict) -> None:
    scale_doc = yaml.safe_load((SAMPLE / 'scale.yaml').read_text())
    assert scale_doc['pads'] == ['left', 'right'] and scale_doc['taxels_per_pad'] == 9
    scale = np.array(scale_doc['scale'])
    assert scale.shape == (2, 9, 3) and (scale > 0).all()
    raw = [taxels_to_numpy(m) for _, m in decoded['/vt/taxels/raw']]
    norm = [taxels_to_numpy(m) for _, m in decoded['/vt/taxels']]
    assert not raw[0].normalized and norm[0].normalized and raw[0].frame_ids == ('left_pad', 'right_pad')
    t0 = raw[0].stamp_ns
    for r, n in zip(raw, norm, strict=True):
        assert r.stamp_ns == n.stamp_ns
        np.testing.assert_allclose(n.readings, np.clip(r.readings / scale, -1, 1), atol=1e-12)
        t = (r.stamp_ns - t0) / 1e9
        if t < 1.2 or t > 2.4:
            assert np.abs(r.readings).max() < 3.5  # noise only, about +-2
    peak = max(r.readings[:, :, 2].max(axis=1).min() for r in raw)  # both pads pressed at once
    assert 250 < peak < 320
    shear = [r.readings[:, :, 0] for r in raw]
    assert max(s.max() for s in shear) > 60 and min(s.min() for s in shear) < -60
    pressed = raw[int(1.8 * 50)].readings[:, :, 2]
    profiles = pressed / pressed.max(axis=1, keepdims=True)
    assert np.abs(profiles[0] - profiles[1]).max() > 0.3  # the contact sits differently on each pad


def test_bag_sample_is_what_the_script_generates(tmp_path: Path) -> None:
    script = load_script()
    out = tmp_path / 'sample'
    assert script.main(['-o', str(out)]) == 0
    for name in ('sample_0.mcap', 'metadata.yaml', 'scale.yaml'):
        assert (out / name).read_bytes() == (SAMPLE / name).read_bytes(), (
            f'data/sample/{name} is stale: run `make sample`'
        )


def test_bag_sample_script_is_deterministic_per_seed(tmp_path: Path) -> None:
    script = load_script()
    for run in ('a', 'b', 'c'):
        seed = '1' if run != 'c' else '2'
        assert script.main(['-o', str(tmp_path / run / 's'), '--duration', '0.4', '--seed', seed]) == 0
    a, b, c = ((tmp_path / r / 's' / 's_0.mcap').read_bytes() for r in 'abc')
    assert a == b and a != c
    with pytest.raises(SystemExit, match='exists; --force replaces'):
        script.main(['-o', str(tmp_path / 'a' / 's'), '--duration', '0.4'])
    assert script.main(['-o', str(tmp_path / 'a' / 's'), '--duration', '0.4', '--seed', '2', '--force']) == 0
    assert (tmp_path / 'a' / 's' / 's_0.mcap').read_bytes() == c
