"""Overlays for the exporter, drawn exactly as ``vt-overlay replay`` draws them, one frame at a time.

The paper renders every input variant post hoc from the raw recording, so a dataset frame must be
the frame ``vt-overlay replay`` would have written for the same recording, rig, ``--scale`` and
``--baseline-samples``. Both draw through vt_overlay's one per-message API:
:func:`vt_overlay.replay_source.taxel_source` picks the taxel topic and normalization, and
:class:`vt_overlay.frame_stream.FrameStream` ingests every message, releases each camera frame
by replay's rule and renders its variants and Tac-View image; ``vt-overlay replay`` writes the
released frames to bags, this module hands them to the exporter. What is left here is the
exporter's side: only the ``wanted`` frames are drawn (the others are released, as replay
releases them, but their pixels are never decoded), each with the variants its topic asks for,
kept together as a :class:`DrawnFrame`. ``TaxelSource``, ``taxel_source`` and ``robot_model``
are vt_overlay's, re-exported for the exporter's modules. ``test_overlay_replay.py`` compares
every frame drawn here with ``replay_job``'s output.
"""

from __future__ import annotations

import collections
import dataclasses
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vt_msgs_py.bag import open_bag
from vt_msgs_py.errors import VtError
from vt_overlay.frame_stream import FrameStream, PendingFrame, RenderedFrame, tac_view_message
from vt_overlay.kinematics import RobotModel
from vt_overlay.overlay_engine import FrameStatus
from vt_overlay.replay_source import TaxelSource, recorded_cameras, robot_model, taxel_source
from vt_overlay.rig import CameraConfig, Rig

__all__ = ['DrawnFrame', 'ReplayFrames', 'TaxelSource', 'recorded_cameras', 'robot_model', 'taxel_source']


@dataclasses.dataclass
class DrawnFrame:
    """One camera frame, drawn for every variant asked for, at its native resolution.

    :param ordinal: k for the k-th message on ``topic``; :param stamp_ns: its header stamp.
    :param msg: the decoded input message.
    :param rendered: variant -> the frame drawn in that variant (``none`` is never drawn: the input).
    :param tac_view: the rgb8 Tac-View image at this frame's stamp (first camera, when asked for).
    """

    topic: str
    camera: CameraConfig
    ordinal: int
    stamp_ns: int
    log_time_ns: int
    msg: Any
    rendered: dict[str, RenderedFrame] = dataclasses.field(default_factory=dict)
    tac_view: np.ndarray | None = None

    @property
    def statuses(self) -> dict[str, FrameStatus]:
        """Variant -> what happened to the frame."""
        return {variant: r.status for variant, r in self.rendered.items()}

    @property
    def images(self) -> dict[str, np.ndarray | None]:
        """Variant -> pixels (the input's where nothing was drawn; ``None``: not decodable)."""
        return {variant: r.pixels for variant, r in self.rendered.items()}

    def message(self, variant: str) -> Any:
        """The overlay message replay writes (and the overlay node publishes) for ``variant``.

        The input message where nothing was drawn; a drawn raw Image keeps the input's encoding and
        header; a drawn CompressedImage is re-encoded in the input's codec (JPEG quality 95).
        """
        rendered = self.rendered.get(variant)
        return self.msg if rendered is None else rendered.message()

    def tac_view_message(self) -> Any:
        """The ``/vt/tac_view`` Image of this frame (rgb8, this frame's stamp)."""
        if self.tac_view is None:
            raise VtError(f'frame {self.ordinal} of {self.topic} has no Tac-View image')
        return tac_view_message(self.tac_view, self.stamp_ns)


class ReplayFrames:
    """Streams one recording through a fresh :class:`FrameStream`, yielding drawn camera frames in order.

    :param rig: the loaded rig file; :param robot: its kinematic model (:func:`robot_model`).
    :param source: the taxel source of this recording (:func:`taxel_source`).
    :param tac_view: also render the Tac-View image for the rig's first camera.
    """

    def __init__(self, rig: Rig, robot: RobotModel, source: TaxelSource, tac_view: bool = False) -> None:
        self.stream = FrameStream(rig, robot, source, tac_view)

    @property
    def failures(self) -> collections.Counter[str]:
        """Messages the engine could not use, ``'<topic>: <error>'`` -> count (as replay counts them)."""
        return self.stream.failures

    def draw(self, frame: PendingFrame, variants: Sequence[str]) -> DrawnFrame:
        """Draw every variant on its own copy of the frame (``none``: the input itself).

        :raises VtError: the input message cannot be decoded.
        """
        rendered = {v: self.stream.render(frame, v) for v in variants if v != 'none'}
        return DrawnFrame(frame.msg.topic, frame.camera, frame.ordinal, frame.stamp_ns, frame.msg.log_time_ns,
                          frame.decoded(), rendered, self.stream.tac_view(frame))

    def frames(self, path: str | Path, variants: Sequence[str] | Mapping[str, Sequence[str]],
               wanted: Mapping[str, set[int]] | None = None) -> Iterator[DrawnFrame]:
        """Every camera frame of ``path`` (or only the ``wanted`` ones), drawn, in replay's release order.

        :param variants: the variants to draw, or per camera topic the variants to draw on it.
        :param wanted: ``{topic: ordinals}``; other frames are released as replay releases them
            (they hold back later frames until then) but never drawn or their pixels decoded.
        :raises BagError: the recording is unreadable.
        """
        for msg, frame in self.stream.release(open_bag(path)):
            if frame is None or (wanted is not None and frame.ordinal not in wanted.get(msg.topic, ())):
                continue
            yield self.draw(frame, variants.get(msg.topic, ()) if isinstance(variants, Mapping) else variants)
