"""Replay of recordings that are not what the rig's names suggest.

Recordings that already hold overlay topics (the live node's, recorded with everything else),
CompressedImage topics outside image_transport naming (the real bags' ``/compressed_image``), a
first input without the rig's first camera (``--preview``), a baseline asked for where the
recording's normalized topic is drawn.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from overlay_testkit import RIG, SAMPLE, URDF
from test_replay import EXT_IN, EXT_OUT, WRIST_IN, WRIST_OUT, read_all

from vt_msgs_py.bag import BagWriter, bag_info, open_bag
from vt_msgs_py.errors import ConfigError
from vt_msgs_py.testing import shared_data
from vt_overlay.cli import main
from vt_overlay.replay import ReplayJob, replay_job

TAC = '/vt/tac_view'
COMMON = ['--jobs', '1', '--no-progress']


def rig_copy(tmp_path: Path, name: str = 'rig.yaml', **replace: str) -> Path:
    """The repo rig with an absolute URDF path and some text replaced."""
    text = RIG.read_text().replace('../urdf/xarm7_vt.urdf', str(URDF))
    for old, new in replace.items():
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / name
    path.write_text(text)
    return path


def renamed_copy(folder: Path, renames: dict[str, str], skip: tuple[str, ...] = ()) -> Path:
    """The sample with topics renamed (QoS and bytes kept) and ``skip`` left out."""
    info = bag_info(SAMPLE)
    with BagWriter(folder) as writer:
        for topic, t in info.topics.items():
            if topic not in skip:
                writer.add_topic(renames.get(topic, topic), t.msgtype, t.qos or None)
        for msg in open_bag(SAMPLE):
            if msg.topic not in skip:
                writer.write_raw(renames.get(msg.topic, msg.topic), msg.msgtype, msg.data, msg.log_time_ns,
                                 msg.publish_time_ns)
    return folder


# --- finding: a recording that holds the overlay topics already ------------------------------------
def test_recorded_overlays_are_replaced_by_the_replayed_variant(tmp_path: Path, capsys, caplog) -> None:
    """Replaying a recording with the live node's overlays (here: an avg_arrow replay of the sample,
    Tac-View on) as multi_arrows gives exactly one frame per input frame on each overlay topic: the
    multi_arrows one, byte for byte what a replay of the plain sample draws."""
    rig = rig_copy(tmp_path, **{'variant: avg_arrow': 'variant: multi_arrows', 'tac_view: false': 'tac_view: true'})
    recorded = tmp_path / 'recorded'
    replay_job(ReplayJob(SAMPLE, {'avg_arrow': recorded}, rig))
    assert {EXT_OUT, WRIST_OUT, TAC} <= set(bag_info(recorded).topics)
    with caplog.at_level('WARNING', logger='vt_overlay.replay'):
        assert main(['replay', str(recorded), '--rig', str(rig), '--variant', 'multi_arrows', '-o',
                     str(tmp_path / 'again'), *COMMON]) == 0
    replay_job(ReplayJob(SAMPLE, {'multi_arrows': tmp_path / 'reference'}, rig))
    got, reference = read_all(tmp_path / 'again'), read_all(tmp_path / 'reference')
    for topic in (EXT_OUT, WRIST_OUT, TAC):
        assert len(got[topic]) == 45, topic  # one per frame of the sample's 45 a camera
        assert [(t, raw) for t, _, raw in got[topic]] == [(t, raw) for t, _, raw in reference[topic]], topic
    assert bag_info(tmp_path / 'again').topics[EXT_OUT].count == 45  # metadata and summary agree
    for topic in (EXT_OUT, WRIST_OUT, TAC):
        assert any(f'{topic}: recorded overlay replaced by the replayed variant (45 messages not copied)' in m
                   for m in caplog.messages), topic
    summary = capsys.readouterr().out
    replaced = summary.split('; recorded overlays replaced, not copied: ')[1].split('\n')[0]
    assert sorted(replaced.split(', ')) == sorted(f'{t} x45' for t in (EXT_OUT, WRIST_OUT, TAC))
    assert '90 frames rendered: 90 drawn' in summary


def test_a_recorded_overlay_this_replay_cannot_redraw_is_dropped_too(tmp_path: Path, caplog) -> None:
    """Without its camera's frames the recorded overlay would stand alone in the variant's output, in the
    live node's variant: left out, and said so."""
    recorded = tmp_path / 'recorded'
    replay_job(ReplayJob(SAMPLE, {'avg_arrow': recorded}, RIG))
    no_wrist = tmp_path / 'no_wrist'
    with BagWriter(no_wrist) as writer:
        for msg in open_bag(recorded):
            if msg.topic != WRIST_IN:
                writer.write_raw(msg.topic, msg.msgtype, msg.data, msg.log_time_ns)
    with caplog.at_level('WARNING', logger='vt_overlay.replay'):
        stats = replay_job(ReplayJob(no_wrist, {'binbars': tmp_path / 'out'}, RIG))
    assert stats.replaced == {EXT_OUT: 45, WRIST_OUT: 45}
    assert WRIST_OUT not in bag_info(tmp_path / 'out').topics
    assert any(f'{WRIST_OUT}: recorded overlay dropped: this replay does not draw it' in m for m in caplog.messages)


