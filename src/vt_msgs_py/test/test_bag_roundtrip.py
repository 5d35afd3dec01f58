"""Bags we write are read back by us, by rosbags (AnyReader and its rosbag2 Reader) and by
mcap-ros2-support, without registering a single type in the other readers."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader as Rosbag2Reader

from vt_msgs_py.bag import (
    BagWriter,
    FileInformation,
    bag_info,
    bag_topics,
    make_qos,
    open_bag,
    read_metadata,
    write_metadata,
)
from vt_msgs_py.bag.metadata import BagMetadata
from vt_msgs_py.convert import numpy_to_image
from vt_msgs_py.errors import BagError
from vt_msgs_py.typestore import msg_class, serialize, typestore

T0 = 1_700_000_000_000_000_000
TOPICS = {
    '/camera/color/image_raw': 'sensor_msgs/msg/Image',
    '/camera/color/camera_info': 'sensor_msgs/msg/CameraInfo',
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/vt/taxels': 'vt_msgs/msg/TaxelArray',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
}


def header(t_ns: int, frame: str = '') -> object:
    return msg_class('std_msgs/msg/Header')(
        stamp=msg_class('builtin_interfaces/msg/Time')(sec=t_ns // 10**9, nanosec=t_ns % 10**9),
        frame_id=frame,
    )


def image(t_ns: int, i: int) -> object:
    data = (np.arange(8 * 6 * 3, dtype=np.uint16) * (i + 1) % 256).astype(np.uint8)
    return msg_class('sensor_msgs/msg/Image')(
        header=header(t_ns, 'cam'), height=6, width=8, encoding='rgb8', is_bigendian=0, step=24, data=data
    )


def camera_info(t_ns: int) -> object:
    k = np.array([616.8, 0, 321.8, 0, 616.6, 239.9, 0, 0, 1], dtype=np.float64)
    roi = msg_class('sensor_msgs/msg/RegionOfInterest')(
        x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
    )
    return msg_class('sensor_msgs/msg/CameraInfo')(
        header=header(t_ns, 'cam'), height=480, width=640, distortion_model='plumb_bob',
        d=np.zeros(5), k=k, r=np.eye(3).ravel(), p=np.hstack([k.reshape(3, 3), np.zeros((3, 1))]).ravel(),
        binning_x=0, binning_y=0, roi=roi,
    )  # fmt: skip


def joint_state(t_ns: int, i: int) -> object:
    return msg_class('sensor_msgs/msg/JointState')(
        header=header(t_ns), name=[f'joint{j}' for j in range(1, 8)],
        position=np.linspace(0, 1, 7) + i * 1e-3, velocity=np.zeros(7), effort=np.zeros(0),
    )  # fmt: skip


def taxels(t_ns: int, i: int) -> object:
    cls = {n: msg_class(f'geometry_msgs/msg/{n}') for n in ('Vector3', 'Wrench', 'WrenchStamped')}
    items = [
        cls['WrenchStamped'](
            header=header(t_ns, f'{pad}_pad'),
            wrench=cls['Wrench'](
                force=cls['Vector3'](x=float(i), y=float(k), z=-1.5),
                torque=cls['Vector3'](x=0.0, y=0.0, z=0.0),
            ),
        )
        for pad in ('left', 'right')
        for k in range(9)
    ]
    return msg_class('vt_msgs/msg/TaxelArray')(
        header=header(t_ns), pads=['left', 'right'], taxels_per_pad=9, normalized=False, taxels=items
    )


def diagnostics(t_ns: int, i: int) -> object:
    kv = msg_class('diagnostic_msgs/msg/KeyValue')(key='frames', value=str(i))
    status = msg_class('diagnostic_msgs/msg/DiagnosticStatus')(
        level=1, name='overlay', message='stale joint_states', hardware_id='', values=[kv]
    )
    return msg_class('diagnostic_msgs/msg/DiagnosticArray')(header=header(t_ns), status=[status])


def build(folder: Path, seconds: float = 2.5, **kwargs: object) -> dict[str, list[tuple[int, bytes]]]:
    """Write the five types at camera-like rates; return, per topic, (log time, CDR) in write order."""
    written: dict[str, list[tuple[int, bytes]]] = {t: [] for t in TOPICS}
    makers = {
        '/camera/color/image_raw': (15, image),
        '/camera/color/camera_info': (15, lambda t, i: camera_info(t)),
        '/joint_states': (100, joint_state),
        '/vt/taxels': (50, taxels),
        '/diagnostics': (1, diagnostics),
    }
    events = []
    for topic, (rate, make) in makers.items():
        for i in range(int(seconds * rate)):
            events.append((T0 + round(i * 1e9 / rate), topic, i, make))
    events.sort(key=lambda e: e[:2])
    with BagWriter(folder, custom_data={'episode': '7'}, **kwargs) as bag:
        bag.add_topic('/joint_states', TOPICS['/joint_states'], make_qos(reliability='best_effort', depth=10))
        for t, topic, i, make in events:
            msg = make(t, i)
            bag.write(topic, msg, t, publish_time_ns=t - 1000)
            written[topic].append((t, serialize(msg)))
        bag.set_custom_data('operator', 'test')
    return written


@pytest.fixture(scope='module')
def sample(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, list[tuple[int, bytes]]]]:
    folder = tmp_path_factory.mktemp('bags') / 'episode'
    return folder, build(folder, chunk_size=64 * 1024)


def test_bag_layout_is_rosbag2(sample: tuple[Path, dict]) -> None:
    folder, _ = sample
    assert sorted(p.name for p in folder.iterdir()) == ['episode_0.mcap', 'metadata.yaml']


def test_bag_our_reader_returns_every_message_in_log_time_order(sample: tuple[Path, dict]) -> None:
    folder, written = sample
    got: dict[str, list[tuple[int, bytes]]] = {t: [] for t in TOPICS}
    times = []
    for msg in open_bag(folder):
        assert msg.msgtype == TOPICS[msg.topic]
        assert msg.publish_time_ns == msg.log_time_ns - 1000
        got[msg.topic].append((msg.log_time_ns, msg.data))
        times.append(msg.log_time_ns)
        decoded = msg.decode()
        assert decoded.__msgtype__ == msg.msgtype
    assert times == sorted(times)
    assert got == written
    first = next(open_bag(folder, topics=['/vt/taxels'])).decode()
    assert first.pads == ['left', 'right'] and len(first.taxels) == 18
    assert first.taxels[9].header.frame_id == 'right_pad' and first.taxels[3].wrench.force.y == 3.0


def test_bag_topic_filter(sample: tuple[Path, dict]) -> None:
    folder, written = sample
    wanted = {'/joint_states', '/diagnostics'}
    got = [(m.topic, m.log_time_ns) for m in open_bag(folder, topics=wanted)]
    expected = sorted(((t, ts) for t in wanted for ts, _ in written[t]), key=lambda e: (e[1], e[0]))
    assert sorted(got, key=lambda e: (e[1], e[0])) == expected
    assert [m.topic for m in open_bag(folder, topics='/diagnostics')] == ['/diagnostics'] * 2
    assert list(open_bag(folder, topics=['/not/recorded'])) == []


def test_bag_anyreader_default_typestore_reads_types_from_the_file(sample: tuple[Path, dict]) -> None:
    folder, written = sample
    with AnyReader([folder]) as reader:  # no default_typestore, nothing registered
        assert {c.topic: c.msgtype for c in reader.connections} == TOPICS
        counts = {t: 0 for t in TOPICS}
        for connection, timestamp, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            assert bytes(raw) == written[connection.topic][counts[connection.topic]][1]
            assert timestamp == written[connection.topic][counts[connection.topic]][0]
            counts[connection.topic] += 1
            if connection.msgtype == 'vt_msgs/msg/TaxelArray':
                assert msg.taxels_per_pad == 9 and msg.taxels[17].header.frame_id == 'right_pad'
        assert counts == {t: len(v) for t, v in written.items()}
        assert 'vt_msgs/msg/TaxelArray' in reader.typestore.fielddefs


def test_bag_rosbags_rosbag2_reader_opens_the_folder(sample: tuple[Path, dict]) -> None:
    folder, written = sample
    with Rosbag2Reader(folder) as reader:
        assert reader.message_count == sum(len(v) for v in written.values())
        assert {c.topic: c.msgtype for c in reader.connections} == TOPICS
        js = next(c for c in reader.connections if c.topic == '/joint_states')
        (qos,) = js.ext.offered_qos_profiles
        assert qos.reliability.name == 'BEST_EFFORT' and qos.depth == 10
        assert reader.ros_distro == 'jazzy'
        assert sum(1 for _ in reader.messages()) == reader.message_count


def test_bag_mcap_ros2_support_decodes_without_registration(sample: tuple[Path, dict]) -> None:
    folder, written = sample
    with open(folder / 'episode_0.mcap', 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        counts = {t: 0 for t in TOPICS}
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            assert channel.message_encoding == 'cdr' and schema.encoding == 'ros2msg'
            assert message.data == written[channel.topic][counts[channel.topic]][1]
            counts[channel.topic] += 1
            if channel.topic == '/camera/color/camera_info':
                assert list(decoded.k)[0] == 616.8 and decoded.distortion_model == 'plumb_bob'
            if channel.topic == '/diagnostics':
                assert decoded.status[0].values[0].key == 'frames'
        assert counts == {t: len(v) for t, v in written.items()}


def test_bag_mcap_records_match_rosbag2(sample: tuple[Path, dict]) -> None:
    folder, written = sample
    store = typestore()
    with open(folder / 'episode_0.mcap', 'rb') as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == sum(len(v) for v in written.values())
    assert len(summary.chunk_indexes) == summary.statistics.chunk_count > 3
    assert all(c.compression == 'zstd' and c.message_index_offsets for c in summary.chunk_indexes)
    for schema in summary.schemas.values():
        assert schema.encoding == 'ros2msg'
        assert schema.data.decode() == store.generate_msgdef(schema.name, ros_version=2)[0]
    image_schema = next(
        s for s in summary.schemas.values() if s.name == 'sensor_msgs/msg/Image'
    ).data.decode()
    assert image_schema.startswith('std_msgs/Header header\n')
    assert '\n' + '=' * 80 + '\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n' in image_schema
    for channel in summary.channels.values():
        msgtype = summary.schemas[channel.schema_id].name
        assert channel.metadata['topic_type_hash'] == store.hash_rihs01(msgtype)
        qos = yaml.safe_load(channel.metadata['offered_qos_profiles'])
        assert qos[0]['durability'] == 'volatile' and qos[0]['deadline'] == {
            'sec': 9223372036,
            'nsec': 854775807,
        }
        assert qos[0]['reliability'] == ('best_effort' if channel.topic == '/joint_states' else 'reliable')
    # a chunk never spans a second of log time or (much) more than chunk_size bytes
    for index in summary.chunk_indexes:
        assert index.message_end_time - index.message_start_time < 10**9
    assert summary.channels[1].metadata['topic_type_hash'].startswith('RIHS01_')


def test_bag_metadata_yaml_is_jazzy_v9(sample: tuple[Path, dict]) -> None:
    folder, written = sample
    doc = yaml.safe_load((folder / 'metadata.yaml').read_text())
    info = doc['rosbag2_bagfile_information']
    assert list(info) == [
        'version', 'storage_identifier', 'duration', 'starting_time', 'message_count',
        'topics_with_message_count',
        'compression_format', 'compression_mode', 'relative_file_paths', 'files', 'custom_data', 'ros_distro',
    ]  # fmt: skip
    total = sum(len(v) for v in written.values())
    first = min(t for v in written.values() for t, _ in v)
    last = max(t for v in written.values() for t, _ in v)
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap' and info['ros_distro'] == 'jazzy'
    assert info['duration'] == {'nanoseconds': last - first}
    assert info['starting_time'] == {'nanoseconds_since_epoch': first}
    assert info['message_count'] == total
    assert info['compression_format'] == '' and info['compression_mode'] == ''
    assert info['relative_file_paths'] == ['episode_0.mcap']
    assert info['files'] == [
        {'path': 'episode_0.mcap', 'starting_time': {'nanoseconds_since_epoch': first},
         'duration': {'nanoseconds': last - first}, 'message_count': total}
    ]  # fmt: skip
    assert info['custom_data'] == {'episode': '7', 'operator': 'test'}
    store = typestore()
    for entry in info['topics_with_message_count']:
        tm = entry['topic_metadata']
        assert list(tm) == [
            'name',
            'type',
            'serialization_format',
            'offered_qos_profiles',
            'type_description_hash',
        ]
        assert tm['type'] == TOPICS[tm['name']] and tm['serialization_format'] == 'cdr'
        assert tm['type_description_hash'] == store.hash_rihs01(tm['type'])
        assert entry['message_count'] == len(written[tm['name']])
        (qos,) = tm['offered_qos_profiles']  # a YAML list in v9, not a string
        assert list(qos) == [
            'history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan', 'liveliness',
            'liveliness_lease_duration', 'avoid_ros_namespace_conventions',
        ]  # fmt: skip
        assert qos['history'] == 'keep_last' and qos['liveliness'] == 'automatic'
        assert qos['avoid_ros_namespace_conventions'] is False
        assert qos['lifespan'] == {'sec': 9223372036, 'nsec': 854775807}
    text = (folder / 'metadata.yaml').read_text()
    assert '\n  topics_with_message_count:\n    - topic_metadata:\n        name: ' in text  # yaml-cpp layout
    assert '  compression_format: ""\n' in text
    parsed = read_metadata(folder)
    assert parsed.message_count == total
    assert {t.name: t.offered_qos_profiles[0].depth for t in parsed.topics}['/joint_states'] == 10


def test_bag_info_and_topics(sample: tuple[Path, dict]) -> None:
    folder, written = sample
    info = bag_info(folder)
    first = min(t for v in written.values() for t, _ in v)
    last = max(t for v in written.values() for t, _ in v)
    assert (info.start_ns, info.end_ns, info.duration_ns) == (first, last, last - first)
    assert info.message_count == sum(len(v) for v in written.values())
    assert info.custom_data == {'episode': '7', 'operator': 'test'}
    assert {t: (i.msgtype, i.count) for t, i in info.topics.items()} == {
        t: (TOPICS[t], len(v)) for t, v in written.items()
    }
    assert bag_topics(folder)['/joint_states'].qos[0].reliability.name == 'BEST_EFFORT'
    # the bare file carries custom_data in its embedded rosbag2 metadata record
    assert bag_info(folder / 'episode_0.mcap').custom_data == {'episode': '7', 'operator': 'test'}


def test_bag_write_raw_copies_bytes_untouched(sample: tuple[Path, dict], tmp_path: Path) -> None:
    folder, _ = sample
    source = list(open_bag(folder))
    with BagWriter(tmp_path / 'copy') as out:
        for msg in source:
            out.write_raw(msg.topic, msg.msgtype, msg.data, msg.log_time_ns, msg.publish_time_ns)
    assert list(open_bag(tmp_path / 'copy')) == source


def test_bag_write_raw_of_a_reused_buffer_keeps_each_message(tmp_path: Path) -> None:
    """A replay draws every frame into one bytearray: each write must keep the bytes of its moment."""
    buffer = bytearray(b'\x00\x01\x00\x00' + bytes(64))
    view_source = bytearray(b'\x00\x01\x00\x00' + bytes(range(16)))
    with BagWriter(tmp_path / 'bag') as out:
        for i in range(3):
            buffer[4:] = bytes([i]) * 64
            out.write_raw('/blob', 'std_msgs/msg/ByteMultiArray', buffer, T0 + i)
        out.write_raw('/blob', 'std_msgs/msg/ByteMultiArray', memoryview(view_source), T0 + 3)
        buffer[4:] = bytes([9]) * 64
        view_source[4:] = bytes(16)
    got = [m.data for m in open_bag(tmp_path / 'bag')]
    assert got[:3] == [b'\x00\x01\x00\x00' + bytes([i]) * 64 for i in range(3)]
    assert got[3] == b'\x00\x01\x00\x00' + bytes(range(16))


def test_bag_hd_frame_and_its_overlay_share_a_chunk_every_reader_opens(tmp_path: Path) -> None:
    """A 1280x720 frame and its overlay in one chunk: the overlay costs only what differs (zstd
    window of 2**23, past the default), and rosbags, mcap and mcap-ros2-support read it back."""
    frame = np.random.default_rng(2).integers(0, 255, (720, 1280, 3), dtype=np.uint8)
    overlay = frame.copy()
    overlay[300:310, 200:600] = (0, 255, 255)
    images = [numpy_to_image(frame, 'rgb8', T0, 'external'), numpy_to_image(overlay, 'rgb8', T0, 'external')]
    topics = ['/camera/color/image_raw', '/camera/color/image_overlay']
    with BagWriter(tmp_path / 'hd', chunk_size=8 << 20) as out:
        for topic, image in zip(topics, images, strict=True):
            out.write(topic, image, T0 + 1)
    assert (tmp_path / 'hd' / 'hd_0.mcap').stat().st_size < 1.02 * frame.nbytes
    expected = [serialize(image) for image in images]
    assert [m.data for m in open_bag(tmp_path / 'hd')] == expected
    with AnyReader([tmp_path / 'hd']) as reader:
        assert [bytes(raw) for _, _, raw in reader.messages()] == expected
    with open(tmp_path / 'hd' / 'hd_0.mcap', 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()], validate_crcs=True)
        decoded = [(c.topic, bytes(d.data)) for _, c, _, d in reader.iter_decoded_messages()]
    assert decoded == [(topic, image.tobytes()) for topic, image in zip(topics, (frame, overlay), strict=True)]


def test_bag_writer_refuses_existing_folder_and_bad_input(tmp_path: Path) -> None:
    (tmp_path / 'full').mkdir()
    (tmp_path / 'full' / 'x.txt').write_text('x')
    with pytest.raises(BagError, match='full: exists and is not an empty folder'):
        BagWriter(tmp_path / 'full')
    (tmp_path / 'empty').mkdir()
    with BagWriter(tmp_path / 'empty') as bag:
        bag.write('/diagnostics', diagnostics(T0, 0), T0)
        with pytest.raises(
            BagError, match="'/diagnostics' is diagnostic_msgs/msg/DiagnosticArray, cannot also"
        ):
            bag.write('/diagnostics', joint_state(T0, 0), T0)
        with pytest.raises(BagError, match="type 'nope/msg/Nope' is not in the typestore"):
            bag.write_raw('/x', 'nope/msg/Nope', b'\x00\x01\x00\x00', T0)
        with pytest.raises(ValueError, match='log_time_ns must be an int of nanoseconds'):
            bag.write('/diagnostics', diagnostics(T0, 0), 1.5)
        with pytest.raises(BagError, match='cannot serialize as sensor_msgs/msg/Image'):
            bag.write('/img', diagnostics(T0, 0), T0, msgtype='sensor_msgs/msg/Image')
    bag.finish()  # idempotent
    with pytest.raises(BagError, match='the bag is finished'):
        bag.write('/diagnostics', diagnostics(T0, 0), T0)
    assert [m.topic for m in open_bag(tmp_path / 'empty')] == ['/diagnostics']
    with pytest.raises(ValueError, match='compression'):
        BagWriter(tmp_path / 'new', compression='bz2')


def test_bag_writer_finishes_on_exception(tmp_path: Path) -> None:
    with pytest.raises(RuntimeError, match='boom'), BagWriter(tmp_path / 'b') as bag:
        bag.write('/diagnostics', diagnostics(T0, 0), T0)
        raise RuntimeError('boom')
    assert read_metadata(tmp_path / 'b').message_count == 1
    assert [m.log_time_ns for m in open_bag(tmp_path / 'b')] == [T0]


def test_bag_empty_bag(tmp_path: Path) -> None:
    with BagWriter(tmp_path / 'empty', compression='none') as bag:
        bag.add_topic('/vt/taxels', 'vt_msgs/msg/TaxelArray')
    assert list(open_bag(tmp_path / 'empty')) == []
    info = bag_info(tmp_path / 'empty')
    assert (info.message_count, info.start_ns, info.duration_ns) == (0, 0, 0)
    assert info.topics['/vt/taxels'].count == 0


@pytest.mark.parametrize('with_metadata', [True, False])
def test_bag_folder_with_split_files_is_merged_in_log_time_order(tmp_path: Path, with_metadata: bool) -> None:
    """Two files of one folder (rosbag2 splits) interleave by log time; ties go to the earlier file."""
    for part, offset in (('a', 0), ('b', 5)):
        with BagWriter(tmp_path / part, max_chunk_duration_s=0.05) as bag:
            for i in range(40):
                t = T0 + (i * 10 + offset) * 10**6 if i != 20 else T0 + 200 * 10**6
                bag.write('/diagnostics' if part == 'a' else '/joint_states',
                          diagnostics(t, i) if part == 'a' else joint_state(t, i), t)  # fmt: skip
    bag = tmp_path / 'split'
    bag.mkdir()
    shutil.move(tmp_path / 'a' / 'a_0.mcap', bag / 'split_0.mcap')
    shutil.move(tmp_path / 'b' / 'b_0.mcap', bag / 'split_1.mcap')
    if with_metadata:
        a, b = read_metadata(tmp_path / 'a'), read_metadata(tmp_path / 'b')
        files = (
            FileInformation('split_0.mcap', a.starting_time_ns, a.duration_ns, a.message_count),
            FileInformation('split_1.mcap', b.starting_time_ns, b.duration_ns, b.message_count),
        )
        write_metadata(
            BagMetadata(a.starting_time_ns, b.starting_time_ns + b.duration_ns - a.starting_time_ns, 80,
                        a.topics + b.topics, ('split_0.mcap', 'split_1.mcap'), files),
            bag,
        )  # fmt: skip
    got = [(m.log_time_ns, m.topic) for m in open_bag(bag)]
    assert len(got) == 80
    assert got == sorted(got, key=lambda e: e[0])
    tie = [topic for t, topic in got if t == T0 + 200 * 10**6]
    assert tie == ['/diagnostics', '/joint_states']
    assert bag_info(bag).message_count == 80
