"""The second pass over a recording: render the chosen frames for every variant, letterboxed.

Messages are read in log-time order and fed to the overlay engine (joint states, normalized
taxels, camera_info) exactly as the overlay node receives them live; a camera frame chosen by the
first pass is drawn once its stamp is ``lookahead`` behind the stream, so the taxel sample nearest
it and the joint samples after it have arrived (the node, being live, cannot wait; a replay can).
Each frame is decoded once and drawn at native resolution for every requested variant, then
converted to RGB, transformed (rot180/flipud) and letterboxed to the slot's size with openpi's
``resize_with_pad``, as the robot does before sending it to the policy.
"""

from __future__ import annotations

import collections
import dataclasses
import heapq
from collections.abc import Mapping, Sequence
from typing import Any, Protocol

import numpy as np
from openpi_client.image_tools import resize_with_pad

from vt_dataset.episode import EpisodeScan
from vt_dataset.errors import DatasetError
from vt_dataset.plan import ExportPlan, SlotPlan
from vt_dataset.sources import StreamConfig, header_stamp_ns, normalized_frame
from vt_msgs_py.bag import BagMessage, open_bag
from vt_msgs_py.convert import camera_info_to_intrinsics, compressed_to_numpy, image_to_numpy, taxels_to_numpy
from vt_msgs_py.errors import BagError, ConversionError
from vt_overlay.overlay_engine import OverlayEngine
from vt_overlay.rig import Rig
from vt_policy_bridge.images import apply_transform


class EpisodeSink(Protocol):
    """Where rendered frames go (the LeRobot and npz episode writers)."""

    def add(self, images: Mapping[str, np.ndarray], vectors: Mapping[str, np.ndarray]) -> None: ...


@dataclasses.dataclass
class RenderReport:
    """Frames drawn per variant, and why the others went out without an overlay."""

    drawn: collections.Counter = dataclasses.field(default_factory=collections.Counter)
    undrawn: collections.Counter = dataclasses.field(default_factory=collections.Counter)

    def merge(self, other: RenderReport) -> None:
        self.drawn.update(other.drawn)
        self.undrawn.update(other.undrawn)


def to_rgb(array: np.ndarray, encoding: str) -> np.ndarray:
    """(H, W, 3) RGB uint8 from a decoded image in ``encoding`` (rgb8, bgr8, rgba8, bgra8, mono8)."""
    if encoding == 'rgb8':
        return array
    if encoding == 'bgr8':
        return array[:, :, ::-1]
    if encoding == 'rgba8':
        return array[:, :, :3]
    if encoding == 'bgra8':
        return array[:, :, 2::-1]
    if encoding == 'mono8':
        return np.repeat(array[:, :, None], 3, axis=2)
    raise DatasetError(f'image encoding {encoding!r} cannot become an RGB policy image')


def decode_image(msg: Any) -> tuple[np.ndarray, str]:
    """Pixels and their encoding (CompressedImage decodes to bgr8 / mono8)."""
    if hasattr(msg, 'format'):
        array = compressed_to_numpy(msg)
        return array, 'mono8' if array.ndim == 2 else 'bgr8'
    return image_to_numpy(msg), msg.encoding


def letterbox(rgb: np.ndarray, slot: SlotPlan) -> np.ndarray:
    """Transform then ``resize_with_pad`` to the slot's (height, width)."""
    out = resize_with_pad(np.ascontiguousarray(apply_transform(rgb, slot.transform)), slot.height, slot.width)
    return np.ascontiguousarray(out, dtype=np.uint8)


def render_episode(
    scan: EpisodeScan,
    plan: ExportPlan,
    rig: Rig,
    engine: OverlayEngine | None,
    streams: StreamConfig,
    variants: Sequence[str],
    sinks: Mapping[str, Sequence[EpisodeSink]],
    vectors: Mapping[str, np.ndarray],
    lookahead_s: float = 0.1,
) -> RenderReport:
    """Stream ``scan.source`` once and feed every variant's sinks frame by frame.

    :param engine: a fresh overlay engine for this recording (``None`` if every variant is 'none').
    :param sinks: per variant, the episode writers to feed.
    :param vectors: per vector feature, (L, d) rows of the kept steps (see :func:`~vt_dataset.plan.episode_vectors`).
    """
    kept = scan.kept
    length = kept.stop - kept.start
    report = RenderReport()
    by_topic = {s.topic: s for s in plan.slots}
    wanted: dict[str, dict[int, list[int]]] = {s.topic: {} for s in plan.slots}
    for slot in plan.slots:
        for j, ordinal in enumerate(scan.frames[slot.topic][kept.start:kept.stop]):
            wanted[slot.topic].setdefault(int(ordinal), []).append(j)
    counts = dict.fromkeys(wanted, 0)
    info_topics = {c.info_topic: c.name for c in rig.cameras if c.info_topic}
    ready: dict[int, dict[tuple[str, str], np.ndarray]] = collections.defaultdict(dict)
    needed = len(plan.slots) * len(variants)
    pending: list[tuple[int, int, int, BagMessage]] = []
    seq = 0
    next_frame = 0
    lookahead = int(lookahead_s * 1e9)

    def draw(ordinal: int, msg: BagMessage) -> None:
        slot = by_topic[msg.topic]
        stamp = header_stamp_ns(msg.msgtype, msg.data, msg.log_time_ns)
        pixels, encoding = decode_image(msg.decode())
        for variant in variants:
            if variant == 'none' or not slot.overlay or engine is None:
                out = pixels
            else:
                out = np.array(pixels, copy=True)
                status = engine.render(slot.camera, out, encoding, stamp, variant)
                if status.drawn:
                    report.drawn[variant] += 1
                else:
                    report.undrawn[f'{variant}: {status.reason or "not drawn"}'] += 1
            image = letterbox(to_rgb(out, encoding), slot)
            for j in wanted[msg.topic][ordinal]:
                ready[j][(variant, slot.feature)] = image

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

    topics = {streams.joint_state_topic, streams.taxel_topic, *wanted, *info_topics}
    try:
        for msg in open_bag(scan.source, topics=topics):
            if msg.topic in wanted:
                ordinal = counts[msg.topic]
                counts[msg.topic] += 1
                if ordinal in wanted[msg.topic]:
                    stamp = header_stamp_ns(msg.msgtype, msg.data, msg.log_time_ns)
                    heapq.heappush(pending, (stamp, seq, ordinal, msg))
                    seq += 1
            elif engine is not None and msg.topic == streams.joint_state_topic:
                engine.joints.update_msg(msg.decode())
            elif engine is not None and msg.topic == streams.taxel_topic:
                frame = normalized_frame(taxels_to_numpy(msg.decode()), streams)
                if frame is not None:
                    engine.add_taxels(frame)
            elif engine is not None and msg.topic in info_topics:
                engine.set_intrinsics(info_topics[msg.topic], camera_info_to_intrinsics(msg.decode()))
            while pending and pending[0][0] + lookahead <= msg.log_time_ns:
                draw(*heapq.heappop(pending)[2:])
                emit()
        while pending:
            draw(*heapq.heappop(pending)[2:])
            emit()
    except (BagError, ConversionError) as exc:
        raise DatasetError(f'{scan.source}: {exc}') from None
    if next_frame != length:
        raise DatasetError(f'{scan.source}: rendered {next_frame} of {length} frames '
                           '(the recording changed since the first pass?)')
    return report

