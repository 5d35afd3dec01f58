"""rosbag2's ``metadata.yaml``: write version 9 exactly as Jazzy does, read versions 1 to 9.

Field names, nesting and order follow rosbag2's ``rosbag2_storage/src/rosbag2_storage/
metadata_io.cpp`` on Jazzy (``YAML::convert<BagMetadata>::encode``), checked against the real
version-8 file in ``shared/data/mcap/rosbag2_bag_with_topics_and_service_events``:

- ``version, storage_identifier, duration {nanoseconds}, starting_time {nanoseconds_since_epoch},
  message_count, topics_with_message_count, compression_format, compression_mode,
  relative_file_paths`` (all versions), ``files`` (>= 5), ``custom_data`` (>= 6, ``~`` when empty),
  ``ros_distro`` (>= 8);
- each topic: ``topic_metadata {name, type, serialization_format, offered_qos_profiles,
  type_description_hash}`` and ``message_count``; ``type_description_hash`` exists from 8 on;
- version 9 (Jazzy) changed ``offered_qos_profiles`` from an embedded YAML string with integer
  policies into a YAML list with string policies (``metadata_io.cpp`` encodes it with
  ``YAML::convert<std::vector<rclcpp::QoS>>::encode(profiles, version)`` for ``version >= 9``).

The layout (two-space indents, sequences indented under their key, ``""`` and ``~``) is
yaml-cpp's, which rosbag2 uses to emit the file.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from rosbags.interfaces import Qos

from vt_msgs_py.bag.qos import dump_yaml, qos_from_yaml, qos_to_list
from vt_msgs_py.errors import BagError

METADATA_FILE = 'metadata.yaml'
METADATA_VERSION = 9
ROS_DISTRO = 'jazzy'
_ROOT = 'rosbag2_bagfile_information'


@dataclass(frozen=True)
class TopicMetadata:
    """One ``topics_with_message_count`` entry."""

    name: str
    type: str
    serialization_format: str = 'cdr'
    offered_qos_profiles: tuple[Qos, ...] = ()
    type_description_hash: str = ''
    message_count: int = 0


@dataclass(frozen=True)
class FileInformation:
    """One ``files`` entry: a storage file of the bag and the span of its messages.

    :ivar starting_time_ns: log time of its first message, int nanoseconds since the epoch.
    :ivar duration_ns: last minus first log time, int nanoseconds.
    """

    path: str
    starting_time_ns: int
    duration_ns: int
    message_count: int


@dataclass(frozen=True)
class BagMetadata:
    """The content of ``metadata.yaml`` (stamps are int nanoseconds since the epoch)."""

    starting_time_ns: int
    duration_ns: int
    message_count: int
    topics: tuple[TopicMetadata, ...]
    relative_file_paths: tuple[str, ...]
    files: tuple[FileInformation, ...] = ()
    custom_data: dict[str, str] = field(default_factory=dict)
    version: int = METADATA_VERSION
    storage_identifier: str = 'mcap'
    compression_format: str = ''
    compression_mode: str = ''
    ros_distro: str = ROS_DISTRO


def metadata_to_dict(meta: BagMetadata) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping, keys in rosbag2's order (version 9 form)."""
    return {
        'version': meta.version,
        'storage_identifier': meta.storage_identifier,
        'duration': {'nanoseconds': meta.duration_ns},
        'starting_time': {'nanoseconds_since_epoch': meta.starting_time_ns},
        'message_count': meta.message_count,
        'topics_with_message_count': [
            {
                'topic_metadata': {
                    'name': t.name,
                    'type': t.type,
                    'serialization_format': t.serialization_format,
                    'offered_qos_profiles': qos_to_list(t.offered_qos_profiles),
                    'type_description_hash': t.type_description_hash,
                },
                'message_count': t.message_count,
            }
            for t in meta.topics
        ],
        'compression_format': meta.compression_format,
        'compression_mode': meta.compression_mode,
        'relative_file_paths': list(meta.relative_file_paths),
        'files': [
            {
                'path': f.path,
                'starting_time': {'nanoseconds_since_epoch': f.starting_time_ns},
                'duration': {'nanoseconds': f.duration_ns},
                'message_count': f.message_count,
            }
            for f in meta.files
        ],
        'custom_data': dict(meta.custom_data) or None,
        'ros_distro': meta.ros_distro,
    }


def metadata_to_yaml(meta: BagMetadata) -> str:
    """The full text of ``metadata.yaml``."""
    return dump_yaml({_ROOT: metadata_to_dict(meta)})


def write_metadata(meta: BagMetadata, folder: str | os.PathLike[str]) -> Path:
    """Write ``folder/metadata.yaml`` atomically (temporary file, fsync, rename).

    A crash while writing leaves either no metadata file or the complete one, never half of it:
    a reader of a crashed recording then globs the ``.mcap`` files instead.

    :return: the path written.
    """
    path = Path(folder) / METADATA_FILE
    tmp = path.with_name(f'.{METADATA_FILE}.tmp')
    with open(tmp, 'w', encoding='utf-8') as out:
        out.write(metadata_to_yaml(meta))
        out.flush()
        os.fsync(out.fileno())
    os.replace(tmp, path)
    return path


#: libyaml's safe loader when PyYAML was built with it (every wheel is): ~10x PyYAML's Python one
_SAFE_LOADER = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)


