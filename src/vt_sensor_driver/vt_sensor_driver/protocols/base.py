"""What every framing parser hands the driver, and the counters it keeps.

Each framing (``vt1``, ``csv``, ``anyskin``; docs/serial-protocol.md) has an incremental
parser with the same :class:`Parser` interface: :meth:`Parser.feed` takes whatever bytes the
serial port delivered (one byte or 64 KB) and returns the complete samples found so far.
Parsers never raise on bad input: the firmware contract says the receiver must survive every
invalid stream, so every rejection is counted by reason in :class:`ParserStats` instead, and
the driver reports those counts on ``/diagnostics``.
"""

from __future__ import annotations

import dataclasses
from collections import Counter
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np


class RawSample(NamedTuple):
    """One accepted sample, before unit conversion and normalization.

    :param readings: ``(P, N, 3)`` float64 raw readings (magnetometer counts for ``vt1``/``csv``,
        the firmware's float values for ``anyskin``), chip axes, pad-major, taxel order.
    :param seq: the device's frame counter (uint32), or ``None`` where the framing has none.
    :param device_time_us: the device clock in microseconds (uint32, wraps), or ``None`` when the
        framing has no clock or the frame says it is not valid.
    :param saturated: the device flagged a saturated reading in this frame.
    :param offset: byte offset of the sample's first byte in the stream fed so far (since the
        last :meth:`Parser.reset`), for log messages and tests.
    """

    readings: np.ndarray
    seq: int | None
    device_time_us: int | None
    saturated: bool
    offset: int


@dataclasses.dataclass
class ParserStats:
    """Counters of one parser since construction (``reset`` keeps them: they are totals).

    :param accepted: samples returned by ``feed``.
    :param rejected: rejections by reason (``crc``, ``bad_version``, ``layout``, ...).
    :param bytes_discarded: bytes that were not part of an accepted sample.
    :param resyncs: gaps: maximal runs of discarded bytes between two accepted samples (or before
        the first), so one burst of line noise counts once however many false syncs it holds.
    :param log_lines: device log lines seen (``csv`` lines starting with ``#``).
    """

    accepted: int = 0
    rejected: Counter[str] = dataclasses.field(default_factory=Counter)
    bytes_discarded: int = 0
    resyncs: int = 0
    log_lines: int = 0

    def snapshot(self) -> dict[str, int]:
        """A flat copy, e.g. ``{'accepted': 10, 'rejected.crc': 1, ...}``, for diagnostics."""
        flat = {
            'accepted': self.accepted,
            'bytes_discarded': self.bytes_discarded,
            'resyncs': self.resyncs,
            'log_lines': self.log_lines,
            'rejected': sum(self.rejected.values()),
        }
        for reason, count in sorted(self.rejected.items()):
            flat[f'rejected.{reason}'] = count
        return flat


class DiscardTracker:
    """Counts discarded bytes and the gaps they form (shared by the three parsers)."""

    __slots__ = ('_in_gap', 'stats')

    def __init__(self, stats: ParserStats) -> None:
        self.stats = stats
        self._in_gap = False

    def discard(self, count: int) -> None:
        """Note ``count`` bytes that belong to no accepted sample."""
        if count <= 0:
            return
        self.stats.bytes_discarded += count
        if not self._in_gap:
            self._in_gap = True
            self.stats.resyncs += 1

    def accept(self) -> None:
        """Note an accepted sample: the current gap (if any) is closed."""
        self.stats.accepted += 1
        self._in_gap = False

    def reject(self, reason: str) -> None:
        self.stats.rejected[reason] += 1


class BufferedParser:
    """The byte buffer every framing keeps between ``feed`` calls, with its stream offset.

    Subclasses set ``self._tracker`` and call :meth:`_init_buffer`; ``feed`` is theirs.
    """

    _tracker: DiscardTracker

    def _init_buffer(self) -> None:
        self._buffer = bytearray()
        self._base_offset = 0  # stream offset of self._buffer[0]

    def reset(self) -> None:
        """Drop buffered bytes (counted as discarded); the stream offset keeps counting."""
        self._tracker.discard(len(self._buffer))
        self._base_offset += len(self._buffer)
        self._buffer.clear()

    def pending(self) -> int:
        return len(self._buffer)


@runtime_checkable
class Parser(Protocol):
    """The interface of every framing parser.

    :ivar protocol: the framing's name as the ``protocol`` parameter spells it.
    :ivar pads: configured pad count ``P``.
    :ivar taxels: configured taxels per pad ``N``.
    :ivar stats: counters since construction.
    """

    protocol: str
    pads: int
    taxels: int
    stats: ParserStats

    def feed(self, data: bytes | bytearray | memoryview) -> list[RawSample]:
        """Append ``data`` to the stream and return every sample completed by it, in order."""

    def reset(self) -> None:
        """Drop buffered partial input (after a reconnect the old bytes are unrelated)."""

    def pending(self) -> int:
        """Bytes buffered but not yet resolved into a sample or a rejection."""


def check_layout(pads: int, taxels: int, max_pads: int = 4, max_taxels: int = 64) -> None:
    """Raise ``ValueError`` naming the value when a configured layout is outside the contract."""
    if not 1 <= pads <= max_pads:
        raise ValueError(f'pads must be 1..{max_pads}, got {pads}')
    if not 1 <= taxels <= max_taxels:
        raise ValueError(f'taxels per pad must be 1..{max_taxels}, got {taxels}')
