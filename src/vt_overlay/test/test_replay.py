"""Post-hoc replay of the sample recording, decoded back with rosbags' AnyReader."""

from __future__ import annotations

import collections
from pathlib import Path

import cv2
import numpy as np
import pytest
from overlay_testkit import RIG, SAMPLE, URDF
from rosbags.highlevel import AnyReader

from vt_msgs_py.bag import BagWriter, bag_info, open_bag
from vt_msgs_py.convert import taxels_to_numpy
from vt_msgs_py.errors import ConfigError
from vt_msgs_py.scale_file import load_scale
from vt_overlay.frame_stream import FrameStream
from vt_overlay.normalize import Normalizer
from vt_overlay.replay import ReplayJob, output_folders, replay_job
from vt_overlay.replay_runner import ReplayBatchError, run_replay
from vt_overlay.replay_source import robot_model, taxel_source
from vt_overlay.rig import load_rig

EXT_IN, EXT_OUT = '/camera/external/color/image_raw', '/camera/external/color/image_overlay'
WRIST_IN, WRIST_OUT = '/camera/wrist/color/image_raw/compressed', '/camera/wrist/color/image_overlay/compressed'


def read_all(folder: Path) -> dict[str, list]:
    """Every message of a bag, decoded by rosbags itself: topic -> [(log time, msg)]."""
    out: dict[str, list] = collections.defaultdict(list)
    with AnyReader([folder]) as reader:
        for connection, timestamp, raw in reader.messages():
            out[connection.topic].append((timestamp, reader.deserialize(raw, connection.msgtype), raw))
    return out


