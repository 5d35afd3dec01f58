"""Copying messages from another recording keeps that recording's schema, so the copy decodes.

Real third-party bags from shared/data/mcap: a Humble one (``sensor_msgs/Range`` without Jazzy's
``variance``) and rosbag2's test bag with service event topics rosbags cannot describe itself.
The copies are read back with our reader, rosbags' AnyReader and mcap-ros2-support.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from vt_msgs_py.bag import BagWriter, TopicSchema, bag_info, open_bag
from vt_msgs_py.convert import dict_to_joint_state
from vt_msgs_py.errors import BagError
from vt_msgs_py.testing import plain_fields, shared_data
from vt_msgs_py.typestore import new_message

DATA = shared_data('mcap')
HUMBLE = DATA / 'rerun_rosbag2_humble_sensor_msgs'
SERVICES = DATA / 'rosbag2_bag_with_topics_and_service_events'


def _copy(source: Path, folder: Path) -> None:
    """What replay tools do: declare each topic from the source's info, copy the bytes."""
    with BagWriter(folder) as bag:
        for topic, info in bag_info(source).topics.items():
            bag.add_topic(topic, info.msgtype, info.qos or None, schema=info.schema)
        for m in open_bag(source):
            bag.write_raw(m.topic, m.msgtype, m.data, m.log_time_ns, m.publish_time_ns)



def test_a_copy_of_a_humble_bag_keeps_its_schemas_and_decodes_in_every_reader(tmp_path: Path) -> None:
    _copy(HUMBLE, tmp_path / 'copy')
    source, copy = bag_info(HUMBLE), bag_info(tmp_path / 'copy')
    for topic, info in source.topics.items():
        assert copy.topics[topic].schema == info.schema, topic  # text, encoding and (no) hash
    assert b'variance' not in copy.topics['/range'].schema.data
    ours = [(m.topic, plain_fields(m.decode())) for m in open_bag(tmp_path / 'copy')]
    assert ours == [(m.topic, plain_fields(m.decode())) for m in open_bag(HUMBLE)]
    with AnyReader([tmp_path / 'copy']) as reader:
        ranges = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages() if c.topic == '/range']
    assert ranges and not hasattr(ranges[0], 'variance') and ranges[0].header.frame_id == 'base_link'
    with (tmp_path / 'copy' / 'copy_0.mcap').open('rb') as f:
        decoded = list(make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages())
    assert len(decoded) == source.message_count
    first_range = next(d for _, c, _, d in decoded if c.topic == '/range')
    assert first_range.range == ranges[0].range and first_range.header.frame_id == 'base_link'


def test_service_event_topics_are_copied_under_their_recorded_schema(tmp_path: Path) -> None:
    """rosbags cannot generate a definition of BasicTypes_Event; the source's .srv schema is copied."""
    _copy(SERVICES, tmp_path / 'svc')
    source, copy = bag_info(SERVICES), bag_info(tmp_path / 'svc')
    assert {t: (i.msgtype, i.count, i.schema) for t, i in copy.topics.items()} == {
        t: (i.msgtype, i.count, i.schema) for t, i in source.topics.items()}
    events = [plain_fields(m.decode()) for m in open_bag(tmp_path / 'svc', '/test_service1/_service_event')]
    assert events == [plain_fields(m.decode()) for m in open_bag(SERVICES, '/test_service1/_service_event')] and events


def test_a_topic_with_a_foreign_schema_takes_only_raw_copies(tmp_path: Path) -> None:
    schema = bag_info(HUMBLE).topics['/range'].schema
    with BagWriter(tmp_path / 'bag') as bag:
        bag.add_topic('/range', 'sensor_msgs/msg/Range', schema=schema)
        jazzy = new_message('sensor_msgs/msg/Range')
        with pytest.raises(BagError, match="/range: declared with its source bag's definition"):
            bag.write('/range', jazzy, 1)
        with pytest.raises(BagError, match="its schema is of 'sensor_msgs/msg/Range'"):
            bag.add_topic('/other', 'std_msgs/msg/String', schema=schema)


def test_a_jazzy_schema_passed_in_is_the_one_a_plain_declaration_writes(tmp_path: Path) -> None:
    """A source bag of our own: its schema is the typestore's, the copy is as if declared by type,
    gets the RIHS01 hash, and one schema record serves both topics."""
    with BagWriter(tmp_path / 'src') as bag:
        bag.write('/a', new_message('std_msgs/msg/String', data='x'), 1)
    info = bag_info(tmp_path / 'src').topics['/a']
    assert info.schema is not None and info.schema.type_hash.startswith('RIHS01_')
    bare = TopicSchema(info.schema.name, info.schema.encoding, info.schema.data)  # no hash recorded
    with BagWriter(tmp_path / 'copy') as bag:
        bag.add_topic('/a', 'std_msgs/msg/String', schema=bare)
        bag.add_topic('/b', 'std_msgs/msg/String')
        bag.write('/a', new_message('std_msgs/msg/String', data='y'), 2)  # serializing is fine: same definition
    copied = bag_info(tmp_path / 'copy').topics
    assert copied['/a'].schema == copied['/b'].schema == info.schema
    with (tmp_path / 'copy' / 'copy_0.mcap').open('rb') as f:
        assert len(make_reader(f).get_summary().schemas) == 1


def test_a_real_bags_schema_with_comments_is_the_typestores_layout(tmp_path: Path) -> None:
    """rosbag2 stores definitions with their comments, so no real bag's text equals the generated
    one: the layout decides. A Humble JointState (no hash) is Jazzy's layout, a Humble Range is not;
    a Jazzy schema with a comment added and its hash recorded is Jazzy's. Topics of the typestore's
    layout take serialized messages (a graph node publishing a topic the played bag also has)."""
    humble = bag_info(HUMBLE).topics
    with BagWriter(tmp_path / 'src') as bag:
        bag.write('/s', new_message('std_msgs/msg/String', data='x'), 1)
    own = bag_info(tmp_path / 'src').topics['/s'].schema
    assert own is not None
    commented = TopicSchema(own.name, own.encoding, b'# a comment, as rosbag2 keeps them\n' + own.data, own.type_hash)
    with BagWriter(tmp_path / 'copy') as bag:
        bag.add_topic('/joint_state', 'sensor_msgs/msg/JointState', schema=humble['/joint_state'].schema)
        bag.add_topic('/s', 'std_msgs/msg/String', schema=commented)
        bag.add_topic('/range', 'sensor_msgs/msg/Range', schema=humble['/range'].schema)
        bag.write('/joint_state', dict_to_joint_state({'j': 0.5}, 2), 2)
        bag.write('/s', new_message('std_msgs/msg/String', data='y'), 3)
        with pytest.raises(BagError, match="/range: declared with its source bag's definition"):
            bag.write('/range', new_message('sensor_msgs/msg/Range'), 4)
    got = {m.topic: m.decode() for m in open_bag(tmp_path / 'copy')}
    assert list(got['/joint_state'].position) == [0.5] and got['/s'].data == 'y'
