"""The second pass over a recording: render the chosen frames for every variant, letterboxed.

The overlay is drawn by :class:`~vt_dataset.overlay_replay.ReplayFrames`, i.e. exactly as
``vt-overlay replay`` draws it (same taxel source and normalization, same release rule: a frame is
drawn once the taxel and joint samples around it have arrived), at the camera's native
resolution; each frame is decoded once and drawn for every requested variant. Slots fed by a raw
camera topic get the undrawn frame; a ``/vt/tac_view`` slot gets the Tac-View image rendered at the
rig's first camera's frame. Each image becomes the message replay writes and the overlay node
publishes (a drawn CompressedImage re-encoded as JPEG, quality 95), which goes through the bridge's
own :func:`vt_policy_bridge.images.preprocess` (RGB, rot180/flipud, openpi's ``resize_with_pad``),
so a dataset frame is what the policy receives on the robot.
"""

from __future__ import annotations

import collections
import dataclasses
from collections.abc import Iterator, Mapping, Sequence
from typing import Any, Protocol

import numpy as np

from vt_dataset.episode import EpisodeScan
from vt_dataset.errors import DatasetError
from vt_dataset.overlay_replay import DrawnFrame, ReplayFrames
from vt_dataset.plan import ExportPlan, SlotPlan
from vt_dataset.sources import header_stamp_ns
from vt_msgs_py.bag import open_bag
from vt_msgs_py.errors import VtError
from vt_overlay.rig import Rig
from vt_policy_bridge.images import preprocess


class EpisodeSink(Protocol):
    """Where rendered frames go (the LeRobot and npz episode writers)."""

    def add(self, images: Mapping[str, np.ndarray], vectors: Mapping[str, np.ndarray]) -> None: ...


@dataclasses.dataclass
class RenderReport:
    """Frames drawn per variant, why the others went out without an overlay, and unusable messages."""

    drawn: collections.Counter = dataclasses.field(default_factory=collections.Counter)
    undrawn: collections.Counter = dataclasses.field(default_factory=collections.Counter)
    #: messages the replay engine could not use (as ``vt-overlay replay`` counts its failures)
    failures: collections.Counter = dataclasses.field(default_factory=collections.Counter)

    def merge(self, other: RenderReport) -> None:
        self.drawn.update(other.drawn)
        self.undrawn.update(other.undrawn)
        self.failures.update(other.failures)


def policy_image(msg: Any, slot: SlotPlan) -> np.ndarray:
    """The bridge's own path from an image message to the policy's input: RGB, transform, letterbox.

    :raises ConversionError: an encoding with no 8-bit colour meaning.
    """
    return np.ascontiguousarray(preprocess(msg, slot.height, slot.width, slot.transform), dtype=np.uint8)


def _plain_frames(source: str, rig: Rig, wanted: Mapping[str, set[int]]) -> Iterator[DrawnFrame]:
    """The wanted camera frames undrawn (every variant is ``none`` and no Tac-View: no engine needed)."""
    cameras = {c.image_topic: c for c in rig.cameras if c.image_topic in wanted}
    counts = dict.fromkeys(cameras, 0)
    for msg in open_bag(source, topics=list(cameras)):
        ordinal = counts[msg.topic]
        counts[msg.topic] += 1
        if ordinal in wanted[msg.topic]:
            stamp = header_stamp_ns(msg.msgtype, msg.data, msg.log_time_ns)
            yield DrawnFrame(msg.topic, cameras[msg.topic], ordinal, stamp, msg.log_time_ns, msg.decode())


def render_episode(
    scan: EpisodeScan,
    plan: ExportPlan,
    rig: Rig,
    replay: ReplayFrames | None,
    variants: Sequence[str],
    sinks: Mapping[str, Sequence[EpisodeSink]],
    vectors: Mapping[str, np.ndarray],
) -> RenderReport:
    """Stream ``scan.source`` once and feed every variant's sinks frame by frame.

    :param replay: a fresh replay engine for this recording (``None`` if every variant is 'none'
        and no slot is a Tac-View).
    :param sinks: per variant, the episode writers to feed.
    :param vectors: per vector feature, (L, d) rows of the kept steps (see :func:`~vt_dataset.plan.episode_vectors`).
    """
    kept = scan.kept
    length = kept.stop - kept.start
    report = RenderReport()
    uses: dict[str, dict[int, list[tuple[SlotPlan, int]]]] = {t: {} for t in plan.camera_topics}
    for slot in plan.slots:
        for j, ordinal in enumerate(scan.frames[slot.topic][kept.start:kept.stop]):
            uses[slot.topic].setdefault(int(ordinal), []).append((slot, j))
    wanted = {topic: set(by_ordinal) for topic, by_ordinal in uses.items()}
    overlaid = {s.topic for s in plan.slots if s.overlay}
    per_topic = {t: list(dict.fromkeys(['none', *variants])) if t in overlaid else ['none'] for t in uses}
    ready: dict[int, dict[tuple[str, str], np.ndarray]] = collections.defaultdict(dict)
    needed = len(plan.slots) * len(variants)
    next_frame = 0

    def take(frame: DrawnFrame) -> None:
        for variant, status in frame.statuses.items():
            if variant == 'none':
                continue
            if status.drawn:
                report.drawn[variant] += 1
            else:
                report.undrawn[f'{variant}: {status.reason or "not drawn"}'] += 1
        boxed: dict[tuple[str, str], np.ndarray] = {}
        for slot, j in uses[frame.topic][frame.ordinal]:
            for variant in variants:
                source = 'tac_view' if slot.tac_view else variant if slot.overlay else 'none'
                key = (source, slot.feature)
                if key not in boxed:
                    msg = frame.tac_view_message() if slot.tac_view else frame.message(source)
                    boxed[key] = policy_image(msg, slot)
                ready[j][(variant, slot.feature)] = boxed[key]

    def emit() -> None:
        nonlocal next_frame
        while next_frame < length and len(ready.get(next_frame, {})) == needed:
            frame = ready.pop(next_frame)
            row = {key: values[next_frame] for key, values in vectors.items()}
            for variant in variants:
                images = {s.feature: frame[(variant, s.feature)] for s in plan.slots}
                for sink in sinks[variant]:
                    sink.add(images, row)
            next_frame += 1

    frames = (replay.frames(scan.source, per_topic, wanted) if replay is not None
              else _plain_frames(scan.source, rig, wanted))
    try:
        for drawn_frame in frames:
            take(drawn_frame)
            emit()
    except VtError as exc:
        raise DatasetError(f'{scan.source}: {exc}') from None
    if replay is not None:
        report.failures.update(replay.failures)
    if next_frame != length:
        why = '; '.join(f'{reason} (x{count})' for reason, count in report.failures.most_common(3))
        raise DatasetError(f'{scan.source}: rendered {next_frame} of {length} frames: '
                           + (f'frames that could not be read: {why}' if why
                              else 'the recording changed since the first pass?'))
    return report
