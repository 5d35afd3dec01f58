"""Taxel samples matched to image stamps: nearest within max_taxel_age, with reasons otherwise."""

from __future__ import annotations

import numpy as np

from vt_msgs_py.convert import TaxelFrame
from vt_overlay.sync import DEFAULT_MAX_TAXEL_AGE_NS, TaxelBuffer

MS = 1_000_000


def frame(stamp_ms: float, value: float = 0.0) -> TaxelFrame:
    return TaxelFrame(int(stamp_ms * MS), ('left', 'right'), np.full((2, 9, 3), value), True, ('l', 'r'))


def test_nearest_sample_before_or_after_the_image() -> None:
    buf = TaxelBuffer()
    for t in (0, 20, 40, 60):
        buf.add(frame(t, t))
    assert buf.nearest(27 * MS).frame.stamp_ns == 20 * MS
    assert buf.nearest(33 * MS).frame.stamp_ns == 40 * MS
    assert buf.nearest(30 * MS).frame.stamp_ns == 20 * MS  # a tie goes to the earlier sample
    assert buf.nearest(95 * MS).frame.stamp_ns == 60 * MS  # 35 ms < 40 ms default
    assert DEFAULT_MAX_TAXEL_AGE_NS == 40 * MS


def test_stale_and_missing_give_reasons() -> None:
    buf = TaxelBuffer(topic='/vt/taxels')
    empty = buf.nearest(0)
    assert empty.frame is None and empty.reason == 'no taxel sample received on /vt/taxels'
    buf.add(frame(0))
    stale = buf.nearest(63 * MS)
    assert stale.frame is None
    assert stale.reason == 'taxels stale: nearest sample on /vt/taxels is 63.0 ms before the image stamp, limit 40 ms'
    early = buf.nearest(-50 * MS)
    assert early.frame is None and '50.0 ms after the image stamp' in early.reason
    assert buf.nearest(40 * MS).frame is not None  # exactly at the limit is still drawn
    assert buf.nearest(63 * MS, max_age_ns=70 * MS).frame is not None


def test_out_of_order_and_repeated_stamps_and_bounded_size() -> None:
    buf = TaxelBuffer(size=3)
    buf.add(frame(30))
    buf.add(frame(10))
    buf.add(frame(20, 1.0))
    buf.add(frame(20, 2.0))  # same stamp: replaces
    assert len(buf) == 3
    assert buf.nearest(21 * MS).frame.readings[0, 0, 0] == 2.0
    buf.add(frame(40))
    assert len(buf) == 3 and buf.nearest(10 * MS, 5 * MS).frame is None  # the oldest was dropped
