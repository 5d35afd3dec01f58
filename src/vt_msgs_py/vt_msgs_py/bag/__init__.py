"""MCAP recordings in rosbag2 layout, without ROS: a streaming reader and a crash-safe writer.

Reading (:func:`open_bag`, :func:`bag_info`, :func:`bag_topics`) accepts a rosbag2 folder, a
bare ``.mcap`` or a binary stream and yields :class:`BagMessage` tuples in log-time order in
constant memory; a recording cut short by a crash reads up to its last complete chunk with one
:class:`BagTruncatedWarning`. Writing (:class:`BagWriter`) produces a rosbag2 folder
(``metadata.yaml`` version 9 + ``.mcap``) exactly as Jazzy's recorder lays it out;
:class:`BackgroundBagWriter` does the same from a thread of its own, for live recorders.
"""

from vt_msgs_py.bag.background import BackgroundBagWriter
from vt_msgs_py.bag.damage import BagCorruptChunkWarning, BagSummaryWarning, ReadStats
from vt_msgs_py.bag.message import BagMessage, ForeignBagMessage, decode_message
from vt_msgs_py.bag.metadata import (
    METADATA_FILE,
    BagMetadata,
    FileInformation,
    TopicMetadata,
    metadata_to_yaml,
    read_metadata,
    write_metadata,
)
from vt_msgs_py.bag.qos import default_qos, make_qos, qos_from_yaml, qos_to_list, qos_to_yaml
from vt_msgs_py.bag.reader import BagInfo, TopicInfo, bag_info, bag_topics, open_bag
from vt_msgs_py.bag.records import DEFAULT_RECORD_SIZE_LIMIT, BagTruncatedWarning, BagWarning
from vt_msgs_py.bag.schema import TopicSchema
from vt_msgs_py.bag.writer import DEFAULT_CHUNK_SIZE, BagWriter

__all__ = [
    'DEFAULT_CHUNK_SIZE',
    'DEFAULT_RECORD_SIZE_LIMIT',
    'METADATA_FILE',
    'BackgroundBagWriter',
    'BagCorruptChunkWarning',
    'BagInfo',
    'BagMessage',
    'BagMetadata',
    'BagSummaryWarning',
    'BagTruncatedWarning',
    'BagWarning',
    'BagWriter',
    'FileInformation',
    'ForeignBagMessage',
    'ReadStats',
    'TopicInfo',
    'TopicMetadata',
    'TopicSchema',
    'bag_info',
    'bag_topics',
    'decode_message',
    'default_qos',
    'make_qos',
    'metadata_to_yaml',
    'open_bag',
    'qos_from_yaml',
    'qos_to_list',
    'qos_to_yaml',
    'read_metadata',
    'write_metadata',
]
