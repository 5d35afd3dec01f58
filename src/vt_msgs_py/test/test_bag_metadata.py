"""metadata.yaml and offered_qos_profiles: Jazzy's v9 out, every older form in, clear errors."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from rosbags.interfaces import QosDurability, QosHistory, QosReliability

from vt_msgs_py.bag import (
    BagMetadata,
    FileInformation,
    TopicMetadata,
    make_qos,
    metadata_to_yaml,
    qos_from_yaml,
    qos_to_yaml,
    read_metadata,
    write_metadata,
)
from vt_msgs_py.errors import BagError
from vt_msgs_py.testing import shared_data

DATA = shared_data('mcap')


def test_bag_metadata_reads_rosbag2_v8() -> None:
    meta = read_metadata(DATA / 'rosbag2_bag_with_topics_and_service_events')
    assert (meta.version, meta.storage_identifier, meta.message_count) == (8, 'mcap', 10)
    assert meta.starting_time_ns == 1699345836270074454 and meta.duration_ns == 70653944
    topics = {t.name: t for t in meta.topics}
    event = topics['/test_service1/_service_event']
    assert event.type == 'test_msgs/srv/BasicTypes_Event' and event.message_count == 4
    assert event.type_description_hash.startswith('RIHS01_5b9988a4')
    (qos,) = event.offered_qos_profiles  # v8: a string with integer policies
    assert (qos.history, qos.depth, qos.reliability) == (QosHistory.UNKNOWN, 0, QosReliability.RELIABLE)
    assert qos.durability == QosDurability.TRANSIENT_LOCAL and qos.deadline.nsec == 854775807
    assert meta.files[0] == FileInformation(
        'bag_with_topics_and_service_events.mcap', 1699345836270074454, 70653944, 10
    )
    assert meta.custom_data == {} and meta.ros_distro == ''


def test_bag_metadata_reads_rosbags_v5() -> None:
    meta = read_metadata(DATA / 'rosbags_rs_test_bag_mcap' / 'metadata.yaml')
    assert meta.version == 5 and meta.message_count == 188 and len(meta.topics) == 94
    assert all(t.offered_qos_profiles == () and t.type_description_hash == '' for t in meta.topics)
    assert meta.relative_file_paths == ('test_bag_mcap.mcap',)


def sample_metadata() -> BagMetadata:
    qos = (make_qos(reliability='best_effort', durability='transient_local', depth=1),)
    return BagMetadata(
        starting_time_ns=1_700_000_000_123_456_789,
        duration_ns=3_000_000_000,
        message_count=12,
        topics=(
            TopicMetadata('/vt/taxels', 'vt_msgs/msg/TaxelArray', 'cdr', qos, 'RIHS01_' + 'a' * 64, 10),
            TopicMetadata('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', message_count=2),
        ),
        relative_file_paths=('ep_0.mcap',),
        files=(FileInformation('ep_0.mcap', 1_700_000_000_123_456_789, 3_000_000_000, 12),),
        custom_data={'note': 'yes: a colon', 'empty': ''},
    )


def test_bag_metadata_v9_roundtrip(tmp_path: Path) -> None:
    meta = sample_metadata()
    write_metadata(meta, tmp_path)
    assert read_metadata(tmp_path) == meta
    text = (tmp_path / 'metadata.yaml').read_text()
    assert text.startswith('rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n')
    assert '        offered_qos_profiles:\n          - history: keep_last\n            depth: 1\n' in text
    assert '            reliability: best_effort\n            durability: transient_local\n' in text
    assert '        offered_qos_profiles: []\n' in text  # a topic without profiles
    assert text.endswith('  ros_distro: jazzy\n')
    assert yaml.safe_load(text)['rosbag2_bagfile_information']['custom_data'] == {
        'note': 'yes: a colon',
        'empty': '',
    }
    empty = BagMetadata(0, 0, 0, (), ('e_0.mcap',))
    assert '  custom_data: ~\n' in metadata_to_yaml(empty)


def test_bag_metadata_errors_name_the_field(tmp_path: Path) -> None:
    doc = yaml.safe_load(metadata_to_yaml(sample_metadata()))
    info = doc['rosbag2_bagfile_information']
    del info['topics_with_message_count'][1]['topic_metadata']['type']
    (tmp_path / 'metadata.yaml').write_text(yaml.safe_dump(doc))
    with pytest.raises(
        BagError, match=r'metadata\.yaml: .*topics_with_message_count\[1\]\.topic_metadata\.type: missing'
    ):
        read_metadata(tmp_path)
    info['topics_with_message_count'][1]['topic_metadata']['type'] = 'x/msg/Y'
    info['files'][0]['message_count'] = 'many'
    (tmp_path / 'metadata.yaml').write_text(yaml.safe_dump(doc))
    with pytest.raises(BagError, match=r"files\[0\]\.message_count: expected an integer >= 0, got 'many'"):
        read_metadata(tmp_path)
    info['files'][0]['message_count'] = 12
    info['version'] = 10
    (tmp_path / 'metadata.yaml').write_text(yaml.safe_dump(doc))
    with pytest.raises(BagError, match='version: 10 is newer than 9'):
        read_metadata(tmp_path)
    (tmp_path / 'metadata.yaml').write_text('rosbag2_bagfile_information: [unclosed')
    with pytest.raises(BagError, match='metadata.yaml: not YAML'):
        read_metadata(tmp_path)


def test_bag_qos_string_forms() -> None:
    profile = make_qos(reliability='best_effort', depth=7)
    text = qos_to_yaml([profile])
    assert text.startswith(
        '- history: keep_last\n  depth: 7\n  reliability: best_effort\n  durability: volatile\n'
    )
    assert text.endswith('avoid_ros_namespace_conventions: false')
    assert qos_from_yaml(text) == (profile,)
    # the integer form Humble/Iron wrote (rmw enum values)
    humble = (
        text.replace('keep_last', '1')
        .replace('best_effort', '2')
        .replace('volatile', '2')
        .replace('automatic', '1')
    )
    assert qos_from_yaml(humble) == (profile,)
    assert qos_to_yaml([]) == '' and qos_from_yaml('') == ()
    with pytest.raises(BagError, match='ch: offered_qos_profiles: not a list of QoS profiles'):
        qos_from_yaml('- history: keep_last', 'ch: offered_qos_profiles')
    with pytest.raises(ValueError, match="reliability: 'sometimes' is not one of"):
        make_qos(reliability='sometimes')