def read_metadata(path: str | os.PathLike[str]) -> BagMetadata:
    """Parse a ``metadata.yaml`` of any version rosbag2 or rosbags wrote (1 to 9).

    :param path: the file, or the bag folder holding it.
    :raises BagError: not YAML, a required field missing or of the wrong type (named with its path
        inside the file), or a version newer than 9.
    """
    path = Path(path)
    if path.is_dir():
        path = path / METADATA_FILE
    try:
        doc = yaml.load(path.read_text(encoding='utf-8'), Loader=_SAFE_LOADER)
    except (OSError, UnicodeDecodeError) as exc:
        raise BagError(f'{path}: cannot read: {exc}') from None
    except yaml.YAMLError as exc:
        raise BagError(f'{path}: not YAML: {exc}') from None
    return metadata_from_dict(doc, str(path))


def metadata_from_dict(doc: Any, source: str) -> BagMetadata:
    """Validate a parsed ``metadata.yaml`` document (see :func:`read_metadata`)."""
    f = _Fields(source)
    info = f.mapping(doc, '').get(_ROOT)
    info = f.mapping(info, _ROOT)
    version = f.integer(info, _ROOT, 'version')
    if version > METADATA_VERSION:
        raise BagError(f'{source}: {_ROOT}.version: {version} is newer than 9, the last this reader knows')
    topics = []
    for i, entry in enumerate(f.sequence(info, _ROOT, 'topics_with_message_count', default=[])):
        where = f'{_ROOT}.topics_with_message_count[{i}]'
        tm = f.mapping(f.mapping(entry, where).get('topic_metadata'), f'{where}.topic_metadata')
        twhere = f'{where}.topic_metadata'
        qos = tm.get('offered_qos_profiles', '')
        topics.append(
            TopicMetadata(
                name=f.string(tm, twhere, 'name'),
                type=f.string(tm, twhere, 'type'),
                serialization_format=f.string(tm, twhere, 'serialization_format', default='cdr'),
                offered_qos_profiles=qos_from_yaml(qos, f'{source}: {twhere}.offered_qos_profiles'),
                type_description_hash=f.string(tm, twhere, 'type_description_hash', default=''),
                message_count=f.integer(entry, where, 'message_count', default=0),
            )
        )
    files = []
    for i, entry in enumerate(f.sequence(info, _ROOT, 'files', default=[])):
        where = f'{_ROOT}.files[{i}]'
        entry = f.mapping(entry, where)
        files.append(
            FileInformation(
                path=f.string(entry, where, 'path'),
                starting_time_ns=f.integer(
                    f.mapping(entry.get('starting_time'), f'{where}.starting_time'),
                    f'{where}.starting_time',
                    'nanoseconds_since_epoch',
                ),
                duration_ns=f.integer(
                    f.mapping(entry.get('duration'), f'{where}.duration'), f'{where}.duration', 'nanoseconds'
                ),
                message_count=f.integer(entry, where, 'message_count', default=0),
            )
        )
    custom = info.get('custom_data') or {}
    if not isinstance(custom, dict):
        raise BagError(f'{source}: {_ROOT}.custom_data: expected a mapping, got {custom!r}')
    starting = f.mapping(info.get('starting_time'), f'{_ROOT}.starting_time')
    duration = f.mapping(info.get('duration'), f'{_ROOT}.duration')
    return BagMetadata(
        starting_time_ns=f.integer(starting, f'{_ROOT}.starting_time', 'nanoseconds_since_epoch'),
        duration_ns=f.integer(duration, f'{_ROOT}.duration', 'nanoseconds'),
        message_count=f.integer(info, _ROOT, 'message_count', default=0),
        topics=tuple(topics),
        relative_file_paths=f.strings(info, _ROOT, 'relative_file_paths'),
        files=tuple(files),
        custom_data={str(k): str(v) for k, v in custom.items()},
        version=version,
        storage_identifier=f.string(info, _ROOT, 'storage_identifier', default='sqlite3'),
        compression_format=f.string(info, _ROOT, 'compression_format', default=''),
        compression_mode=f.string(info, _ROOT, 'compression_mode', default=''),
        ros_distro=f.string(info, _ROOT, 'ros_distro', default=''),
    )


_MISSING = object()


class _Fields:
    """Typed field access that fails with the file and the field's path inside it."""

    def __init__(self, source: str) -> None:
        self.source = source

    def _fail(self, where: str, problem: str) -> BagError:
        return BagError(f'{self.source}: {where}: {problem}' if where else f'{self.source}: {problem}')

    def mapping(self, value: Any, where: str) -> dict[str, Any]:
        if not isinstance(value, dict):
            problem = 'missing' if value is None else f'expected a mapping, got {value!r}'
            raise self._fail(where or 'document', problem)
        return value

    def _get(self, node: dict[str, Any], where: str, key: str, default: Any) -> Any:
        value = node.get(key, _MISSING)
        if value is _MISSING or value is None:
            if default is _MISSING:
                raise self._fail(f'{where}.{key}', 'missing')
            return default
        return value

    def integer(self, node: dict[str, Any], where: str, key: str, default: Any = _MISSING) -> int:
        value = self._get(node, where, key, default)
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise self._fail(f'{where}.{key}', f'expected an integer >= 0, got {value!r}')
        return value

    def string(self, node: dict[str, Any], where: str, key: str, default: Any = _MISSING) -> str:
        value = self._get(node, where, key, default)
        if not isinstance(value, str):
            raise self._fail(f'{where}.{key}', f'expected a string, got {value!r}')
        return value

    def strings(self, node: dict[str, Any], where: str, key: str) -> tuple[str, ...]:
        items = self.sequence(node, where, key)
        for i, item in enumerate(items):
            if not isinstance(item, str):
                raise self._fail(f'{where}.{key}[{i}]', f'expected a string, got {item!r}')
        return tuple(items)

    def sequence(self, node: dict[str, Any], where: str, key: str, default: Any = _MISSING) -> list[Any]:
        value = self._get(node, where, key, default)
        if not isinstance(value, list):
            raise self._fail(f'{where}.{key}', f'expected a list, got {value!r}')
        return value
