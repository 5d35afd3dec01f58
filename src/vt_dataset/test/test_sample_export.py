"""The export of the committed sample recording (data/sample) with the paper's rig, read back.

``data/sample`` carries raw and normalized taxels; with ``--scale data/sample/scale.yaml`` and a
baseline the raw topic is normalized post hoc, as ``vt-overlay replay`` does. The LeRobot v2.1
dataset is read back with pyarrow (parquet) and imageio (MP4) and checked against its meta files;
the npz export (lossless) of the same options must hold, frame for frame, the bridge's
preprocessing of what ``vt-overlay replay`` writes for the chosen camera frames.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pyarrow.parquet as pq
import pytest

from vt_dataset.errors import DatasetError
from vt_dataset.export import ExportOptions, export, scan_one
from vt_dataset.lerobot.validate import validate
from vt_msgs_py.bag import open_bag
from vt_overlay.replay import ReplayJob, replay_job
from vt_overlay.rig import load_rig
from vt_policy_bridge.images import preprocess

ROOT = Path(__file__).resolve().parents[3]
SAMPLE = ROOT / 'data' / 'sample'
RIG = ROOT / 'config' / 'rig' / 'xarm7_d435.yaml'
TASK = 'pick up the red cube'
OPTIONS = ExportOptions(str(RIG), variants=('none', 'avg_arrow'), scale=str(SAMPLE / 'scale.yaml'),
                        baseline_samples=5, task=TASK)


def jsonl(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


@pytest.fixture(scope='module')
def datasets(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    out = tmp_path_factory.mktemp('sample_export')
    export([SAMPLE], OPTIONS, out / 'lerobot', jobs=2, progress=False)
    export([SAMPLE], dataclasses.replace(OPTIONS, fmt='npz'), out / 'npz', jobs=1, progress=False)
    return out / 'lerobot', out / 'npz'


def test_lerobot_layout_read_back(datasets):
    root = datasets[0] / 'avg_arrow'
    assert validate(root) == []
    info = json.loads((root / 'meta/info.json').read_text())
    episodes = jsonl(root / 'meta/episodes.jsonl')
    assert jsonl(root / 'meta/tasks.jsonl') == [{'task_index': 0, 'task': TASK}]
    assert len(episodes) == 1 and episodes[0]['tasks'] == [TASK]
    n = episodes[0]['length']
    assert 20 <= n <= 30                         # 3 s at 10 Hz, minus the leading idle steps
    assert (info['codebase_version'], info['fps'], info['total_episodes'], info['total_frames'],
            info['total_tasks'], info['total_videos']) == ('v2.1', 10, 1, n, 1, 2)
    table = pq.read_table(root / 'data/chunk-000/episode_000000.parquet')
    assert table.num_rows == n
    assert set(table.column_names) == {'state', 'actions', 'timestamp', 'frame_index', 'episode_index', 'index',
                                       'task_index'}
    assert table.schema.field('state').type.list_size == 8 and table.schema.field('actions').type.list_size == 7
    assert table.column('timestamp').to_numpy() == pytest.approx(np.arange(n) / 10, abs=1e-6)
    assert table.column('index').to_pylist() == list(range(n)) and set(table.column('task_index').to_pylist()) == {0}
    state = np.asarray(table.column('state').to_pylist())
    actions = np.asarray(table.column('actions').to_pylist())
    assert np.isfinite(state).all() and set(actions[:, 6].tolist()) == {-1.0, 1.0}   # the sample grasps once
    assert state[0, :3] + np.cumsum(actions[:-1, :3], axis=0) == pytest.approx(state[1:, :3], abs=1e-5)
    stats = jsonl(root / 'meta/episodes_stats.jsonl')[0]['stats']
    assert stats['state']['mean'] == pytest.approx(state.mean(axis=0), abs=1e-5)
    assert stats['actions']['max'] == pytest.approx(actions.max(axis=0), abs=1e-6)
    assert stats['state']['count'] == [n] and stats['image']['count'] == [n]
    assert np.asarray(stats['image']['mean']).shape == (3, 1, 1)
    for key in ('image', 'wrist_image'):
        feature = info['features'][key]
        assert feature['shape'] == [224, 224, 3]
        assert (feature['info']['video.codec'], feature['info']['video.pix_fmt']) == ('h264', 'yuv420p')
        frames = iio.imread(root / f'videos/chunk-000/{key}/episode_000000.mp4')
        assert frames.shape == (n, 224, 224, 3) and frames.dtype == np.uint8
        mean = frames.reshape(n, -1, 3).mean(axis=1) / 255.0
        assert mean.mean(axis=0) == pytest.approx(np.asarray(stats[key]['mean']).reshape(3), abs=0.02)


def test_frames_are_the_replayed_overlays_as_the_bridge_sees_them(datasets, tmp_path: Path):
    replayed = tmp_path / 'replay'
    replay_job(ReplayJob(SAMPLE, {'avg_arrow': replayed}, RIG, SAMPLE / 'scale.yaml', 5))
    scan = scan_one(OPTIONS, str(SAMPLE))
    npz = np.load(datasets[1] / 'avg_arrow/episode_000000.npz')
    plain = np.load(datasets[1] / 'none/episode_000000.npz')
    rig = load_rig(RIG)
    n = scan.acceptance.steps
    for key, cam in (('image', rig.cameras[0]), ('wrist_image', rig.cameras[1])):
        overlays = [m.decode() for m in open_bag(replayed, topics=[cam.overlay_topic])]
        inputs = [m.decode() for m in open_bag(SAMPLE, topics=[cam.image_topic])]
        chosen = scan.frames[cam.image_topic][scan.kept]
        assert npz[key].shape == (n, 224, 224, 3)
        for j, ordinal in enumerate(chosen):
            np.testing.assert_array_equal(npz[key][j], preprocess(overlays[ordinal], 224, 224), err_msg=f'{key} {j}')
            np.testing.assert_array_equal(plain[key][j], preprocess(inputs[ordinal], 224, 224))
        assert any(not np.array_equal(a, b) for a, b in zip(npz[key], plain[key], strict=True))
        # the MP4 of the same export decodes to the same frames, up to the H.264 loss
        video = iio.imread(datasets[0] / f'avg_arrow/videos/chunk-000/{key}/episode_000000.mp4').astype(int)
        assert np.abs(video - npz[key]).mean() < 3.0
    assert str(npz['prompt']) == TASK


def test_proprio_export_starts_once_the_post_hoc_baseline_is_in(tmp_path: Path):
    """With --baseline-samples the first normalized sample comes 5 raw samples (100 ms) in: the
    contact-wrench state exists only from then, so the control grid starts there instead of failing."""
    opts = dataclasses.replace(OPTIONS, schema='visible_touch_xarm_proprio', variants=('none',), fmt='npz')
    scan = scan_one(opts, str(SAMPLE))
    assert not isinstance(scan, str), scan
    first_raw = min(m.log_time_ns for m in open_bag(SAMPLE, topics=['/vt/taxels/raw']))
    assert scan.grid_ns[0] >= first_raw + 4 * 20_000_000  # after the baseline's samples (50 Hz)
    assert scan.wrench is not None and np.isfinite(scan.wrench).all()
    export([SAMPLE], opts, tmp_path / 'npz', jobs=1, progress=False)
    assert any((tmp_path / 'npz').rglob('*.npz'))


def test_a_camera_frame_that_cannot_be_read_is_named_in_the_failure(tmp_path: Path):
    """Frames truncated after their header: the first pass still reads their stamps, the drawing
    pass cannot read their pixels, and the episode's failure says so (not 'the recording changed')."""
    from vt_msgs_py.bag import BagWriter

    broken = tmp_path / 'broken'
    topic = '/camera/external/color/image_raw'
    with BagWriter(broken) as out:
        for msg in open_bag(SAMPLE):
            data = msg.data[:120] if msg.topic == topic else msg.data
            out.write_raw(msg.topic, msg.msgtype, data, msg.log_time_ns, msg.publish_time_ns)
    with pytest.raises(DatasetError, match=r'broken: rendered 0 of \d+ frames: frames that could not be read: '
                                           r'/camera/external/color/image_raw: Image CDR') as raised:
        export([broken], dataclasses.replace(OPTIONS, variants=('avg_arrow',), fmt='npz'), tmp_path / 'out',
               jobs=1, progress=False)
    assert str(raised.value).count(str(broken)) == 1  # the recording is named once


