"""The three real third-party recordings in shared/data/mcap read completely and decode.

Expected topics, types and counts come from each bag's own metadata.yaml (parsed here with plain
PyYAML) or, for the rerun file that has none, from mcap's own reader and the file's README.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from rosbags.serde import SerdeError

from vt_msgs_py.bag import ForeignBagMessage, bag_info, open_bag
from vt_msgs_py.errors import BagError
from vt_msgs_py.testing import shared_data
from vt_msgs_py.typestore import typestore

DATA = shared_data('mcap')
RERUN = DATA / 'rerun_rosbag2_humble_sensor_msgs'
ROSBAG2 = DATA / 'rosbag2_bag_with_topics_and_service_events'
ROSBAGS = DATA / 'rosbags_rs_test_bag_mcap'


def expected_from_metadata(folder: Path) -> dict[str, tuple[str, int]]:
    info = yaml.safe_load((folder / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    return {
        t['topic_metadata']['name']: (t['topic_metadata']['type'], t['message_count'])
        for t in info['topics_with_message_count']
    }


def expected_from_mcap(path: Path) -> dict[str, tuple[str, int]]:
    with open(path, 'rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert summary is not None
        out = {c.topic: (summary.schemas[c.schema_id].name, 0) for c in summary.channels.values()}
        for _, channel, _ in reader.iter_messages(log_time_order=False):
            msgtype, n = out[channel.topic]
            out[channel.topic] = (msgtype, n + 1)
    return out


def read_all(path: Path) -> tuple[dict[str, tuple[str, int]], list[int], dict[str, list[object]]]:
    counts: dict[str, tuple[str, int]] = {}
    times: list[int] = []
    decoded: dict[str, list[object]] = {}
    for msg in open_bag(path):
        counts[msg.topic] = (msg.msgtype, counts.get(msg.topic, (msg.msgtype, 0))[1] + 1)
        times.append(msg.log_time_ns)
        decoded.setdefault(msg.topic, []).append(msg.decode())
    return counts, times, decoded


@pytest.mark.parametrize('folder', [ROSBAG2, ROSBAGS], ids=['rosbag2', 'rosbags'])
def test_bag_real_folder_topics_counts_order_decode(folder: Path) -> None:
    expected = expected_from_metadata(folder)
    counts, times, decoded = read_all(folder)
    assert counts == {t: v for t, v in expected.items() if v[1]}
    assert times == sorted(times)
    assert sum(len(v) for v in decoded.values()) == sum(n for _, n in expected.values())
    info = bag_info(folder)
    assert {t: (i.msgtype, i.count) for t, i in info.topics.items()} == expected
    meta = yaml.safe_load((folder / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info.start_ns == meta['starting_time']['nanoseconds_since_epoch']
    assert info.duration_ns == meta['duration']['nanoseconds']
    assert info.message_count == meta['message_count']


def test_bag_real_rerun_humble_file_without_metadata() -> None:
    (path,) = RERUN.glob('*.mcap')
    expected = expected_from_mcap(path)
    counts, times, decoded = read_all(path)
    assert counts == {t: v for t, v in expected.items() if v[1]}
    assert sum(n for _, n in counts.values()) == 194  # README
    assert (times[0], times[-1]) == (1757502237064933568, 1757502242544551691)
    assert times == sorted(times)
    assert counts['/joint_state'] == ('sensor_msgs/msg/JointState', 15)
    assert counts['/rosout'] == ('rcl_interfaces/msg/Log', 117)
    image = decoded['/image'][0]
    assert (image.width, image.height, image.encoding, image.step, len(image.data)) == (
        640,
        480,
        'rgb8',
        1920,
        921600,
    )
    assert (
        decoded['/compressed_image'][0].format == 'jpeg'
        and len(decoded['/compressed_image'][0].data) == 361069
    )
    assert list(decoded['/camera_info'][0].k) == [500, 0, 320, 0, 500, 240, 0, 0, 1]
    assert list(decoded['/joint_state'][0].name) == [
        'shoulder_joint',
        'elbow_joint',
        'wrist_joint',
        'gripper_joint',
    ]
    # the folder (no metadata.yaml) reads the same as the file
    assert [m.data for m in open_bag(RERUN)] == [m.data for m in open_bag(path)]
    info = bag_info(RERUN)
    assert info.topics['/parameter_events'].count == 0  # channel present, no messages
    assert info.topics['/rosout'].qos[0].depth == 1000 and info.topics['/rosout'].qos[0].lifespan.sec == 10


def test_bag_real_humble_range_is_decoded_with_the_bags_own_definition() -> None:
    """Humble's sensor_msgs/Range has no ``variance`` (Jazzy added it): the bag's schema wins."""
    msg = next(open_bag(RERUN, topics=['/range']))
    assert isinstance(msg, ForeignBagMessage)
    decoded = msg.decode()
    assert not hasattr(decoded, 'variance') and decoded.header.frame_id == 'base_link'
    with pytest.raises(SerdeError):  # what Jazzy's definition would do with these bytes
        typestore().deserialize_cdr(msg.data, 'sensor_msgs/msg/Range')
    assert 'variance' in dict(typestore().fielddefs['sensor_msgs/msg/Range'][1])  # shared store unchanged


def test_bag_real_custom_types_and_service_events_are_registered_from_schema() -> None:
    _, _, decoded = read_all(ROSBAG2)
    strings = decoded['/test_topic1'][0]
    assert strings.__msgtype__ == 'test_msgs/msg/Strings'
    meta = expected_hashes(ROSBAG2)
    # the definition registered from the bag's schema hashes to what rosbag2 recorded for it
    assert typestore().hash_rihs01('test_msgs/msg/Strings') == meta['/test_topic1']
    events = decoded['/test_service1/_service_event']
    # two calls seen from the client: REQUEST_SENT (0) with the request, RESPONSE_RECEIVED (3) with the reply
    assert [(e.info.event_type, e.info.sequence_number) for e in events] == [(0, 1), (3, 1), (0, 2), (3, 2)]
    assert [len(e.request) for e in events] == [1, 0, 1, 0] and [len(e.response) for e in events] == [
        0,
        1,
        0,
        1,
    ]
    assert events[0].request[0].__msgtype__ == 'test_msgs/srv/BasicTypes_Request'


def expected_hashes(folder: Path) -> dict[str, str]:
    info = yaml.safe_load((folder / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    return {
        t['topic_metadata']['name']: t['topic_metadata']['type_description_hash']
        for t in info['topics_with_message_count']
    }


def test_bag_real_topic_filter_and_known_payloads() -> None:
    got = list(open_bag(ROSBAGS, topics=['/test/sensor_msgs/camera_info', '/test/sensor_msgs/joint_state']))
    assert [m.topic for m in got].count('/test/sensor_msgs/camera_info') == 2
    info = got[0].decode() if got[0].topic.endswith('camera_info') else got[1].decode()
    assert list(info.d) == [0.1, -0.2, 0.001, 0.002, 0.0] and info.k[0] == 525
    js = next(m for m in got if m.topic.endswith('joint_state')).decode()
    assert list(js.name) == ['joint1', 'joint2', 'joint3'] and list(js.position) == [0.1, 0.2, 0.3]


def test_bag_real_file_in_a_non_bag_place_is_refused(tmp_path: Path) -> None:
    (tmp_path / 'readme.mcap').write_text((ROSBAG2 / 'README.md').read_text())
    with pytest.raises(BagError, match=r'readme\.mcap: byte 0: not an MCAP file'):
        list(open_bag(tmp_path / 'readme.mcap'))
