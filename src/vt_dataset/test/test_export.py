"""Export of scripted recordings, read back: the LeRobot layout rules, and actions known by construction."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from vt_dataset.export import ExportOptions, export
from vt_dataset.lerobot.validate import validate
from vt_dataset.lerobot.video import probe


def read_frames(path: Path) -> np.ndarray:
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    w, h = meta['size']
    return np.stack([np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in reader])


@pytest.fixture(scope='module')
def exported(demos: dict[str, Path], options: ExportOptions, tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp('export')
    bags = [demos[k] for k in ('good_cube', 'still', 'good_tube', 'short')]
    summary = export(bags, options, out, jobs=2, progress=False)
    return out, summary


def test_every_variant_is_a_valid_v21_dataset(exported):
    out, summary = exported
    assert sorted(summary.roots) == ['avg_arrow', 'none']
    assert summary.failed == []
    assert [Path(s).name for s, _ in summary.episodes] == ['episode_0000', 'episode_0001']
    assert {Path(s).name for s, _ in summary.rejected} == {'episode_0002', 'episode_0004'}
    for variant in ('none', 'avg_arrow'):
        root = out / variant
        assert validate(root) == [], variant
        info = json.loads((root / 'meta/info.json').read_text())
        assert (info['total_episodes'], info['total_frames'], info['total_tasks']) == (2, 60, 2)
        assert set(info['features']) == {'image', 'wrist_image', 'state', 'actions', 'timestamp', 'frame_index',
                                         'episode_index', 'index', 'task_index'}
        assert info['features']['image']['shape'] == [224, 224, 3]
        assert info['features']['state']['names'] == ['ee_x', 'ee_y', 'ee_z', 'ee_rx', 'ee_ry', 'ee_rz', 'grasp_2', 'grasp_3']
        tasks = [json.loads(line) for line in (root / 'meta/tasks.jsonl').read_text().splitlines()]
        assert tasks == [{'task_index': 0, 'task': 'pick up the cube'}, {'task_index': 1, 'task': 'transfer the tube'}]


def test_actions_and_state_match_the_script(exported):
    out, _ = exported
    table = pq.read_table(out / 'avg_arrow/data/chunk-000/episode_000001.parquet')
    actions = np.asarray(table.column('actions').to_pylist())
    state = np.asarray(table.column('state').to_pylist())
    assert table.num_rows == 30
    assert table.column('index').to_pylist() == list(range(30, 60))
    assert table.column('task_index').to_pylist() == [1] * 30
    # 20 mm/s and 0.1 rad/s about world z at 10 Hz: 2 mm and 0.01 rad per step (float32)
    assert actions[:, :3] == pytest.approx(np.tile([0.002, 0.0, 0.0], (30, 1)), abs=1e-7)
    assert actions[:, 3:6] == pytest.approx(np.tile([0.0, 0.0, 0.01], (30, 1)), abs=1e-6)
    # grasp of the next tick: closed (closure > 0.3) from 2.2 s, open (< 0.15) from 3.7 s; frame j is tick 10 + j
    grasp = actions[:, 6]
    closed_ticks = [k for k in range(11, 41) if 2.2 - 1e-9 <= k / 10 < 3.7 - 1e-9]
    assert np.flatnonzero(grasp > 0).tolist() == [k - 11 for k in closed_ticks]
    assert set(grasp.tolist()) == {-1.0, 1.0}
    # state: the tool position at tick 10 + j, the tilt in the rotation vector, grasp duplicated
    assert state[:, 0] == pytest.approx(0.3 + 0.002 * np.arange(30), abs=1e-6)
    assert state[0, 3:6] == pytest.approx([0.5, 0.0, 0.0], abs=1e-6)
    assert np.array_equal(state[:, 6], state[:, 7])
    # integrating the actions from the first state reproduces every later position
    assert state[0, :3] + np.cumsum(actions[:-1, :3], axis=0) == pytest.approx(state[1:, :3], abs=1e-5)


def test_videos_have_one_frame_per_step_and_overlay_only_where_asked(exported):
    out, summary = exported
    plain = out / 'none/videos/chunk-000/image/episode_000000.mp4'
    drawn = out / 'avg_arrow/videos/chunk-000/image/episode_000000.mp4'
    assert probe(plain).pts_s == pytest.approx(np.arange(30) / 10)
    a, b = read_frames(plain), read_frames(drawn)
    assert a.shape == b.shape == (30, 224, 224, 3)
    # letterbox: 160x120 -> 224x168, 28 rows of black padding top and bottom
    assert a[:, :20].max() < 20 and a[:, -20:].max() < 20
    assert np.abs(a.astype(int) - b.astype(int)).max() > 100      # markers and arrows drawn
    assert summary.report.drawn['avg_arrow'] == 2 * 2 * 30 and not summary.report.undrawn


def test_npz_format_and_refusing_to_overwrite(demos: dict[str, Path], options: ExportOptions, tmp_path: Path):
    npz_options = dataclasses.replace(options, fmt='npz', variants=('binary_1x',))
    export([demos['good_cube']], npz_options, tmp_path, jobs=1, progress=False)
    data = np.load(tmp_path / 'binary_1x/episode_000000.npz')
    assert data['image'].shape == (30, 224, 224, 3) and data['wrist_image'].dtype == np.uint8
    assert data['actions'].shape == (30, 7) and data['state'].shape == (30, 8)
    assert data['timestamp'] == pytest.approx(np.arange(30) / 10)
    assert str(data['prompt']) == 'pick up the cube'
    index = json.loads((tmp_path / 'binary_1x/episodes.jsonl').read_text())
    assert index['length'] == 30 and index['task'] == 'pick up the cube'
    from vt_dataset.errors import DatasetError

    with pytest.raises(DatasetError, match='not empty'):
        export([demos['good_cube']], npz_options, tmp_path, jobs=1, progress=False)
