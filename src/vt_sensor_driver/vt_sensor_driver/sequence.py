"""Frame-counter bookkeeping: drops and device resets from the uint32 ``seq`` of each frame.

The rule is the firmware contract's (docs/serial-protocol.md): with
``d = (seq - last_seq) mod 2**32``, ``d == 1`` is normal, ``1 < d < 2**31`` means ``d - 1``
frames were lost, and ``d == 0`` or ``d >= 2**31`` is a device reset (counted, and the caller
restarts its clock-offset estimate). Wrapping at ``2**32`` is therefore seamless.
"""

from __future__ import annotations

import enum

SEQ_MODULUS = 2**32
_HALF = 2**31


class SeqEvent(enum.Enum):
    """What one frame counter says: the first frame, the next one, frames lost, or a device reset."""
    FIRST = 'first'
    OK = 'ok'
    DROP = 'drop'
    RESET = 'reset'


class SequenceTracker:
    """Counts frames, dropped frames and device resets (not thread-safe: one reader thread).

    :ivar frames: frames seen.
    :ivar dropped: frames missing between consecutive frames (``d - 1`` summed).
    :ivar resets: device resets (``d == 0`` or a jump backwards).
    :ivar last_seq: the last counter value, or ``None`` before the first frame.
    """

    def __init__(self) -> None:
        self.frames = 0
        self.dropped = 0
        self.resets = 0
        self.last_seq: int | None = None

    def update(self, seq: int) -> tuple[SeqEvent, int]:
        """Account for one frame; return the event and the number of frames it says were lost.

        :param seq: the frame's counter, 0..2**32-1.
        """
        self.frames += 1
        last, self.last_seq = self.last_seq, seq
        if last is None:
            return SeqEvent.FIRST, 0
        gap = (seq - last) % SEQ_MODULUS
        if gap == 1:
            return SeqEvent.OK, 0
        if gap == 0 or gap >= _HALF:
            self.resets += 1
            return SeqEvent.RESET, 0
        self.dropped += gap - 1
        return SeqEvent.DROP, gap - 1
