"""The v2.1 writer read back with pyarrow, and the validator catching each broken rule."""

import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from vt_dataset.errors import DatasetError, LayoutError
from vt_dataset.lerobot.layout import DatasetLayout, VectorFeature, VideoFeature
from vt_dataset.lerobot.stats import (
    ImageStats,
    aggregate_stats,
    auto_downsample_height_width,
    estimate_num_samples,
    sample_indices,
)
from vt_dataset.lerobot.validate import check, validate
from vt_dataset.lerobot.video import probe
from vt_dataset.lerobot.writer import EpisodeWriter, prepare_root, write_meta

LAYOUT = DatasetLayout(10, (VideoFeature('image', 32, 48),),
                       (VectorFeature('state', ('a', 'b', 'c')), VectorFeature('actions', ('d', 'e'))))


def write_dataset(root: Path, lengths=(5, 3), tasks=('t0', 't1')) -> Path:
    prepare_root(root, overwrite=True)
    results, start = [], 0
    for e, n in enumerate(lengths):
        writer = EpisodeWriter(root, LAYOUT, e, start, e % len(tasks), tasks[e % len(tasks)], n)
        for k in range(n):
            img = np.full((32, 48, 3), 10 * k, np.uint8)
            writer.add({'image': img}, {'state': [k, 2 * k, e], 'actions': [0.5, -k]})
        results.append(writer.close())
        start += n
    write_meta(root, LAYOUT, results, list(tasks))
    return root


def test_layout_read_back(tmp_path: Path):
    root = write_dataset(tmp_path / 'ds')
    assert validate(root) == []
    info = json.loads((root / 'meta/info.json').read_text())
    assert info['codebase_version'] == 'v2.1' and info['fps'] == 10
    assert (info['total_episodes'], info['total_frames'], info['total_tasks'], info['total_videos']) == (2, 8, 2, 2)
    assert info['data_path'] == 'data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet'
    assert info['features']['image']['info']['video.codec'] == 'h264'
    assert info['features']['image']['info']['video.pix_fmt'] == 'yuv420p'
    assert info['features']['state'] == {'dtype': 'float32', 'shape': [3], 'names': ['a', 'b', 'c']}
    table = pq.read_table(root / 'data/chunk-000/episode_000001.parquet')
    assert table.column_names == ['state', 'actions', 'timestamp', 'frame_index', 'episode_index', 'index', 'task_index']
    state_type = table.schema.field('state').type
    assert pa.types.is_fixed_size_list(state_type) and state_type.list_size == 3
    assert state_type.value_type == pa.float32()
    assert json.loads(table.schema.metadata[b'huggingface'])['info']['features']['actions']['length'] == 2
    assert table.column('index').to_pylist() == [5, 6, 7]
    assert table.column('timestamp').to_pylist() == pytest.approx([0.0, 0.1, 0.2])
    assert table.column('task_index').to_pylist() == [1, 1, 1]
    assert np.asarray(table.column('state').to_pylist())[:, 1].tolist() == [0, 2, 4]
    episodes = [json.loads(line) for line in (root / 'meta/episodes.jsonl').read_text().splitlines()]
    assert episodes == [{'episode_index': 0, 'tasks': ['t0'], 'length': 5}, {'episode_index': 1, 'tasks': ['t1'], 'length': 3}]
    stats = [json.loads(line) for line in (root / 'meta/episodes_stats.jsonl').read_text().splitlines()]
    s0 = stats[0]['stats']
    assert s0['state']['mean'] == pytest.approx([2.0, 4.0, 0.0]) and s0['state']['count'] == [5]
    assert s0['state']['std'] == pytest.approx([np.std([0, 1, 2, 3, 4]), np.std([0, 2, 4, 6, 8]), 0.0])
    assert s0['frame_index']['max'] == [4] and s0['index']['min'] == [0]
    assert np.asarray(s0['image']['max']).shape == (3, 1, 1)
    assert np.asarray(s0['image']['max']).ravel() == pytest.approx([40 / 255] * 3)
    assert s0['image']['count'] == [5]
    video = probe(root / 'videos/chunk-000/image/episode_000000.mp4')
    assert len(video.pts_s) == 5 and video.pts_s == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])
    agg = aggregate_stats([{k: {n: np.asarray(v) for n, v in ft.items()} for k, ft in s['stats'].items()} for s in stats])
    assert agg['actions']['count'].tolist() == [8]
    assert agg['state']['mean'] == pytest.approx(np.mean([[k, 2 * k, e] for e, n in enumerate((5, 3))
                                                          for k in range(n)], axis=0))


