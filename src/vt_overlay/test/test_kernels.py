"""The compiled per-frame kernels against OpenCV and plain numpy, and no compile after warm-up."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np
import pytest
from overlay_testkit import RIG, SAMPLE

from vt_msgs_py.convert import TaxelFrame
from vt_overlay import kernels
from vt_overlay.camera_model import MAX_PIXEL, MIN_DEPTH_M
from vt_overlay.geometry import pose_matrix
from vt_overlay.kinematics import RobotModel
from vt_overlay.overlay_engine import OverlayEngine
from vt_overlay.replay import ReplayJob, replay_job
from vt_overlay.rig import load_rig

K = np.array([[615.0, 0.0, 321.5], [0.0, 614.0, 239.0], [0.0, 0.0, 1.0]])


def _case(rng: np.random.Generator, pads: int = 2, taxels: int = 9):
    template = rng.uniform(-0.02, 0.02, (pads, 2 * taxels + 2, 3))
    offsets = np.zeros((2 * taxels + 2, taxels))
    offsets[1 : 2 * taxels : 2] = 0.01 * np.eye(taxels)
    offsets[2 * taxels + 1] = 0.01 / taxels
    readings = rng.uniform(-1, 1, (pads, taxels, 3))
    poses = np.stack([pose_matrix(rng.uniform(-0.1, 0.1, 3) + [0, 0, 0.5], rng.uniform(-0.5, 0.5, 3)) for _ in range(pads)])
    return template, offsets, readings, poses


def test_project_points_is_the_pinhole_projection_of_the_moved_points() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        template, offsets, readings, poses = _case(rng)
        uv, ok, all_ok = kernels.project_points(template, offsets, readings, np.matmul(K, poses[:, :3]), MIN_DEPTH_M, MAX_PIXEL)
        assert all_ok and ok.all()
        points = template + np.matmul(offsets, readings)
        for p in range(len(poses)):
            rvec, _ = cv2.Rodrigues(poses[p, :3, :3])
            want, _ = cv2.projectPoints(points[p], rvec, poses[p, :3, 3], K, np.zeros(5))
            np.testing.assert_allclose(uv[p], want.reshape(-1, 2), atol=1e-9)
        # no readings: the points at zero reading
        uv0, _, _ = kernels.project_points(template, offsets, np.zeros((0, 0, 3)), np.matmul(K, poses[:, :3]),
                                           MIN_DEPTH_M, MAX_PIXEL)
        same, _, _ = kernels.project_points(template, offsets, np.zeros_like(readings), np.matmul(K, poses[:, :3]),
                                            MIN_DEPTH_M, MAX_PIXEL)
        np.testing.assert_array_equal(uv0, same)


def test_points_behind_or_on_the_camera_plane_are_culled_and_stay_bounded() -> None:
    template = np.array([[[0.0, 0.0, 0.5], [0.0, 0.0, -0.2], [0.1, 0.0, 1e-4], [0.1, 0.0, MIN_DEPTH_M]]])
    km = np.matmul(K, np.eye(4)[:3])[None]
    uv, ok, all_ok = kernels.project_points(template, np.zeros((4, 1)), np.zeros((0, 0, 3)), km, MIN_DEPTH_M, MAX_PIXEL)
    assert not all_ok and ok.tolist() == [[True, False, False, False]]
    assert np.isfinite(uv).all() and (np.abs(uv) <= MAX_PIXEL).all()
    # in front but almost on the plane: clamped, not overflowing the fixed-point int32
    near = np.array([[[0.1, 0.0, 2e-3]]])
    uv, ok, _ = kernels.project_points(near, np.zeros((1, 1)), np.zeros((0, 0, 3)), km, MIN_DEPTH_M, MAX_PIXEL)
    assert ok.all() and uv[0, 0, 0] == 321.5 + 615.0 * 50


def test_min_pair_distance_is_the_smallest_pair_distance_of_each_pad() -> None:
    rng = np.random.default_rng(4)
    points = rng.uniform(0, 640, (3, 20, 2))
    first, second = np.triu_indices(20, 1)
    got = kernels.min_pair_distance(points, first.astype(np.int64), second.astype(np.int64))
    want = np.linalg.norm(points[:, first] - points[:, second], axis=-1).min(axis=1)
    np.testing.assert_allclose(got, want, rtol=1e-12)


def _signatures() -> dict[str, int]:
    return {f.__name__: len(f.signatures) for f in (kernels.project_points, kernels.min_pair_distance, kernels.glyph_vertices)}


def test_nothing_compiles_after_warm_up_in_the_node_and_replay_paths(tmp_path: Path) -> None:
    """A kernel meeting a new argument type compiles there, mid-stream (a second or two on a robot's
    first frame): every array the engine and replay pass must be of a type warm_up compiled."""
    kernels.warm_up()
    before = _signatures()
    rig = load_rig(RIG)
    engine = OverlayEngine(rig, RobotModel.from_file(rig.robot.urdf))
    q = dict(zip([f'joint{i}' for i in range(1, 8)], [0.0, -0.3, 0.0, 0.6, 0.0, 0.9, 0.0], strict=True))
    engine.joints.update(list(q), list(q.values()), 0)
    engine.joints.update(['drive_joint'], [0.3], 0)
    readonly = np.full((2, 9, 3), 0.2)
    readonly.setflags(write=False)
    for k, readings in enumerate((np.full((2, 9, 3), 0.2), readonly)):
        engine.add_taxels(TaxelFrame(k, ('left', 'right'), readings, True, ('l', 'r')))
        for variant in ('multi_arrows', 'avg_arrow', 'position_only', 'binbars'):
            image = np.zeros((480, 640, 3), np.uint8)
            assert engine.render('external', image, 'rgb8', k, variant).drawn and image.any()
    replay_job(ReplayJob(SAMPLE, {'multi_arrows': tmp_path / 'out'}, RIG))
    assert _signatures() == before


def _run_as_another_user(code: str, env: dict[str, str], cwd: Path) -> subprocess.CompletedProcess:
    """``python -c code`` as a user without write access to what root owns (root bypasses file modes:
    as root, run it as nobody)."""
    prefix = ['setpriv', '--reuid=65534', '--regid=65534', '--clear-groups'] if os.geteuid() == 0 else []
    base = {'PATH': os.environ.get('PATH', '/usr/bin:/bin'), 'HOME': '/nonexistent'}
    return subprocess.run([*prefix, sys.executable, '-c', code], env={**base, **env}, cwd=cwd,
                          capture_output=True, text=True, timeout=120)


_SMOKE = ('import numpy as np, kernels; kernels.warm_up(); '
          'print(kernels.min_pair_distance(np.array([[[0.0, 0.0], [3.0, 4.0]]]), np.zeros(1, np.int64), '
          'np.ones(1, np.int64))[0])')


@pytest.fixture
def shared_tmp():
    """A scratch folder another user can reach (pytest's tmp_path is under a 0700 folder of ours)."""
    folder = Path(tempfile.mkdtemp(prefix='vt-kernels-'))
    folder.chmod(0o755)
    yield folder
    for path in folder.rglob('*'):
        if path.is_dir():
            path.chmod(0o777)
    shutil.rmtree(folder)


def _readonly_module(tmp_path: Path) -> Path:
    """kernels.py alone in a folder nobody may write to (an installed package owned by root)."""
    folder = tmp_path / 'site'
    folder.mkdir()
    shutil.copy(Path(kernels.__file__), folder / 'kernels.py')
    (folder / 'kernels.py').chmod(0o444)
    folder.chmod(0o555)
    tmp_path.chmod(0o755)
    return folder


def test_a_read_only_install_without_a_home_caches_in_a_per_user_temporary_folder(shared_tmp: Path) -> None:
    """A container run read-only or as a user without a home: numba has no cache location of its own and
    would refuse to decorate (a crash at import); the kernels cache under TMPDIR instead."""
    site = _readonly_module(shared_tmp)
    scratch = shared_tmp / 'tmp'
    scratch.mkdir(mode=0o777)
    scratch.chmod(0o777)
    done = _run_as_another_user(_SMOKE, {'PYTHONPATH': str(site), 'TMPDIR': str(scratch)}, shared_tmp)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == '5.0' and 'caching in' in done.stderr and 'NUMBA_CACHE_DIR' in done.stderr
    (cache,) = scratch.glob('vt_overlay_numba_*')
    assert any(cache.rglob('*.nbi'))  # the next start loads instead of compiling
    again = _run_as_another_user(_SMOKE, {'PYTHONPATH': str(site), 'TMPDIR': str(scratch)}, shared_tmp)
    assert again.returncode == 0 and again.stdout.strip() == '5.0', again.stderr


def test_a_cache_this_user_may_not_read_compiles_in_memory(shared_tmp: Path) -> None:
    """Another user's cache files (written with umask 077) in a shared cache folder: numba tolerates
    only missing files; the kernels compile in memory instead of failing every engine."""
    site = _readonly_module(shared_tmp)
    cache = shared_tmp / 'cache'
    cache.mkdir()
    filled = subprocess.run([sys.executable, '-c', 'import kernels; kernels.warm_up()'], capture_output=True,
                            text=True, timeout=120, env={**os.environ, 'PYTHONPATH': str(site),
                                                         'NUMBA_CACHE_DIR': str(cache)})
    assert filled.returncode == 0, filled.stderr
    for path in cache.rglob('*'):
        path.chmod(0o777 if path.is_dir() else 0o000)
    cache.chmod(0o777)
    done = _run_as_another_user(_SMOKE, {'PYTHONPATH': str(site), 'NUMBA_CACHE_DIR': str(cache)}, shared_tmp)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == '5.0' and 'numba cache not readable' in done.stderr
