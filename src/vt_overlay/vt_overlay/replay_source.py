"""What a recording is drawn from after the fact: its taxel topic and normalization, and the robot model.

Post-hoc overlays must be the same frames whoever draws them (``vt-overlay replay``,
``vt-overlay tune-lambda``, the dataset exporter of vt_dataset), so the choice of taxel source
is made here, once: the rig's normalized ``taxel_topic`` when the recording has it and no
explicit scale is given; otherwise ``<topic>/raw``, normalized as the driver does
(:class:`~vt_overlay.normalize.Normalizer`) with the scale file (``--scale``, else the rig's
``sensor.scale_file``; read by :func:`vt_msgs_py.scale_file.load_scale`) and a baseline of the
first ``baseline_samples`` raw samples (never drawn); a recording with no taxels at all is drawn
with position markers only, and one with only raw taxels and no scale file anywhere is refused.
A recording that holds none of the rig's cameras is refused too, naming the image topics it has
(a rig written for other topic names would otherwise give a copy with nothing drawn), and every
other rig topic it lacks is warned of. Each camera's message type is the recording's
(:func:`recorded_cameras`), so a CompressedImage topic outside image_transport naming
(``/compressed_image``) is drawn as one.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Collection, Mapping
from pathlib import Path

import numpy as np

from vt_msgs_py.bag import TopicInfo
from vt_msgs_py.errors import ConfigError
from vt_msgs_py.scale_file import load_scale
from vt_overlay.kinematics import RobotModel
from vt_overlay.normalize import Normalizer
from vt_overlay.rig import Rig

_log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class TaxelSource:
    """Which taxel topic a recording is drawn from and how it is normalized (picklable, per recording).

    :param topic: the topic read, ``None`` when the recording has no taxels (markers only).
    :param scale: (P, N, 3) microtesla per unit in rig pad order when ``topic`` is raw, else ``None``.
    :param pads: pad names of ``scale``.
    :param baseline_samples: raw samples averaged into the baseline first (not drawn).
    """

    topic: str | None
    scale: np.ndarray | None = None
    pads: tuple[str, ...] = ()
    baseline_samples: int = 0

    def normalizer(self) -> Normalizer | None:
        """A fresh :class:`Normalizer` (its baseline is per pass over a recording), ``None`` if normalized."""
        if self.scale is None:
            return None
        return Normalizer(self.scale, list(self.pads), self.baseline_samples)


def taxel_source(rig: Rig, topics: Collection[str], source: str, scale: str | Path | None = None,
                 baseline_samples: int = 0, taxel_topic: str | None = None) -> TaxelSource:
    """The taxel source of a recording holding ``topics`` (the rule in the module docstring).

    :param source: the recording, named in warnings and errors.
    :param scale: an explicit scale file (``--scale``): forces the raw topic even when the
        normalized one was recorded.
    :param baseline_samples: raw samples averaged into the baseline (``--baseline-samples``).
    :param taxel_topic: overrides the rig's ``sensor.taxel_topic``.
    :raises ConfigError: only raw taxels and no scale file anywhere.
    """
    topic = taxel_topic or rig.sensor.taxel_topic
    raw = topic if topic.endswith('/raw') else f'{topic}/raw'
    if topic in topics and (not scale or raw not in topics):
        if baseline_samples:  # the driver subtracted its baseline already
            _log.warning('%s: --baseline-samples %d is not used: the recording\'s normalized %s is drawn '
                         '(give --scale FILE to normalize %s with a baseline instead)', source, baseline_samples,
                         topic, raw)
        return TaxelSource(topic)
    if raw not in topics:
        _log.warning('%s: no %s or %s: frames get position markers only', source, topic, raw)
        return TaxelSource(None)
    scale_file = scale or rig.sensor.scale_file
    if scale_file is None:
        raise ConfigError(source, raw, f'the recording has only raw taxels: give --scale FILE '
                                       f'or sensor.scale_file in {rig.source.name}')
    names = [p.name for p in rig.sensor.pads]
    return TaxelSource(raw, load_scale(scale_file, names, rig.sensor.taxels_per_pad)[1], tuple(names),
                       int(baseline_samples))


_IMAGE_TYPES = ('sensor_msgs/msg/Image', 'sensor_msgs/msg/CompressedImage')


def recorded_cameras(rig: Rig, topics: Mapping[str, TopicInfo], source: str) -> Rig:
    """``rig`` with each camera's input type (``compressed``) taken from the recording's topic.

    The rig's own type comes from the topic name (``.../compressed``) unless the rig file sets
    ``cameras[].compressed``; real recordings name CompressedImage topics freely
    (``/compressed_image``), and decoding one as the other type fails on every frame, so the
    recording decides, once per topic. A camera not in the recording keeps the rig's type.

    :param topics: the recording's topics (:func:`vt_msgs_py.bag.bag_info`).
    :param source: the recording, named in the errors.
    :raises ConfigError: a camera topic that is not an image, or whose recorded type contradicts
        the rig file's explicit ``compressed`` (naming the camera, the topic and both types).
    """
    cameras = []
    for i, cam in enumerate(rig.cameras):
        info = topics.get(cam.image_topic)
        if info is not None and info.msgtype != cam.msg_type:
            field = f'cameras[{i}].image_topic'
            if info.msgtype not in _IMAGE_TYPES:
                raise ConfigError(source, field, f'camera {cam.name!r}: {cam.image_topic} is {info.msgtype} in the '
                                                 'recording, not an Image or CompressedImage')
            if cam.compressed_given:
                raise ConfigError(source, field, f'camera {cam.name!r}: {cam.image_topic} is {info.msgtype} in the '
                                                 f'recording, but {rig.source.name} sets cameras[{i}].compressed: '
                                                 f'{str(cam.compressed).lower()} ({cam.msg_type})')
            _log.info('%s: camera %r: %s is %s in the recording: drawn as that', source, cam.name,
                      cam.image_topic, info.msgtype)
            cam = dataclasses.replace(cam, compressed=info.msgtype == _IMAGE_TYPES[1])
        cameras.append(cam)
    return dataclasses.replace(rig, cameras=tuple(cameras))


def check_topics(rig: Rig, topics: Mapping[str, TopicInfo], source: str) -> None:
    """Refuse a recording that holds none of the rig's cameras; warn of each rig topic it lacks.

    Both name the topics of that type the recording has, since the usual cause is a rig file
    written for another driver's topic names (``/camera/color/image_raw`` against ``/image``).

    :param topics: the recording's topics (:func:`vt_msgs_py.bag.bag_info`).
    :param source: the recording, named in the messages.
    :raises ConfigError: no image topic of the rig's cameras is in the recording.
    """
    images = sorted(t for t, info in topics.items() if info.msgtype in _IMAGE_TYPES and info.count)
    has = f'its image topics: {", ".join(images)}' if images else 'it has no image topic'
    # a topic declared but never written (a camera that did not come up) is as good as missing
    missing = [cam for cam in rig.cameras if cam.image_topic not in topics or not topics[cam.image_topic].count]
    if len(missing) == len(rig.cameras):
        wanted = ', '.join(cam.image_topic for cam in rig.cameras)
        raise ConfigError(source, 'cameras', f"none of the rig's image topics ({wanted}) is in the recording; {has} "
                                             f'(set cameras[].image_topic in {rig.source.name})')
    for cam in missing:
        _log.warning('%s: camera %r: %s is not in the recording (%s): it gets no overlay',
                     source, cam.name, cam.image_topic, has)
    joint_topic = rig.robot.joint_state_topic
    if joint_topic not in topics or not topics[joint_topic].count:
        states = sorted(t for t, info in topics.items() if info.msgtype == 'sensor_msgs/msg/JointState')
        found = f'its JointState topics: {", ".join(states)}' if states else 'it has no JointState topic'
        _log.warning('%s: %s is not in the recording (%s; set robot.joint_state_topic in %s): '
                     'frames pass unchanged, with no joint positions to place the pads',
                     source, joint_topic, found, rig.source.name)


def robot_model(rig: Rig, urdf: str | Path | None = None) -> RobotModel:
    """The kinematic model a replay draws with (``urdf`` only when the rig reads ``robot_description``).

    :raises ConfigError: no URDF file anywhere (``robot_description`` is a live topic).
    """
    path = Path(urdf) if urdf else rig.robot.urdf
    if path is None:
        raise ConfigError(rig.source.name, 'robot.urdf', 'replay needs a URDF file (robot_description is a live topic)')
    return RobotModel.from_file(path)