# --- finding: CompressedImage topics outside image_transport naming ---------------------------------
def test_a_compressed_topic_named_like_the_real_bags_is_drawn_as_one(tmp_path: Path) -> None:
    """The sample's wrist stream as ``/compressed_image`` (the rerun bag's name), the rig pointing at it:
    the overlay is a CompressedImage on every frame, the same pixels as under the conventional name."""
    bag = renamed_copy(tmp_path / 'renamed', {WRIST_IN: '/compressed_image'})
    rig = rig_copy(tmp_path, **{f'image_topic: {WRIST_IN}': 'image_topic: /compressed_image'})
    stats = replay_job(ReplayJob(bag, {'multi_arrows': tmp_path / 'out'}, rig))
    assert stats.failures == 0 and stats.drawn == 90 and not stats.reasons
    assert bag_info(tmp_path / 'out').topics['/image_overlay'].msgtype == 'sensor_msgs/msg/CompressedImage'
    replay_job(ReplayJob(SAMPLE, {'multi_arrows': tmp_path / 'reference'}, RIG))
    got = [raw for _, _, raw in read_all(tmp_path / 'out')['/image_overlay']]
    assert len(got) == 45 and got == [raw for _, _, raw in read_all(tmp_path / 'reference')[WRIST_OUT]]
    # check-rig decodes it as what it is too (it raised AttributeError on .encoding)
    assert main(['check-rig', str(bag), '--rig', str(rig), '-o', str(tmp_path / 'rig.png')]) == 0


