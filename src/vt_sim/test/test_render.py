"""Offscreen rendering: right shapes, the gripper in view, and pixels where the rig's pinhole puts them."""

from __future__ import annotations

import itertools

import mujoco
import numpy as np
import pytest

from vt_overlay.geometry import transform_points
from vt_sim.model import SimRig
from vt_sim.render import CameraRenderer


@pytest.fixture
def cameras(sim: SimRig):
    with CameraRenderer(sim) as renderer:
        yield renderer


def _segmentation(sim: SimRig, camera: str) -> np.ndarray:
    intr = sim.rig.camera(camera).intrinsics
    renderer = mujoco.Renderer(sim.model, intr.height, intr.width)
    try:
        renderer.enable_segmentation_rendering()
        renderer.update_scene(sim.data, camera=camera)
        return renderer.render()[..., 0]  # geom id per pixel (-1: background)
    finally:
        renderer.close()


def _gripper_geoms(sim: SimRig) -> set[int]:
    names = [sim.model.geom(i).name for i in range(sim.model.ngeom)]
    return {i for i, n in enumerate(names) if any(k in n for k in ('pad', 'fingertip', 'knuckle', 'finger'))}


def test_images_have_the_rig_sizes_and_content(sim: SimRig, cameras: CameraRenderer) -> None:
    assert cameras.names == ['external', 'wrist']
    for name in cameras.names:
        intr = sim.rig.camera(name).intrinsics
        image = cameras.render(name)
        assert image.shape == (intr.height, intr.width, 3) and image.dtype == np.uint8
        assert image.std() > 10  # not a blank frame
    # The buffer is reused unless a copy is asked for.
    a = cameras.render('wrist', copy=False)
    b = cameras.render('wrist', copy=False)
    assert a is b


@pytest.mark.parametrize('camera', ['external', 'wrist'])
def test_the_gripper_is_in_view(sim: SimRig, camera: str) -> None:
    labels = _segmentation(sim, camera)
    gripper = np.isin(labels, list(_gripper_geoms(sim)))
    assert gripper.sum() > 200, f'{camera}: only {gripper.sum()} gripper pixels'


@pytest.mark.parametrize('camera', ['external', 'wrist'])
def test_rendered_silhouette_matches_the_rig_pinhole(sim: SimRig, camera: str) -> None:
    """A box placed in front of the camera covers exactly the bbox of its projected corners."""
    config = sim.rig.camera(camera)
    base_m_cam = sim.body_pose(config.parent) @ config.parent_M_cam
    box = np.eye(4)
    angle = 0.4
    box[:3, :3] = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]])
    box[:3, 3] = [0.03, -0.02, 0.35]  # in the optical frame: a little right of and above the centre
    sim.set_object_pose(base_m_cam @ box)
    labels = _segmentation(sim, camera)
    rows, cols = np.nonzero(labels == sim.object_geom)
    half = np.asarray(sim.config.object.half_size)
    corners = np.array([np.multiply(s, half) for s in itertools.product((-1, 1), repeat=3)])
    in_cam = transform_points(box, corners)
    k = config.intrinsics.K
    u = k[0, 0] * in_cam[:, 0] / in_cam[:, 2] + k[0, 2]
    v = k[1, 1] * in_cam[:, 1] / in_cam[:, 2] + k[1, 2]
    # Pixel centres are integers (OpenCV); a pixel is covered when its centre is inside the silhouette.
    np.testing.assert_allclose([cols.min(), cols.max()], [np.ceil(u.min()), np.floor(u.max())], atol=1.0)
    np.testing.assert_allclose([rows.min(), rows.max()], [np.ceil(v.min()), np.floor(v.max())], atol=1.0)
    # Sub-pixel check of the principal point: the silhouette's centre of the bbox vs the projection's.
    assert abs((cols.min() + cols.max()) / 2 - (u.min() + u.max()) / 2) < 0.75
    assert abs((rows.min() + rows.max()) / 2 - (v.min() + v.max()) / 2) < 0.75


def test_the_grasp_is_large_enough_in_the_external_view_to_read_the_overlay(rig_file) -> None:
    """Closed on the box (and lifted), the pads are far apart on screen and the gripper fills a good share."""
    from vt_sim.scene import build_scene
    from vt_sim.scripted import DEFAULT_SEGMENTS, run_grasp_and_lift

    sim, _ = build_scene(rig_file)
    config = sim.rig.camera('external')
    k = config.intrinsics.K
    run_grasp_and_lift(sim, DEFAULT_SEGMENTS[:3])  # approach, descend, close: the box between the pads
    cam_m_base = np.linalg.inv(sim.body_pose(config.parent) @ config.parent_M_cam)
    pixels = []
    for pad in ('left', 'right'):
        x, y, z = transform_points(cam_m_base, sim.pad_pose(pad)[:3, 3][None])[0]
        pixels.append((k[0, 0] * x / z + k[0, 2], k[1, 1] * y / z + k[1, 2]))
    (u0, v0), (u1, v1) = pixels
    assert np.hypot(u1 - u0, v1 - v0) > 45, pixels  # a 40 mm box: the pads' arrows have room to show
    margin = 0.05 * config.intrinsics.width
    assert all(margin < u < config.intrinsics.width - margin and margin < v < config.intrinsics.height - margin
               for u, v in pixels), pixels
    gripper = np.isin(_segmentation(sim, 'external'), list(_gripper_geoms(sim)))
    assert gripper.mean() > 0.015, f'the fingers cover only {gripper.mean():.1%} of the image'


def test_a_gl_backend_that_cannot_load_is_a_one_line_error_naming_the_packages(tmp_path) -> None:
    """MUJOCO_GL=osmesa, in a fresh process: renders where libosmesa6 is installed, else says what to install."""
    import os
    import subprocess
    import sys

    env = {**os.environ, 'MUJOCO_GL': 'osmesa', 'PYOPENGL_PLATFORM': 'osmesa'}
    out = tmp_path / 'snap'
    code = f'import sys; from vt_sim.cli import main; sys.exit(main(["snapshot", "-o", {str(out)!r}]))'
    done = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True, timeout=120)
    if done.returncode == 0:  # this machine has OSMesa: the images are there
        assert {p.suffix for p in out.iterdir()} == {'.png'}
    else:
        assert done.returncode == 1, done.stderr
        assert 'Traceback' not in done.stderr
        assert "cannot render camera 'external' offscreen with MUJOCO_GL=osmesa" in done.stderr
        assert 'libosmesa6' in done.stderr and 'libegl1' in done.stderr
