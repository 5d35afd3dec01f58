"""What a recording is drawn from after the fact: its taxel topic and normalization, and the robot model.

Post-hoc overlays must be the same frames whoever draws them (``vt-overlay replay``,
``vt-overlay tune-lambda``, the dataset exporter of vt_dataset), so the choice of taxel source
is made here, once: the rig's normalized ``taxel_topic`` when the recording has it and no
explicit scale is given; otherwise ``<topic>/raw``, normalized as the driver does
(:class:`~vt_overlay.normalize.Normalizer`) with the scale file (``--scale``, else the rig's
``sensor.scale_file``; read by :func:`vt_msgs_py.scale_file.load_scale`) and a baseline of the
first ``baseline_samples`` raw samples (never drawn); a recording with no taxels at all is drawn
with position markers only, and one with only raw taxels and no scale file anywhere is refused.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Collection
from pathlib import Path

import numpy as np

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
    if topic in topics and not scale:
        return TaxelSource(topic)
    raw = topic if topic.endswith('/raw') else f'{topic}/raw'
    if raw not in topics:
        if topic in topics:
            return TaxelSource(topic)
        _log.warning('%s: no %s or %s: frames get position markers only', source, topic, raw)
        return TaxelSource(None)
    scale_file = scale or rig.sensor.scale_file
    if scale_file is None:
        raise ConfigError(source, raw, f'the recording has only raw taxels: give --scale FILE '
                                       f'or sensor.scale_file in {rig.source.name}')
    names = [p.name for p in rig.sensor.pads]
    return TaxelSource(raw, load_scale(scale_file, names, rig.sensor.taxels_per_pad)[1], tuple(names),
                       int(baseline_samples))


def robot_model(rig: Rig, urdf: str | Path | None = None) -> RobotModel:
    """The kinematic model a replay draws with (``urdf`` only when the rig reads ``robot_description``).

    :raises ConfigError: no URDF file anywhere (``robot_description`` is a live topic).
    """
    path = Path(urdf) if urdf else rig.robot.urdf
    if path is None:
        raise ConfigError(rig.source.name, 'robot.urdf', 'replay needs a URDF file (robot_description is a live topic)')
    return RobotModel.from_file(path)