def test_the_real_rerun_bags_compressed_image_is_replayed_as_a_compressed_image(tmp_path: Path) -> None:
    """A real rosbag2 recording (rerun's sensor_msgs test bag): ``/compressed_image`` is a CompressedImage."""
    bag = shared_data('mcap/rerun_rosbag2_humble_sensor_msgs')
    rig = rig_copy(tmp_path, **{f'image_topic: {WRIST_IN}': 'image_topic: /compressed_image\n'
                                                            '    overlay_topic: /compressed_overlay',
                                f'image_topic: {EXT_IN}': 'image_topic: /image',
                                'joint_state_topic: /joint_states': 'joint_state_topic: /joint_state'})
    stats = replay_job(ReplayJob(bag, {'avg_arrow': tmp_path / 'out'}, rig))
    assert stats.failures == 0 and stats.frames == 2, stats.reasons  # /image and /compressed_image, one each
    overlay = bag_info(tmp_path / 'out').topics['/compressed_overlay']
    assert (overlay.msgtype, overlay.count) == ('sensor_msgs/msg/CompressedImage', 1)
    # copied topics keep the Humble bag's own schemas (a Humble Range has no `variance`): every
    # message of the output decodes with mcap-ros2-support, which reads nothing but those schemas
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    source, out = bag_info(bag).topics, bag_info(tmp_path / 'out').topics
    assert all(out[t].schema == source[t].schema for t in source)
    decoded = 0
    for path in sorted((tmp_path / 'out').glob('*.mcap')):
        with path.open('rb') as stream:
            for _ in make_reader(stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
                decoded += 1
    assert decoded == sum(t.count for t in out.values())


def test_a_rig_type_that_contradicts_the_recording_is_an_error_naming_both(tmp_path: Path, capsys) -> None:
    bag = renamed_copy(tmp_path / 'renamed', {WRIST_IN: '/compressed_image'})
    rig = rig_copy(tmp_path, **{f'image_topic: {WRIST_IN}': 'image_topic: /compressed_image\n    compressed: false'})
    message = (f"{bag}: cameras[1].image_topic: camera 'wrist': /compressed_image is sensor_msgs/msg/CompressedImage "
               'in the recording, but rig.yaml sets cameras[1].compressed: false (sensor_msgs/msg/Image)')
    with pytest.raises(ConfigError) as info:
        replay_job(ReplayJob(bag, {'avg_arrow': tmp_path / 'out'}, rig))
    assert str(info.value) == message and not (tmp_path / 'out').exists()
    assert main(['check-rig', str(bag), '--rig', str(rig), '-o', str(tmp_path / 'x.png')]) == 1
    assert main(['tune-lambda', str(bag), '--rig', str(rig)]) == 1
    err = capsys.readouterr().err
    assert err.count(message) == 2
    # an image topic that is not an image at all
    rig = rig_copy(tmp_path, 'rig2.yaml', **{f'image_topic: {WRIST_IN}': 'image_topic: /joint_states'})
    with pytest.raises(ConfigError, match=r"cameras\[1\].image_topic: camera 'wrist': /joint_states is "
                                          r'sensor_msgs/msg/JointState in the recording, not an Image'):
        replay_job(ReplayJob(SAMPLE, {'avg_arrow': tmp_path / 'out'}, rig))


# --- finding: --preview when the first input lacks the rig's first camera ---------------------------
def test_preview_samples_the_first_rig_camera_the_input_has(tmp_path: Path, capsys) -> None:
    bag = renamed_copy(tmp_path / 'no_external', {}, skip=(EXT_IN,))
    png = tmp_path / 'p.png'
    assert main(['replay', str(bag), '--rig', str(RIG), '--variant', 'avg_arrow,multi_arrows', '-o', str(tmp_path / 'o'),
                 '--preview', str(png), *COMMON]) == 0
    assert png.is_file() and f'preview: {png}' in capsys.readouterr().out
    stats = replay_job(ReplayJob(bag, {'avg_arrow': tmp_path / 'o2'}, RIG, preview_frames=2))
    assert stats.preview_camera == 'wrist' and len(stats.previews['avg_arrow']) == 2


def test_preview_without_a_sample_warns_naming_the_camera_and_succeeds(tmp_path: Path, caplog) -> None:
    """Every wrist frame undecodable (and no external camera): the bags are written, the sheet is not."""
    info = bag_info(SAMPLE)
    bag = tmp_path / 'broken'
    with BagWriter(bag) as writer:
        for topic, t in info.topics.items():
            if topic != EXT_IN:
                writer.add_topic(topic, t.msgtype, t.qos or None)
        for msg in open_bag(SAMPLE):
            if msg.topic != EXT_IN:
                data = msg.data[:40] if msg.topic == WRIST_IN else msg.data
                writer.write_raw(msg.topic, msg.msgtype, data, msg.log_time_ns)
    png = tmp_path / 'p.png'
    with caplog.at_level('WARNING', logger='vt_overlay.cli.replay'):
        assert main(['replay', str(bag), '--rig', str(RIG), '--variant', 'avg_arrow', '-o', str(tmp_path / 'o'),
                     '--preview', str(png), *COMMON]) == 0
    assert not png.exists() and (tmp_path / 'o' / 'metadata.yaml').is_file()
    assert any(f"--preview: no sample frame of camera 'wrist' could be drawn in {bag}: {png} not written" in m
               for m in caplog.messages)


# --- finding: --baseline-samples where it cannot apply ----------------------------------------------
def test_baseline_samples_unused_on_the_normalized_topic_is_warned_of(tmp_path: Path, caplog) -> None:
    with caplog.at_level('WARNING', logger='vt_overlay.replay_source'):
        replay_job(ReplayJob(SAMPLE, {'avg_arrow': tmp_path / 'o'}, RIG, baseline_samples=10))
    assert any(f"{SAMPLE}: --baseline-samples 10 is not used: the recording's normalized /vt/taxels is drawn" in m
               for m in caplog.messages)


def test_tune_lambda_takes_baseline_samples_for_raw_recordings(tmp_path: Path, capsys) -> None:
    """A raw-only copy with --scale tunes like the normalized original; --baseline-samples changes the statistics."""
    raw = renamed_copy(tmp_path / 'raw_only', {}, skip=('/vt/taxels',))
    scale = str(SAMPLE / 'scale.yaml')
    assert main(['tune-lambda', str(SAMPLE), '--rig', str(RIG)]) == 0
    original = capsys.readouterr().out
    assert main(['tune-lambda', str(raw), '--rig', str(RIG), '--scale', scale]) == 0
    assert capsys.readouterr().out == original
    assert main(['tune-lambda', str(raw), '--rig', str(RIG), '--scale', scale, '--baseline-samples', '10']) == 0
    based = capsys.readouterr().out
    assert based != original and based.startswith('# tune-lambda: 1 recording(s)')
    with pytest.raises(SystemExit) as info:
        main(['tune-lambda', str(raw), '--rig', str(RIG), '--baseline-samples', '-2'])
    assert info.value.code == 2