@pytest.mark.parametrize('shape', [(224, 224, 3), (480, 640, 3), (600, 320, 3)])
def test_image_stats_equal_lerobots_float_definition(shape):
    """compute_episode_stats: sampled frames, CHW stride-downsampled above 300 px, / 255, per channel."""
    rng = np.random.default_rng(len(shape) + shape[0])
    frames = rng.integers(0, 256, (7, *shape), dtype=np.uint8)
    frames[3, :, :, 1] = 17                     # a flat channel somewhere
    stats = ImageStats(len(frames))
    for k, frame in enumerate(frames):
        stats.add(k, frame)
    chw = np.stack([auto_downsample_height_width(np.transpose(f, (2, 0, 1))) for f in frames]).astype(np.float64) / 255
    got = stats.result()
    assert got['count'].tolist() == [7]
    for name, fn in (('min', np.min), ('max', np.max), ('mean', np.mean), ('std', np.std)):
        want = fn(chw, axis=(0, 2, 3)).reshape(3, 1, 1)
        np.testing.assert_allclose(got[name], want, rtol=1e-9, atol=1e-12, err_msg=name)


def test_image_sampling_follows_lerobot():
    assert estimate_num_samples(50) == 50 and estimate_num_samples(1000) == 177
    assert sample_indices(3) == [0, 1, 2]
    assert len(sample_indices(5000)) == 594


@pytest.mark.parametrize('breakage, message', [
    (lambda r: (r / 'meta/episodes_stats.jsonl').unlink(), 'episodes_stats.jsonl: missing'),
    (lambda r: _edit_info(r, codebase_version='v2.0'), "codebase_version 'v2.0'"),
    (lambda r: _edit_info(r, total_frames=9), 'lengths do not sum to total_frames'),
    (lambda r: shutil.copy(r / 'data/chunk-000/episode_000000.parquet', r / 'data/chunk-000/extra.parquet'),
     'parquet files that are no episode'),
    (lambda r: (r / 'videos/chunk-000/image/episode_000001.mp4').unlink(), 'episode_000001.mp4: missing'),
    (lambda r: _rewrite_parquet(r, 'timestamp', np.array([0, 0.1, 0.25, 0.3, 0.4], np.float32)), 'timestamp differs'),
    (lambda r: _rewrite_parquet(r, 'index', np.array([1, 2, 3, 4, 5])), 'index is not 0..4'),
    (lambda r: _edit_stats(r), 'count has shape'),
])
def test_validator_catches(tmp_path: Path, breakage, message):
    root = write_dataset(tmp_path / 'ds')
    breakage(root)
    problems = validate(root)
    assert any(message in p for p in problems), problems
    with pytest.raises(LayoutError, match='not a valid LeRobot'):
        check(root)


def _edit_info(root: Path, **changes):
    info = json.loads((root / 'meta/info.json').read_text())
    info.update(changes)
    (root / 'meta/info.json').write_text(json.dumps(info))


def _rewrite_parquet(root: Path, column: str, values: np.ndarray):
    path = root / 'data/chunk-000/episode_000000.parquet'
    table = pq.read_table(path)
    i = table.column_names.index(column)
    pq.write_table(table.set_column(i, table.schema.field(column), pa.array(values, type=table.schema.field(column).type)), path)


def _edit_stats(root: Path):
    path = root / 'meta/episodes_stats.jsonl'
    rows = [json.loads(line) for line in path.read_text().splitlines()]
    rows[0]['stats']['state']['count'] = [5, 5]
    path.write_text('\n'.join(json.dumps(r) for r in rows) + '\n')


def test_writer_refuses_wrong_frames(tmp_path: Path):
    prepare_root(tmp_path / 'ds')
    writer = EpisodeWriter(tmp_path / 'ds', LAYOUT, 0, 0, 0, 't', 1)
    with pytest.raises(DatasetError, match='is not 3 finite numbers'):
        writer.add({'image': np.zeros((32, 48, 3), np.uint8)}, {'state': [0, np.nan, 0], 'actions': [0, 0]})
    writer.abort()
    assert not (tmp_path / 'ds/videos/chunk-000/image/episode_000000.mp4').exists()
    with pytest.raises(DatasetError, match='not empty'):
        (tmp_path / 'ds/x').write_text('')
        prepare_root(tmp_path / 'ds')
