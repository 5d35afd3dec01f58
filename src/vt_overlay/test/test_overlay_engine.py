"""The per-frame pipeline's decisions: what is drawn, what passes unchanged, and why."""

from __future__ import annotations

import dataclasses

import numpy as np
from overlay_testkit import BENCH_URDF, engine_for

from vt_msgs_py.convert import CameraIntrinsics, TaxelFrame
from vt_overlay.kinematics import RobotModel
from vt_overlay.overlay_engine import OverlayEngine
from vt_overlay.rig import load_rig

MS = 1_000_000


def blank() -> np.ndarray:
    return np.full((480, 640, 3), 50, np.uint8)


def test_missing_kinematics_leaves_the_frame_unchanged(bench_rig) -> None:
    rig = load_rig(bench_rig)
    engine = OverlayEngine(rig, None)
    img = blank()
    status = engine.render('front', img, 'rgb8', 0)
    assert not status.drawn and 'no robot model yet' in status.reason and (img == 50).all()
    engine.set_robot(RobotModel(BENCH_URDF, 'robot_description'))
    status = engine.render('front', img, 'rgb8', 0)
    assert not status.drawn and status.reason == "joint 'lift': never received on /joint_states"
    engine.joints.update(['lift'], [0.0], 0)
    assert engine.render('front', img, 'rgb8', 500 * MS).reason.startswith("joint 'lift': 500 ms old")
    status = engine.render('front', img, 'rgb8', 10 * MS)
    assert status.drawn and status.markers_only and 'no taxel sample' in status.reason
    assert (img != 50).any()


def test_stale_raw_or_partial_taxels_draw_markers_only(bench_rig) -> None:
    engine = engine_for(bench_rig)
    engine.add_taxels(TaxelFrame(0, ('left', 'right'), np.zeros((2, 9, 3)), False, ('l', 'r')))
    status = engine.render('front', blank(), 'rgb8', 0)
    assert status.markers_only and 'raw (normalized=false)' in status.reason
    engine.add_taxels(TaxelFrame(100 * MS, ('left', 'right'), np.zeros((2, 9, 3)), True, ('l', 'r')))
    status = engine.render('front', blank(), 'rgb8', 160 * MS)
    assert status.markers_only and 'taxels stale' in status.reason and 'limit 40 ms' in status.reason
    engine.add_taxels(TaxelFrame(200 * MS, ('right',), np.full((1, 9, 3), 0.5), True, ('r',)))
    view, status = engine.frame_view('front', 640, 480, 200 * MS)
    assert status.drawn and not status.markers_only and "pads ['left'] missing" in status.reason
    assert view.has_reading.tolist() == [False, True]
    np.testing.assert_allclose(view.readings[1], 0.5)
    engine.add_taxels(TaxelFrame(300 * MS, ('left', 'right'), np.zeros((2, 4, 3)), True, ('l', 'r')))
    status = engine.render('front', blank(), 'rgb8', 300 * MS)
    assert status.markers_only and 'has 4 taxels per pad, the rig layout has 9' in status.reason


def test_camera_info_replaces_the_rig_intrinsics(bench_rig) -> None:
    engine = engine_for(bench_rig, reading=np.zeros((2, 9, 3)))
    before, _ = engine.frame_view('front', 640, 480, 0)
    k = np.array([[1000.0, 0, 320], [0, 1000.0, 240], [0, 0, 1]])
    engine.set_intrinsics('front', CameraIntrinsics(640, 480, k, np.zeros(5), 'plumb_bob'))
    after, _ = engine.frame_view('front', 640, 480, 0)
    # offsets from the principal point scale with the focal lengths (rig: fx 500, fy 520)
    np.testing.assert_allclose(after.taxel_uv - [320, 240], (before.taxel_uv - [320, 240]) * [2.0, 1000 / 520], atol=1e-9)


def test_fk_once_per_joint_state_and_frame(bench_rig) -> None:
    engine = engine_for(bench_rig)
    first = engine.placements(0)
    assert engine.placements(0) is first  # a second camera (or variant) at this stamp reuses it
    engine.joints.update(['lift'], [0.5], 1)
    assert engine.placements(0) is not first


def test_runtime_settings_change_the_geometry(bench_rig) -> None:
    reading = np.zeros((2, 9, 3))
    reading[:, :, 1] = 1.0
    engine = engine_for(bench_rig, reading=reading)
    a, _ = engine.frame_view('front', 640, 480, 0)
    arrow = (a.tip_uv - a.taxel_uv).copy()
    engine.settings = dataclasses.replace(engine.settings, lambda_=0.04, sigma=2.0)
    b, _ = engine.frame_view('front', 640, 480, 0)
    np.testing.assert_allclose(b.taxel_uv[0, 4], a.taxel_uv[0, 4], atol=1e-9)  # the centre taxel stays
    assert np.linalg.norm(b.taxel_uv[0, 0] - b.taxel_uv[0, 4]) > 1.9 * np.linalg.norm(a.taxel_uv[0, 0] - a.taxel_uv[0, 4])
    assert np.linalg.norm(b.tip_uv[0, 4] - b.taxel_uv[0, 4]) > 1.9 * np.linalg.norm(arrow[0, 4])
    img = blank()
    assert not engine.render('front', img, 'rgb8', 0, 'none').drawn and (img == 50).all()


def test_chip_axes_are_mapped_to_pad_axes(write_rig) -> None:
    sensor = '''sensor:
  layout: {rows: 3, cols: 3, pitch: 0.01}
  pads:
    - {name: left, link: finger, rpy: [0, -1.5707963267948966, 0], color: [0, 200, 255], axes: [-y, x, z]}
    - {name: right, link: thumb, rpy: [0, -1.5707963267948966, 0], color: [255, 0, 160]}
'''
    chip = np.zeros((2, 9, 3))
    chip[:, :, 0] = 0.5  # chip x
    engine = engine_for(write_rig(sensor=sensor), reading=chip)
    view, _ = engine.frame_view('front', 640, 480, 0)
    np.testing.assert_allclose(view.readings[0, 0], [0.0, 0.5, 0.0])  # axes [-y, x, z]: pad y = chip x
    np.testing.assert_allclose(view.readings[1, 0], [0.5, 0.0, 0.0])
