"""Byte sources: the pyserial transport over real ptys and URLs, and the byte-feed double."""

from __future__ import annotations

import contextlib
import inspect
import os
import socket
import threading
import time
import tty

import pytest

from vt_sensor_driver.errors import TransportError
from vt_sensor_driver.transport import ByteFeed, ByteSource, SerialTransport

METHODS = ('connect', 'close', 'read', '__enter__', '__exit__')


def _params(function: object) -> list[tuple[str, object, object]]:
    return [(p.name, p.kind, p.default) for p in inspect.signature(function).parameters.values()]


@pytest.mark.parametrize('cls', [SerialTransport, ByteFeed])
def test_implementations_match_the_protocol_signatures(cls: type) -> None:
    for name in METHODS:
        assert _params(getattr(cls, name)) == _params(getattr(ByteSource, name)), f'{cls.__name__}.{name}'
    assert isinstance(cls.is_open, property)
    assert isinstance(cls('x'), ByteSource)


@pytest.fixture
def pty_pair():
    master, slave = os.openpty()
    tty.setraw(slave)
    yield master, os.ttyname(slave)
    for fd in (master, slave):
        with contextlib.suppress(OSError):  # a test may have closed the master already
            os.close(fd)


def test_no_io_in_the_constructor_and_absent_device() -> None:
    transport = SerialTransport('/dev/does-not-exist-vt')  # constructing never touches the device
    assert not transport.is_open
    with pytest.raises(TransportError, match='/dev/does-not-exist-vt: cannot open'):
        transport.connect()
    with pytest.raises(TransportError, match='closed port'):
        transport.read()


def _unopenable(tmp_path) -> str:
    """A path whose open fails with a real EACCES: a mode-000 file, or for root (whom file modes do
    not stop) a sysfs attribute that refuses writers."""
    if os.geteuid() != 0:
        path = tmp_path / 'ttyUSB0'
        path.touch()
        path.chmod(0)
        return str(path)
    return '/sys/kernel/notes'


def test_a_port_the_user_may_not_open_says_how_to_get_access(tmp_path) -> None:
    """The first thing a lab meets on Ubuntu: /dev/ttyUSB0 is root:dialout 0660."""
    port = _unopenable(tmp_path)
    with pytest.raises(PermissionError):  # the precondition: this machine refuses the open
        os.close(os.open(port, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK))
    with pytest.raises(TransportError) as info:
        SerialTransport(port).connect()
    message = str(info.value)
    assert message.startswith(f'{port}: cannot open: ') and 'Permission denied' in message
    assert 'dialout group' in message and 'sudo usermod -aG dialout $USER' in message
    with pytest.raises(TransportError) as absent:
        SerialTransport('/dev/does-not-exist-vt').connect()
    assert 'dialout' not in str(absent.value)  # only where permission is the problem


def test_read_returns_what_arrived_and_times_out(pty_pair) -> None:
    master, path = pty_pair
    with SerialTransport(path, read_timeout_s=0.05) as transport:
        assert transport.is_open
        os.write(master, b'hello world')
        data = b''
        while len(data) < 11:
            data += transport.read(4096)
        assert data == b'hello world'
        start = time.monotonic()
        assert transport.read() == b''
        assert time.monotonic() - start >= 0.04  # it waited for the timeout (and then returned)
        os.write(master, b'x' * 100)
        time.sleep(0.02)
        assert len(transport.read(10)) == 10  # max_bytes is honoured
    assert not transport.is_open


def test_vanished_device_raises_transport_error(pty_pair) -> None:
    master, path = pty_pair
    transport = SerialTransport(path, read_timeout_s=0.05)
    transport.connect()
    os.close(master)
    with pytest.raises(TransportError, match='read failed'):
        for _ in range(20):
            transport.read()
    assert not transport.is_open


def test_vanished_link_is_detected(tmp_path, pty_pair) -> None:
    """A by-id style link that disappears while the old pty stays quiet is a vanished device."""
    _, path = pty_pair
    link = tmp_path / 'ttyVT'
    os.symlink(path, link)
    transport = SerialTransport(str(link), read_timeout_s=0.02)
    transport.connect()
    assert transport.read() == b''
    link.unlink()
    with pytest.raises(TransportError, match='vanished'):
        transport.read()


def test_pyserial_url_loop() -> None:
    with SerialTransport('loop://', read_timeout_s=0.02) as transport:
        transport._serial.write(b'ping')
        assert transport.read() == b'ping'


def test_byte_feed_double() -> None:
    feed = ByteFeed(read_timeout_s=0.01)
    feed.available = False
    with pytest.raises(TransportError, match='absent'):
        feed.connect()
    feed.available = True
    with feed:
        feed.push(b'abcdef')
        assert feed.read(4) == b'abcd' and feed.read() == b'ef'
        assert feed.read() == b''
        feed.push_disconnect()
        with pytest.raises(TransportError, match='disconnected'):
            feed.read()
        assert not feed.is_open


def test_pyserial_url_socket_and_its_disconnect() -> None:
    """``socket://host:port`` (e.g. a board bridged over TCP): data, then the peer closing."""
    server = socket.socket()
    server.bind(('127.0.0.1', 0))
    server.listen(1)

    opened = threading.Event()

    def serve() -> None:
        connection, _ = server.accept()
        opened.wait(10.0)  # pyserial drains the socket on open: send once connect() has returned
        connection.sendall(b'frame bytes')
        time.sleep(0.1)
        connection.close()

    thread = threading.Thread(target=serve)
    thread.start()
    try:
        transport = SerialTransport(f'socket://127.0.0.1:{server.getsockname()[1]}', read_timeout_s=0.05)
        transport.connect()
        opened.set()
        reads: list[bytes] = []
        with pytest.raises(TransportError, match='disconnected'):
            for _ in range(40):
                reads.append(transport.read())
        assert b''.join(reads) == b'frame bytes'
        assert len([r for r in reads if r]) <= 2  # what arrived comes in one read, not byte by byte
    finally:
        thread.join()
        server.close()
