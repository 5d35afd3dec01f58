"""The per-message API both replay and the dataset exporter draw through, on the sample recording."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from overlay_testkit import RIG, SAMPLE

from vt_msgs_py.bag import BagWriter, bag_info, open_bag
from vt_msgs_py.convert import compressed_to_numpy, image_to_numpy
from vt_msgs_py.typestore import deserialize, serialize
from vt_overlay.frame_stream import FrameStream
from vt_overlay.replay import ReplayJob, replay_job
from vt_overlay.replay_source import robot_model, taxel_source
from vt_overlay.rig import load_rig


def pixels(msg) -> np.ndarray:
    return compressed_to_numpy(msg) if hasattr(msg, 'format') else np.asarray(image_to_numpy(msg))


def test_the_message_and_the_replayed_bytes_of_a_rendered_frame_agree() -> None:
    """The exporter takes ``message()``, replay writes ``data``: both are the same overlay."""
    rig = load_rig(RIG)
    stream = FrameStream(rig, robot_model(rig), taxel_source(rig, bag_info(SAMPLE).topics, str(SAMPLE)))
    seen: set[str] = set()
    for msg, frame in stream.release(open_bag(SAMPLE)):
        if frame is None:
            continue
        reused = bytearray(len(msg.data)) if frame.cdr is not None else None
        replayed = stream.render(frame, 'multi_arrows', reused, encode=True)
        exported = stream.render(frame, 'multi_arrows')
        assert replayed.status == exported.status and replayed.status.drawn and not replayed.failed
        assert replayed.data is not None and exported.data is None
        np.testing.assert_array_equal(pixels(deserialize(bytes(replayed.data), msg.msgtype)), pixels(exported.message()))
        assert not np.array_equal(exported.pixels, frame.input_pixels()[0])   # drawn on a copy, the input kept
        seen.add('raw' if frame.cdr is not None else 'compressed')
    assert seen == {'raw', 'compressed'} and not stream.failures and 0 < stream.max_pending < 40


def test_a_truncated_taxel_sample_is_counted_and_the_replay_goes_on(tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    info = bag_info(SAMPLE)
    taxels = 0
    with BagWriter(bag) as writer:
        for topic, topic_info in info.topics.items():
            writer.add_topic(topic, topic_info.msgtype, topic_info.qos or None)
        for msg in open_bag(SAMPLE):
            data = msg.data
            if msg.topic == '/vt/taxels':
                taxels += 1
                data = data[:8] if taxels == 30 else data
            writer.write_raw(msg.topic, msg.msgtype, data, msg.log_time_ns, msg.publish_time_ns)
    stats = replay_job(ReplayJob(bag, {'avg_arrow': tmp_path / 'out'}, RIG))
    assert stats.failures == 1 and stats.frames == 90 and stats.drawn == 90
    assert [r for r in stats.reasons if 'TaxelArray CDR: truncated' in r] == [
        '/vt/taxels: TaxelArray CDR: truncated: 8 bytes, the header stamp ends at byte 12']


def test_a_restamped_camera_info_keeps_the_model_and_a_changed_one_replaces_it(tmp_path: Path) -> None:
    """Cameras repeat CameraInfo with every frame, stamped anew. The stream skips one whose bytes
    after the stamp are unchanged (for speed: that is not observable here); what this checks is
    that the skip compares the right bytes: the model stays through the repeats, and a changed
    calibration still takes effect."""
    info_topic = '/camera/external/color/camera_info'
    bag, infos = tmp_path / 'bag', 0
    with BagWriter(bag) as writer:
        for topic, topic_info in bag_info(SAMPLE).topics.items():
            writer.add_topic(topic, topic_info.msgtype, topic_info.qos or None)
        for msg in open_bag(SAMPLE):
            data = msg.data
            if msg.topic == info_topic:
                infos += 1
                if infos > 20:  # recalibrated: fx 10 % longer from the 21st on; binned 2x from the 31st
                    decoded = deserialize(msg.data, msg.msgtype)
                    k = decoded.k.copy()
                    k[0] *= 1.1
                    decoded = dataclasses.replace(decoded, k=k)
                    if infos > 30:  # height: the first field after the frame_id
                        decoded = dataclasses.replace(decoded, height=decoded.height // 2)
                    data = serialize(decoded)
            writer.write_raw(msg.topic, msg.msgtype, data, msg.log_time_ns, msg.publish_time_ns)
    rig = load_rig(RIG)
    stream = FrameStream(rig, robot_model(rig), taxel_source(rig, bag_info(bag).topics, str(bag)))
    state = stream.engine.cameras['external']
    models = []
    for msg, _ in stream.release(open_bag(bag)):
        if msg.topic == info_topic:
            models.append(state.calibration)
    fx = [m.K[0, 0] for m in models]
    assert len(models) == infos == 45 and not stream.failures
    assert [m is models[0] for m in models[:20]] == [True] * 20
    assert [m is models[20] for m in models[20:30]] == [True] * 10
    assert [m is models[30] for m in models[30:]] == [True] * 15
    assert fx[20] == 1.1 * fx[0] and models[30].height == models[0].height // 2