@pytest.fixture(scope='module')
def replayed(tmp_path_factory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp('replay') / 'out'
    folders = output_folders([SAMPLE], ['multi_arrows', 'none'], out)
    stats = replay_job(ReplayJob(SAMPLE, folders[SAMPLE], RIG, preview_frames=3))
    return out, stats


def test_outputs_hold_every_input_topic_and_the_overlays(replayed) -> None:
    out, stats = replayed
    source = read_all(SAMPLE)
    for variant in ('multi_arrows', 'none'):
        got = read_all(out / variant / 'sample')
        assert set(got) == set(source) | {EXT_OUT, WRIST_OUT}
        for topic, messages in source.items():
            assert [(t, raw) for t, _, raw in got[topic]] == [(t, raw) for t, _, raw in messages], topic
        for image, overlay in ((EXT_IN, EXT_OUT), (WRIST_IN, WRIST_OUT)):
            assert [t for t, _, _ in got[overlay]] == [t for t, _, _ in source[image]]
            for (_, a, _), (_, b, _) in zip(source[image], got[overlay], strict=True):
                assert a.header.stamp == b.header.stamp and a.header.frame_id == b.header.frame_id
    assert stats.frames == 2 * 90 and stats.failures == 0
    assert stats.drawn == 90 and stats.unchanged == 90  # multi_arrows drew every frame; none passed all


def test_overlay_frames_are_drawn_in_the_input_encoding(replayed) -> None:
    out, _ = replayed
    source = read_all(SAMPLE)
    drawn = read_all(out / 'multi_arrows' / 'sample')
    plain = read_all(out / 'none' / 'sample')
    changed = 0
    for (_, a, raw_a), (_, b, _), (_, _, raw_c) in zip(source[EXT_IN], drawn[EXT_OUT], plain[EXT_OUT], strict=True):
        assert (b.encoding, b.width, b.height, b.step) == (a.encoding, a.width, a.height, a.step)
        assert raw_c == raw_a  # variant none: the frame itself
        changed += int((np.asarray(b.data) != np.asarray(a.data)).any())
    assert changed == len(source[EXT_IN])
    for (_, a, _), (_, b, _) in zip(source[WRIST_IN], drawn[WRIST_OUT], strict=True):
        assert b.format == a.format
        pa = cv2.imdecode(np.asarray(a.data), cv2.IMREAD_COLOR)
        pb = cv2.imdecode(np.asarray(b.data), cv2.IMREAD_COLOR)
        assert pa.shape == pb.shape and np.abs(pa.astype(int) - pb.astype(int)).max() > 60


def test_raw_overlays_in_the_bag_are_the_streams_renderings_byte_for_byte(replayed) -> None:
    """Replay draws a raw frame on the writer's copy of it, in the chunk: what the file holds is
    exactly what FrameStream.render draws on a fresh copy."""
    out, _ = replayed
    rig = load_rig(RIG)
    stream = FrameStream(rig, robot_model(rig), taxel_source(rig, bag_info(SAMPLE).topics, str(SAMPLE)))
    expected = [bytes(stream.render(frame, 'multi_arrows', encode=True).data)
                for _, frame in stream.release(open_bag(SAMPLE)) if frame is not None and frame.cdr is not None]
    got = [raw for _, _, raw in read_all(out / 'multi_arrows' / 'sample')[EXT_OUT]]
    assert len(got) == 45 and got == expected  # the sample: 45 frames a camera


def test_preview_frames_per_variant_prefer_contact(replayed) -> None:
    _, stats = replayed
    assert set(stats.previews) == {'multi_arrows', 'none'}
    samples = stats.previews['multi_arrows']
    assert [p.thumb.shape for p in samples] == [(240, 320, 3)] * 3
    assert all(p.zoom is not None and p.zoom.shape == (240, 240, 3) and p.zoom_factor > 2 for p in samples)
    assert [p.stamp_ns for p in samples] == [p.stamp_ns for p in stats.previews['none']]  # the same frames
    # three slots of 1 s each: the sample recording presses from 1.2 s to 2.4 s, so the second and
    # third slots show a frame in contact; the first (no contact) its middle frame
    times = [(p.stamp_ns - stats.start_ns) / 1e9 for p in samples]
    assert 0.4 < times[0] < 0.6 and 1.2 < times[1] < 2.0 and 2.0 <= times[2] < 2.4, times
    # the zoom shows the overlay: it differs from the same zoom of the undrawn frame
    for drawn, plain in zip(samples, stats.previews['none'], strict=True):
        assert np.abs(drawn.zoom.astype(int) - plain.zoom.astype(int)).max() > 100


def raw_only_copy(folder: Path) -> Path:
    """The sample without its normalized topic (a recording that kept only /vt/taxels/raw)."""
    info = bag_info(SAMPLE)
    with BagWriter(folder) as writer:
        for msg in open_bag(SAMPLE):
            if msg.topic != '/vt/taxels':
                writer.add_topic(msg.topic, msg.msgtype, info.topics[msg.topic].qos or None)
                writer.write_raw(msg.topic, msg.msgtype, msg.data, msg.log_time_ns, msg.publish_time_ns)
    return folder


def test_raw_only_recordings_are_normalized_with_the_scale_file(tmp_path: Path) -> None:
    raw = raw_only_copy(tmp_path / 'raw_only')
    with pytest.raises(ConfigError, match='only raw taxels: give --scale FILE'):
        replay_job(ReplayJob(raw, {'avg_arrow': tmp_path / 'a'}, RIG))
    stats = replay_job(ReplayJob(raw, {'avg_arrow': tmp_path / 'b'}, RIG, scale=SAMPLE / 'scale.yaml'))
    assert stats.drawn == 90 and stats.markers_only == 0
    # the normalizer reproduces what the recording's driver published on /vt/taxels
    _, scale = load_scale(SAMPLE / 'scale.yaml', ['left', 'right'], 9)
    norm = Normalizer(scale, ['left', 'right'])
    raw_frames = [taxels_to_numpy(m.decode()) for m in open_bag(SAMPLE, '/vt/taxels/raw')]
    published = [taxels_to_numpy(m.decode()) for m in open_bag(SAMPLE, '/vt/taxels')]
    for r, p in zip(raw_frames, published, strict=True):
        np.testing.assert_allclose(norm(r).readings, p.readings, atol=1e-6)
    # a baseline from the first K samples is subtracted before scaling
    k = Normalizer(scale, ['left', 'right'], baseline_samples=5)
    assert all(k(f) is None for f in raw_frames[:5])
    base = np.mean([f.readings for f in raw_frames[:5]], axis=0)
    np.testing.assert_allclose(k(raw_frames[40]).readings, np.clip((raw_frames[40].readings - base) / scale, -1, 1))


def test_several_inputs_in_worker_processes_and_tac_view(tmp_path: Path) -> None:
    rig = tmp_path / 'rig.yaml'
    rig.write_text(RIG.read_text().replace('../urdf/xarm7_vt.urdf', str(URDF)).replace('tac_view: false', 'tac_view: true'))
    other = tmp_path / 'take2.mcap'
    other.write_bytes((SAMPLE / 'sample_0.mcap').read_bytes())
    folders = output_folders([SAMPLE, other], ['binbars'], tmp_path / 'out')
    assert folders[other]['binbars'] == tmp_path / 'out' / 'binbars' / 'take2'
    jobs = [ReplayJob(p, folders[p], rig) for p in (SAMPLE, other)]
    stats = run_replay(jobs, processes=2, show_progress=False)
    assert [s.drawn for s in stats] == [90, 90]
    for p in (SAMPLE, other):
        got = read_all(folders[p]['binbars'])
        assert len(got['/vt/tac_view']) == 45 and len(got[EXT_OUT]) == 45
        assert got['/vt/tac_view'][0][1].encoding == 'rgb8'


def test_output_layout_rules(tmp_path: Path) -> None:
    assert output_folders([SAMPLE], ['avg_arrow'], tmp_path / 'o') == {SAMPLE: {'avg_arrow': tmp_path / 'o'}}
    with pytest.raises(ConfigError, match='share a name'):
        output_folders([SAMPLE, tmp_path / 'x' / 'sample'], ['avg_arrow'], tmp_path / 'o')


def overlay_frames(folder: Path, topic: str = EXT_OUT) -> list[np.ndarray]:
    return [np.asarray(m.decode().data).copy() for m in open_bag(folder, topic)]


def test_cli_scale_flag_rig_scale_file_and_baseline_samples(tmp_path: Path) -> None:
    """Raw-only input: --scale, or the rig's sensor.scale_file, give the same overlays; --baseline-samples K differs."""
    from vt_overlay.cli import main

    raw = raw_only_copy(tmp_path / 'raw_only')
    common = ['--variant', 'multi_arrows', '--jobs', '1', '--no-progress']
    assert main(['replay', str(raw), '--rig', str(RIG), '-o', str(tmp_path / 'flag'), '--scale', str(SAMPLE / 'scale.yaml'), *common]) == 0
    rig = tmp_path / 'rig.yaml'
    text = RIG.read_text().replace('../urdf/xarm7_vt.urdf', str(URDF))
    rig.write_text(text.replace('  taxel_topic: /vt/taxels ', f'  scale_file: {SAMPLE / "scale.yaml"}\n  taxel_topic: /vt/taxels '))
    assert main(['replay', str(raw), '--rig', str(rig), '-o', str(tmp_path / 'rig_file'), *common]) == 0
    flag, rig_file = overlay_frames(tmp_path / 'flag'), overlay_frames(tmp_path / 'rig_file')
    assert len(flag) == 45 and all((a == b).all() for a, b in zip(flag, rig_file, strict=True))
    # the normalized topic of the original gives the same pixels (the driver published exactly that)
    assert main(['replay', str(SAMPLE), '--rig', str(RIG), '-o', str(tmp_path / 'orig'), *common]) == 0
    assert all((a == b).all() for a, b in zip(flag, overlay_frames(tmp_path / 'orig'), strict=True))
    # --baseline-samples 10: the first 10 raw samples (no contact) are the baseline, so frames after
    # them differ from the unsubtracted ones only by the small rest offset; the first frames have no taxels yet
    assert main(['replay', str(raw), '--rig', str(RIG), '-o', str(tmp_path / 'base'), '--scale', str(SAMPLE / 'scale.yaml'),
                 '--baseline-samples', '10', *common]) == 0
    base = overlay_frames(tmp_path / 'base')
    assert any((a != b).any() for a, b in zip(base, flag, strict=True))
    with pytest.raises(SystemExit):
        main(['replay', str(raw), '--rig', str(RIG), '-o', str(tmp_path / 'x'), '--baseline-samples', 'many', *common])


def synthetic_recording(folder: Path, seconds: float, size: tuple[int, int] = (64, 48)) -> Path:
    """Bench-rig topics: frames (flat grey at 64x48, a noisy scene otherwise) at 30 Hz, joints and
    taxels at 100 Hz, in log-time order."""
    from vt_msgs_py.convert import dict_to_joint_state, numpy_to_image, numpy_to_taxels

    width, height = size
    rng = np.random.default_rng(5)
    events = [(round(i * 1e9 / 30), 'image') for i in range(int(seconds * 30))]
    events += [(i * 10_000_000, 'fast') for i in range(int(seconds * 100))]
    with BagWriter(folder) as writer:
        for t, kind in sorted(events):
            if kind == 'image':
                if size == (64, 48):
                    frame = np.full((48, 64, 3), 80, np.uint8)
                else:
                    frame = rng.integers(60, 68, (height, width, 3), dtype=np.uint8)
                writer.write('/cam/front/image_raw', numpy_to_image(frame, 'rgb8', t, 'f'), t + 5_000_000)
            else:
                writer.write('/joint_states', dict_to_joint_state({'lift': 0.1}, t), t + 1_000_000)
                writer.write('/vt/taxels', numpy_to_taxels(np.full((2, 9, 3), 0.3), ['left', 'right'], True, t), t + 2_000_000)
    return folder


def test_replay_streams_with_a_bounded_window(bench_rig, tmp_path: Path) -> None:
    """Three times the recording holds no more messages back: memory does not grow with its length."""
    held = []
    for seconds in (1.0, 3.0):
        source = synthetic_recording(tmp_path / f'in_{seconds:g}', seconds)
        stats = replay_job(ReplayJob(source, {'multi_arrows': tmp_path / f'out_{seconds:g}'}, bench_rig))
        assert stats.drawn == int(seconds * 30) and stats.failures == 0
        held.append(stats.max_pending)
    assert held[1] == held[0] and held[0] <= 12  # a frame waits only for its nearest taxels and the joints after it


def test_an_hd_overlay_costs_the_output_only_what_it_draws(bench_rig, tmp_path: Path) -> None:
    """1280x720 frames: each overlay shares a chunk with its frame and is stored as its differences,
    so the output is hardly larger than the input (a second full image each would double it)."""
    source = synthetic_recording(tmp_path / 'hd', 0.2, (1280, 720))
    stats = replay_job(ReplayJob(source, {'multi_arrows': tmp_path / 'out'}, bench_rig))
    assert stats.drawn == 6 and stats.failures == 0
    frames = [m.decode() for m in open_bag(tmp_path / 'out', '/cam/front/image_overlay')]
    inputs = [m.decode() for m in open_bag(source, '/cam/front/image_raw')]
    assert all(bytes(a.data) != bytes(b.data) for a, b in zip(frames, inputs, strict=True))  # drawn on
    size_in = sum(p.stat().st_size for p in source.glob('*.mcap'))
    size_out = sum(p.stat().st_size for p in (tmp_path / 'out').glob('*.mcap'))
    assert size_out < 1.1 * size_in


def test_a_recording_with_none_of_the_rigs_cameras_is_refused_naming_what_it_has(tmp_path: Path) -> None:
    """A rig written for other topic names would give a copy with nothing drawn: refused, before any output."""
    from vt_msgs_py.testing import shared_data

    other = shared_data('mcap/rerun_rosbag2_humble_sensor_msgs')  # a real recording: /image, /compressed_image
    with pytest.raises(ConfigError, match=r"cameras: none of the rig's image topics \(/camera/external/color/image_raw, "
                                          r'/camera/wrist/color/image_raw/compressed\) is in the recording; its image '
                                          r'topics: /compressed_image, /image'):
        replay_job(ReplayJob(other, {'multi_arrows': tmp_path / 'out'}, RIG))
    assert not (tmp_path / 'out').exists()


def test_each_missing_rig_topic_is_warned_of_with_the_recordings_own(tmp_path: Path, caplog) -> None:
    bag = tmp_path / 'renamed'
    renamed = {'/joint_states': '/joint_state'}
    with BagWriter(bag) as writer:
        for msg in open_bag(SAMPLE):
            if msg.topic != WRIST_IN:
                writer.write_raw(renamed.get(msg.topic, msg.topic), msg.msgtype, msg.data, msg.log_time_ns)
    with caplog.at_level('WARNING', logger='vt_overlay.replay_source'):
        stats = replay_job(ReplayJob(bag, {'multi_arrows': tmp_path / 'out'}, RIG))
    warned = '\n'.join(caplog.messages)
    assert f"camera 'wrist': {WRIST_IN} is not in the recording (its image topics: {EXT_IN})" in warned
    assert '/joint_states is not in the recording (its JointState topics: /joint_state; set robot.joint_state_topic' in warned
    assert stats.frames == 45 and stats.drawn == 0 and stats.unchanged == 45  # no joints: passed unchanged


def test_camera_topics_declared_but_never_written_count_as_missing(tmp_path: Path) -> None:
    """A recorder that subscribed to cameras that never came up declares their topics with no message."""
    bag = tmp_path / 'no_frames'
    with BagWriter(bag) as writer:
        writer.add_topic(EXT_IN, 'sensor_msgs/msg/Image')
        writer.add_topic(WRIST_IN, 'sensor_msgs/msg/CompressedImage')
        for msg in open_bag(SAMPLE, '/joint_states'):
            writer.write_raw(msg.topic, msg.msgtype, msg.data, msg.log_time_ns)
    with pytest.raises(ConfigError, match="none of the rig's image topics .* it has no image topic"):
        replay_job(ReplayJob(bag, {'multi_arrows': tmp_path / 'out'}, RIG))


@pytest.mark.parametrize('processes', [1, 2])
def test_a_failing_input_does_not_stop_the_batch(tmp_path: Path, processes: int, caplog) -> None:
    """The foreign recording fails (none of the rig's cameras), is logged, and the sample after it is still replayed."""
    from vt_msgs_py.testing import shared_data

    foreign = shared_data('mcap/rerun_rosbag2_humble_sensor_msgs')
    folders = output_folders([foreign, SAMPLE], ['avg_arrow'], tmp_path / 'out')
    jobs = [ReplayJob(p, folders[p], RIG) for p in (foreign, SAMPLE)]
    with caplog.at_level('ERROR', logger='vt_overlay.replay_runner'), \
            pytest.raises(ReplayBatchError, match="1 of 2 inputs failed; the first: .*none of the rig's image topics") as info:
        run_replay(jobs, processes=processes, show_progress=False)
    assert any("none of the rig's image topics" in m for m in caplog.messages)
    assert [type(e) for e in info.value.failures] == [ConfigError]
    assert [s.input for s in info.value.stats] == [str(SAMPLE)] and info.value.stats[0].drawn == 90
    assert len(read_all(folders[SAMPLE]['avg_arrow'])[EXT_OUT]) == 45
    assert not folders[foreign]['avg_arrow'].exists()
