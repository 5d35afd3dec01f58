"""The reconnecting reader thread: backoff, reconnect, counters, callback failures."""

from __future__ import annotations

import os
import socket
import threading
import time
from pathlib import Path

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


def test_backoff_doubles_up_to_the_limit_and_restarts_after_data() -> None:
    feed = ByteFeed(read_timeout_s=0.01)
    feed.available = False
    attempts: list[float] = []
    original = feed.connect

    def connect() -> None:
        attempts.append(time.monotonic())
        original()

    feed.connect = connect  # type: ignore[method-assign]
    reader = ReconnectingReader(lambda: feed, lambda d, t: None, backoff_s=0.02, backoff_max_s=0.08)
    reader.start()
    try:
        assert wait_for(lambda: len(attempts) >= 6)
        assert list(reader.recent_backoffs_s)[:5] == [0.02, 0.04, 0.08, 0.08, 0.08]  # doubling, capped
        gaps = [b - a for a, b in zip(attempts, attempts[1:], strict=False)][:5]
        assert all(gap >= wait * 0.9 for gap, wait in zip(gaps, reader.recent_backoffs_s, strict=False))  # waited
        feed.available = True
        assert wait_for(lambda: reader.connected)
        feed.push(b'data')
        feed.push_disconnect()  # a connection that delivered data: the next wait starts small again
        assert wait_for(lambda: reader.connects == 2)
        waits = list(reader.recent_backoffs_s)
        assert waits[-1] == 0.02 and max(waits) == 0.08
    finally:
        reader.stop()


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


def test_reconnects_to_a_pyserial_socket_url_when_the_peer_goes_away() -> None:
    """``socket://host:port`` (a board bridged over TCP): the server drops the connection mid-stream
    and accepts the next one; the reader reconnects by itself and gets both streams."""
    server = socket.socket()
    server.bind(('127.0.0.1', 0))
    server.listen(2)
    server.settimeout(10.0)
    done = threading.Event()

    readers: list[ReconnectingReader] = []

    def serve() -> None:
        for k, payload in enumerate((b'first connection|', b'second connection|'), start=1):
            connection, _ = server.accept()
            with connection:
                # pyserial drains the socket on open: send once the reader counts this connect
                wait_for(lambda k=k: bool(readers) and readers[0].connects >= k, 10.0)
                connection.sendall(payload)
                time.sleep(0.1)
        done.wait(10.0)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    received = bytearray()
    lock = threading.Lock()

    def on_chunk(data: bytes, t: int) -> None:
        with lock:
            received.extend(data)

    url = f'socket://127.0.0.1:{server.getsockname()[1]}'
    reader = ReconnectingReader(lambda: SerialTransport(url, read_timeout_s=0.02), on_chunk,
                                backoff_s=0.02, backoff_max_s=0.1)
    readers.append(reader)
    reader.start()
    try:
        assert wait_for(lambda: bytes(received) == b'first connection|second connection|', 10.0), bytes(received)
        assert reader.connects >= 2 and reader.disconnects >= 1 and 'socket disconnected' in reader.last_error
    finally:
        done.set()
        reader.stop()
        thread.join(5.0)
        server.close()


def _may_use_fifo(priority: int) -> bool:
    """What the kernel will say: CAP_SYS_NICE (bit 23 of CapEff) or an rtprio limit allows it."""
    import resource

    status = Path('/proc/self/status').read_text()
    cap_eff = int(next(line.split()[1] for line in status.splitlines() if line.startswith('CapEff:')), 16)
    return bool(cap_eff >> 23 & 1) or resource.getrlimit(resource.RLIMIT_RTPRIO)[0] >= priority


def test_realtime_priority_puts_the_reader_thread_under_sched_fifo() -> None:
    feed = ByteFeed(read_timeout_s=0.01)
    policies: list[int] = []
    reader = ReconnectingReader(lambda: feed, lambda data, t: policies.append(os.sched_getscheduler(0)),
                                realtime_priority=30)
    reader.start()
    try:
        feed.push(b'x')
        assert wait_for(lambda: policies)
    finally:
        reader.stop()
    granted = _may_use_fifo(30)
    assert reader.realtime is granted and reader.realtime_refused is not granted
    assert policies[0] == (os.SCHED_FIFO if granted else os.SCHED_OTHER)  # the thread that read the bytes
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # only the reader thread, not the process


def test_a_refused_realtime_priority_reads_at_normal_priority_and_says_why(tmp_path) -> None:
    """In a child without the right: RLIMIT_RTPRIO 0, and as root also without CAP_SYS_NICE (setpriv)."""
    import subprocess
    import sys
    import textwrap

    script = textwrap.dedent('''
        import logging, os, resource, sys, time
        resource.setrlimit(resource.RLIMIT_RTPRIO, (0, 0))
        logging.basicConfig(level=logging.WARNING, stream=sys.stdout, format='%(message)s')
        from vt_sensor_driver.source import ReconnectingReader
        from vt_sensor_driver.transport import ByteFeed
        feed = ByteFeed(read_timeout_s=0.01)
        got = []
        reader = ReconnectingReader(lambda: feed, lambda data, t: got.append(os.sched_getscheduler(0)),
                                    realtime_priority=50)
        reader.start()
        feed.push(b'x')
        deadline = time.monotonic() + 3
        while not got and time.monotonic() < deadline:
            time.sleep(0.01)
        reader.stop()
        print('RESULT', reader.realtime, got == [os.SCHED_OTHER], reader.realtime_refused)
    ''')
    drop = ['setpriv', '--bounding-set', '-sys_nice'] if os.geteuid() == 0 else []  # util-linux, on every Debian
    # (a root process may hold CAP_SYS_NICE; RLIMIT_RTPRIO 0 alone refuses everyone else)
    done = subprocess.run([*drop, sys.executable, '-c', script], capture_output=True, text=True, timeout=30, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert 'RESULT False True True' in done.stdout  # refused (and known to be), the bytes still read
    assert 'realtime_priority 50 refused' in done.stdout and 'rtprio' in done.stdout
