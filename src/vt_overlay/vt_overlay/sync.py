"""Taxel samples matched to image stamps: the sample nearest the stamp, within ``max_taxel_age``.

Cameras run at 30 Hz and the pads at 50-100 Hz on different clocks' schedules, so each frame
is drawn with the taxel sample whose stamp is nearest the image stamp (before or after it).
When none is within ``max_taxel_age`` (default 40 ms) the frame is drawn with position markers
only, and the reason says how far the nearest sample was, so a stalled driver shows up on
``/diagnostics`` instead of as a frozen arrow.
"""

from __future__ import annotations

import bisect
from typing import NamedTuple

from vt_msgs_py.convert import TaxelFrame

DEFAULT_MAX_TAXEL_AGE_NS = 40_000_000


class TaxelMatch(NamedTuple):
    """The sample to draw (``None``: markers only) and, when there is none, why."""

    frame: TaxelFrame | None
    reason: str


class TaxelBuffer:
    """The last ``size`` taxel samples, sorted by stamp.

    :param size: samples kept (64 covers 0.6 s at 100 Hz: more than any image latency).
    :param topic: the taxel topic, named in reasons.
    """

    def __init__(self, size: int = 64, topic: str = '/vt/taxels') -> None:
        self.size = size
        self.topic = topic
        self._stamps: list[int] = []
        self._frames: list[TaxelFrame] = []

    def __len__(self) -> int:
        return len(self._frames)

    def add(self, frame: TaxelFrame) -> None:
        """Insert one sample (out-of-order stamps are placed in order; a repeated stamp replaces)."""
        stamp = frame.stamp_ns
        if not self._stamps or stamp > self._stamps[-1]:
            self._stamps.append(stamp)
            self._frames.append(frame)
        else:
            i = bisect.bisect_left(self._stamps, stamp)
            if i < len(self._stamps) and self._stamps[i] == stamp:
                self._frames[i] = frame
            else:
                self._stamps.insert(i, stamp)
                self._frames.insert(i, frame)
        if len(self._stamps) > self.size:
            del self._stamps[0], self._frames[0]

    def nearest(self, stamp_ns: int, max_age_ns: int = DEFAULT_MAX_TAXEL_AGE_NS) -> TaxelMatch:
        """The sample nearest ``stamp_ns`` if it is at most ``max_age_ns`` away (ties: the earlier one)."""
        stamps = self._stamps
        if not stamps:
            return TaxelMatch(None, f'no taxel sample received on {self.topic}')
        i = bisect.bisect_left(stamps, stamp_ns)
        best = None
        if i < len(stamps):
            best = i
        if i > 0 and (best is None or stamp_ns - stamps[i - 1] <= stamps[best] - stamp_ns):
            best = i - 1
        assert best is not None
        gap = abs(stamps[best] - stamp_ns)
        if gap > max_age_ns:
            where = 'before' if stamps[best] < stamp_ns else 'after'
            return TaxelMatch(
                None,
                f'taxels stale: nearest sample on {self.topic} is {gap / 1e6:.1f} ms {where} the image stamp,'
                f' limit {max_age_ns / 1e6:.0f} ms',
            )
        return TaxelMatch(self._frames[best], '')
