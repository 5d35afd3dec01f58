"""Projection golden tests: a camera at a known pose, taxels at known points, hand-computed pixels."""

from __future__ import annotations

import textwrap

import cv2
import numpy as np
import pytest
from overlay_testkit import CX, CY, FX, FY, engine_for, expected_points, project

from vt_msgs_py.errors import ConfigError
from vt_overlay.camera_model import CameraModel
from vt_overlay.canvas import ONE
from vt_overlay.renderers import RENDERERS


def test_arrow_ends_match_the_analytic_pinhole(bench_rig) -> None:
    rng = np.random.default_rng(0)
    reading = rng.uniform(-1, 1, (2, 9, 3))
    engine = engine_for(bench_rig, lift=0.3, reading=reading)
    view, status = engine.frame_view('front', 640, 480, 0)
    assert status.drawn and not status.markers_only
    tails, tips = expected_points(0.3, reading)
    want_tail = np.array([[project(p) for p in pad] for pad in tails])
    want_tip = np.array([[project(p) for p in pad] for pad in tips])
    assert np.abs(view.taxel_uv - want_tail).max() < 1e-6
    assert np.abs(view.tip_uv - want_tip).max() < 1e-6
    # and what is handed to OpenCV (1/16 px fixed point) is within 0.5 px of it
    canvas_img = np.zeros((480, 640, 3), np.uint8)
    engine.render('front', canvas_img, 'rgb8', 0)
    layer = RENDERERS['multi_arrows'](engine.cameras['front'].canvas, view, engine._render_settings)[0]
    drawn = [op[1] for _, ops in layer.groups for op in ops if op[0] == 'lines']
    assert len(drawn) == 2
    for pad, pts in enumerate(drawn):
        np.testing.assert_allclose(pts[:, 0] / ONE, want_tail[pad], atol=0.5)
        np.testing.assert_allclose(pts[:, 1] / ONE, want_tip[pad], atol=0.5)
    # the drawn tip pixels carry the pad colour
    for pad, colour in enumerate([(0, 200, 255), (255, 0, 160)]):
        for u, v in want_tip[pad]:
            patch = canvas_img[int(v) - 1 : int(v) + 2, int(u) - 1 : int(u) + 2].reshape(-1, 3).astype(int)
            assert (np.abs(patch - colour).sum(axis=1) < 200).any(), (pad, u, v)


def test_avg_arrow_uses_the_pad_mean_at_the_centre(bench_rig) -> None:
    reading = np.zeros((2, 9, 3))
    reading[0, :, 1] = np.linspace(0, 1, 9)  # pad y = base y
    engine = engine_for(bench_rig, reading=reading)
    view, _ = engine.frame_view('front', 640, 480, 0)
    np.testing.assert_allclose(view.centre_uv[0], project(np.array([0.5, 0, 0])), atol=1e-9)
    np.testing.assert_allclose(view.centre_tip_uv[0], project(np.array([0.5, 0.02 * 0.5, 0])), atol=1e-9)


DISTORTED = textwrap.dedent(f'''\
    cameras:
      - name: front
        image_topic: /cam/front/image_raw
        intrinsics: {{width: 640, height: 480, K: [{FX}, 0, {CX}, 0, {FY}, {CY}, 0, 0, 1],
                     D: [-0.28, 0.09, 0.001, -0.0015, -0.012], distortion_model: plumb_bob}}
        parent: base
        xyz: [0, 0, 0]
        rpy: [-1.5707963267948966, 0, -1.5707963267948966]
    ''')


def test_distortion_matches_cv2_project_points(write_rig) -> None:
    reading = np.random.default_rng(1).uniform(-1, 1, (2, 9, 3))
    engine = engine_for(write_rig(cameras=DISTORTED), lift=-0.2, reading=reading)
    view, _ = engine.frame_view('front', 640, 480, 0)
    tails, tips = expected_points(-0.2, reading)
    to_cam = np.array([[0, -1, 0], [0, 0, -1], [1, 0, 0]], dtype=float)  # base -> optical
    k = np.array([[FX, 0, CX], [0, FY, CY], [0, 0, 1]])
    d = np.array([-0.28, 0.09, 0.001, -0.0015, -0.012])
    for got, pts in ((view.taxel_uv, tails), (view.tip_uv, tips)):
        ref, _ = cv2.projectPoints((pts.reshape(-1, 3) @ to_cam.T).reshape(-1, 1, 3), np.zeros(3), np.zeros(3), k, d)
        assert np.abs(got.reshape(-1, 2) - ref.reshape(-1, 2)).max() < 0.5
        assert np.abs(got.reshape(-1, 2) - ref.reshape(-1, 2)).max() < 1e-6
        pinhole = np.array([project(p) for p in pts.reshape(-1, 3)])
        assert np.abs(got.reshape(-1, 2) - pinhole).max() > 0.5  # the distortion did something


