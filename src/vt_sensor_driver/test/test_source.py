"""The reconnecting reader thread: backoff, reconnect, counters, callback failures."""

from __future__ import annotations

import os
import threading
import time

from vt_sensor_driver.fake_device import FakeDevice
from vt_sensor_driver.source import ReconnectingReader
from vt_sensor_driver.transport import ByteFeed, SerialTransport


def wait_for(predicate, timeout_s: float = 3.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.005)
    return predicate()


def test_reconnects_after_a_disconnect_and_retries_an_absent_device() -> None:
    feed = ByteFeed(read_timeout_s=0.01)
    feed.available = False
    chunks: list[bytes] = []
    states: list[bool] = []
    reader = ReconnectingReader(lambda: feed, lambda data, t: chunks.append(data),
                                lambda connected, reason: states.append(connected), backoff_s=0.01, backoff_max_s=0.04)
    reader.start()
    try:
        assert wait_for(lambda: reader.failed_attempts >= 3)
        assert not reader.connected
        feed.available = True
        assert wait_for(lambda: reader.connected)
        feed.push(b'one')
        feed.push_disconnect()
        feed.push(b'two')  # read after the reconnect
        assert wait_for(lambda: chunks == [b'one', b'two'])
        assert reader.connects == 2 and reader.reconnects == 1 and reader.disconnects == 1
        assert 'disconnected' in reader.last_error
        assert states[-2:] == [False, True]
    finally:
        reader.stop()
    assert not reader.connected


def test_backoff_doubles_up_to_the_limit() -> None:
    feed = ByteFeed()
    feed.available = False
    attempts: list[float] = []
    original = feed.connect

    def connect() -> None:
        attempts.append(time.monotonic())
        original()

    feed.connect = connect  # type: ignore[method-assign]
    reader = ReconnectingReader(lambda: feed, lambda d, t: None, backoff_s=0.02, backoff_max_s=0.08)
    reader.start()
    wait_for(lambda: len(attempts) >= 6)
    reader.stop()
    gaps = [b - a for a, b in zip(attempts, attempts[1:], strict=False)][:5]
    assert 0.015 < gaps[0] < 0.06 and 0.035 < gaps[1] < 0.1  # 0.02, 0.04, ...
    assert all(0.06 < g < 0.2 for g in gaps[2:5])  # capped at 0.08


def test_a_failing_callback_does_not_kill_the_reader() -> None:
    feed = ByteFeed(read_timeout_s=0.01)
    seen: list[bytes] = []

    def on_chunk(data: bytes, t: int) -> None:
        seen.append(data)
        if data == b'bad':
            raise RuntimeError('bug in a callback')

    reader = ReconnectingReader(lambda: feed, on_chunk, backoff_s=0.01)
    reader.start()
    feed.push(b'bad')
    feed.push(b'good')
    assert wait_for(lambda: seen == [b'bad', b'good'])
    assert reader.callback_errors == 1
    reader.stop()


def test_follows_a_pty_link_across_a_real_reconnect(tmp_path) -> None:
    link = str(tmp_path / 'vt_fake')
    device = FakeDevice('vt1', 1, 1, rate_hz=200, link=link)
    device.open()
    first = device.slave_path
    received = bytearray()
    lock = threading.Lock()

    def on_chunk(data: bytes, t: int) -> None:
        with lock:
            received.extend(data)

    reader = ReconnectingReader(lambda: SerialTransport(link, read_timeout_s=0.02), on_chunk,
                                backoff_s=0.02, backoff_max_s=0.1)
    reader.start()
    try:
        assert wait_for(lambda: reader.connected)
        device.write_raw(b'first')
        assert wait_for(lambda: b'first' in received)
        device.close()  # the pty vanishes (master closed, link removed)
        assert wait_for(lambda: reader.disconnects == 1)
        device.open()  # a new pty behind the same link
        assert device.slave_path != first or os.path.exists(link)
        assert wait_for(lambda: reader.connects == 2)
        device.write_raw(b'second')
        assert wait_for(lambda: b'second' in received)
    finally:
        reader.stop()
        device.close()
