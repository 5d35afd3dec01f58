"""Sequence counter rules: d = (seq - last) mod 2**32."""

from vt_sensor_driver.sequence import SeqEvent, SequenceTracker


def test_normal_drop_and_wrap() -> None:
    tracker = SequenceTracker()
    events = [tracker.update(s) for s in (2**32 - 3, 2**32 - 2, 2**32 - 1, 0, 1, 5, 6)]
    assert events == [(SeqEvent.FIRST, 0), (SeqEvent.OK, 0), (SeqEvent.OK, 0), (SeqEvent.OK, 0), (SeqEvent.OK, 0),
                      (SeqEvent.DROP, 3), (SeqEvent.OK, 0)]
    assert tracker.dropped == 3 and tracker.resets == 0 and tracker.frames == 7


def test_drop_across_the_wrap() -> None:
    tracker = SequenceTracker()
    tracker.update(2**32 - 2)
    assert tracker.update(3) == (SeqEvent.DROP, 4)  # 2**32-1, 0, 1, 2 lost


def test_resets() -> None:
    tracker = SequenceTracker()
    tracker.update(1000)
    assert tracker.update(1000) == (SeqEvent.RESET, 0)  # d == 0
    assert tracker.update(0) == (SeqEvent.RESET, 0)  # backwards: d >= 2**31
    assert tracker.update(1) == (SeqEvent.OK, 0)
    assert tracker.update(1 + 2**31 - 1) == (SeqEvent.DROP, 2**31 - 2)  # largest forward gap
    assert tracker.update(2**31 + 2**31) == (SeqEvent.RESET, 0)  # d == 2**31 exactly: a reset
    assert tracker.resets == 3 and tracker.dropped == 2**31 - 2