@pytest.mark.parametrize(('model', 'coeffs'), [
    ('plumb_bob', [-0.3, 0.1, 0.001, -0.002, 0.02]),
    ('rational_polynomial', [0.2, -0.1, 0.001, 0.002, 0.01, 0.3, -0.05, 0.02]),
    ('equidistant', [0.1, -0.02, 0.003, -0.001]),
    ('none', []),
])
def test_vectorised_projection_equals_opencv(model: str, coeffs: list[float]) -> None:
    cam = CameraModel.create(640, 480, [[600, 0, 320], [0, 610, 240], [0, 0, 1]], coeffs, model)
    rng = np.random.default_rng(0)
    pts = np.c_[rng.uniform(-0.4, 0.4, (200, 2)), rng.uniform(0.5, 2.0, 200)]
    uv, ok = cam.project(pts)
    assert ok.all()
    assert np.abs(uv - cam.project_cv2(pts)).max() < 1e-9


def test_resolution_scaling_follows_resize() -> None:
    cam = CameraModel.create(640, 480, [[600, 0, 320.5], [0, 610, 240.25], [0, 0, 1]])
    small = cam.for_resolution(320, 240)
    assert small.K[0, 0] == 300 and small.K[1, 1] == 305
    pts = np.array([[0.1, -0.05, 1.0], [0.0, 0.0, 2.0]])
    full, _ = cam.project(pts)
    half, _ = small.project(pts)
    np.testing.assert_allclose(half, (full + 0.5) * 0.5 - 0.5, atol=1e-12)  # cv2.resize pixel centres
    # a single lit pixel resized with INTER_AREA lands where the scaled model says
    img = np.zeros((480, 640), np.float32)
    img[240:242, 300:302] = 1.0
    out = cv2.resize(img, (320, 240), interpolation=cv2.INTER_AREA)
    v, u = np.unravel_index(np.argmax(out), out.shape)
    assert (u, v) == (150, 120)
    assert cam.for_resolution(640, 480) is cam


def test_points_behind_the_camera_are_culled(write_rig) -> None:
    back = DISTORTED.replace('D: [-0.28, 0.09, 0.001, -0.0015, -0.012], distortion_model: plumb_bob', 'D: []')
    back = back.replace('rpy: [-1.5707963267948966, 0, -1.5707963267948966]', 'rpy: [-1.5707963267948966, 0, 1.5707963267948966]')
    engine = engine_for(write_rig(cameras=back), reading=np.ones((2, 9, 3)) * 0.5)
    img = np.full((480, 640, 3), 7, np.uint8)
    view, _ = engine.frame_view('front', 640, 480, 0)
    assert not view.taxel_ok.any() and not view.tip_ok.any()
    engine.render('front', img, 'rgb8', 0)
    assert (img == 7).all()
    cam = CameraModel.create(640, 480, np.diag([500.0, 500.0, 1.0]), [-0.3, 0.1, 0, 0, 0])
    uv, ok = cam.project(np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 1e-4], [50.0, 0.0, 1.0], [0.1, 0.1, 1.0]]))
    assert ok.tolist() == [False, False, False, True]  # behind, on the plane, far outside the calibrated view
    assert np.isfinite(uv).all()


def test_bad_intrinsics_are_config_errors() -> None:
    with pytest.raises(ConfigError, match='distortion_model'):
        CameraModel.create(640, 480, np.eye(3), [0.1], 'kannala')
    with pytest.raises(ConfigError, match='fx, fy'):
        CameraModel.create(640, 480, np.zeros((3, 3)))