def test_a_compressed_camera_named_freely_is_exported_as_the_conventional_one(tmp_path: Path):
    """The sample's wrist stream as ``/compressed_image`` (as real bags name it), the rig pointing at it:
    the export decodes it as the CompressedImage it is in the recording, frame for frame the same."""
    from vt_msgs_py.bag import BagWriter, bag_info

    wrist = '/camera/wrist/color/image_raw/compressed'
    bag = tmp_path / 'renamed'
    info = bag_info(SAMPLE)
    with BagWriter(bag) as writer:
        for topic, t in info.topics.items():
            writer.add_topic('/compressed_image' if topic == wrist else topic, t.msgtype, t.qos or None)
        for msg in open_bag(SAMPLE):
            writer.write_raw('/compressed_image' if msg.topic == wrist else msg.topic, msg.msgtype, msg.data,
                             msg.log_time_ns, msg.publish_time_ns)
    text = RIG.read_text().replace('../urdf/xarm7_vt.urdf', str(ROOT / 'config' / 'urdf' / 'xarm7_vt.urdf'))
    text = text.replace(f'image_topic: {wrist}', 'image_topic: /compressed_image\n'
                                                  '    overlay_topic: /camera/wrist/color/image_overlay/compressed')
    assert '/compressed_image' in text
    rig = tmp_path / 'rig.yaml'
    rig.write_text(text)
    options = dataclasses.replace(OPTIONS, rig=str(rig), fmt='npz')
    export([bag], options, tmp_path / 'renamed_npz', jobs=1, progress=False)
    export([SAMPLE], dataclasses.replace(OPTIONS, fmt='npz'), tmp_path / 'reference', jobs=1, progress=False)
    for variant in ('none', 'avg_arrow'):
        got, want = (np.load(next((root / variant).rglob('*.npz'))) for root in (tmp_path / 'renamed_npz',
                                                                                  tmp_path / 'reference'))
        assert sorted(got.files) == sorted(want.files)
        for key in want.files:
            np.testing.assert_array_equal(got[key], want[key], err_msg=f'{variant} {key}')
