"""Byte sources: a pyserial port (the real thing) and an in-memory feed (the test double).

The driver owns a transport instead of subclassing ``serial.Serial`` (AnySkin's sensor class
subclasses it, and inherits its blocking, timeout-less defaults). Both classes here implement
:class:`ByteSource`, and a test compares their signatures with the protocol's, so the double
cannot drift from the real port.

Rules every implementation keeps: no I/O in the constructor (``connect()`` opens, ``close()``
closes, and ``with`` does both); every read has a timeout (``read`` returns ``b''`` when it
expires); every failure is a :class:`~vt_sensor_driver.errors.TransportError` naming the port.
"""

from __future__ import annotations

import collections
import contextlib
import errno
import os
import threading
import time
from types import TracebackType
from typing import Protocol, runtime_checkable

import serial

from vt_sensor_driver.errors import TransportError


@runtime_checkable
class ByteSource(Protocol):
    """What the reader thread needs from a device connection."""

    port: str

    @property
    def is_open(self) -> bool: ...

    def connect(self) -> None:
        """Open the device. :raises TransportError: naming the port, when it cannot be opened."""

    def close(self) -> None:
        """Close the device (idempotent)."""

    def read(self, max_bytes: int = 4096) -> bytes:
        """Return 1..``max_bytes`` bytes as soon as any arrive, or ``b''`` after the read timeout.

        :raises TransportError: when the device failed or vanished (the caller reconnects).
        """

    def __enter__(self) -> ByteSource: ...

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None: ...


def is_url(port: str) -> bool:
    """True for a pyserial URL (``socket://host:port``, ``loop://``, ``rfc2217://...``)."""
    return '://' in port


#: what a lab needs on day one: serial devices belong to the dialout group on Ubuntu
PERMISSION_HINT = (' (serial devices belong to the dialout group on Ubuntu: `sudo usermod -aG dialout $USER`, '
                   'then log out and in again)')


class SerialTransport:
    """A serial port or any pyserial URL, opened through :func:`serial.serial_for_url`.

    :param port: ``/dev/ttyUSB0``, a ``/dev/serial/by-id/...`` link, or a pyserial URL.
    :param baud: baud rate (ignored by ptys and sockets).
    :param read_timeout_s: longest a :meth:`read` blocks with no data, seconds.
    """

    def __init__(self, port: str, baud: int = 921600, read_timeout_s: float = 0.05) -> None:
        if not read_timeout_s > 0:
            raise ValueError(f'read_timeout_s must be positive, got {read_timeout_s}')
        self.port = port
        self.baud = baud
        self.read_timeout_s = read_timeout_s
        self._serial: serial.SerialBase | None = None
        self._readiness_only = False

    @property
    def is_open(self) -> bool:
        """True between a successful :meth:`connect` and :meth:`close` (or a failed read)."""
        return self._serial is not None and self._serial.is_open

    def connect(self) -> None:
        if self.is_open:
            return
        try:
            port = serial.serial_for_url(self.port, baudrate=self.baud, timeout=self.read_timeout_s,
                                         do_not_open=True)
            port.open()
        except (serial.SerialException, OSError, ValueError) as error:
            hint = PERMISSION_HINT if getattr(error, 'errno', None) == errno.EACCES else ''
            raise TransportError(self.port, f'cannot open: {error}{hint}') from error
        self._serial = port
        # pyserial's socket:// reports in_waiting as 0 or 1 (socket readable or not), not a byte count
        self._readiness_only = self.port.startswith('socket://')

    @staticmethod
    def _read_available(port: serial.SerialBase, max_bytes: int) -> bytes:
        """Whatever is already buffered, up to ``max_bytes``, without waiting (one recv on a socket)."""
        if max_bytes <= 0 or not port.in_waiting:
            return b''
        timeout = port.timeout
        port.timeout = 0  # non-blocking: pyserial's socket read returns what one recv gives
        try:
            return port.read(max_bytes)
        finally:
            port.timeout = timeout

    def close(self) -> None:
        port, self._serial = self._serial, None
        if port is None:
            return
        with contextlib.suppress(serial.SerialException, OSError):
            port.close()  # closing a vanished device fails; it is closed either way

    def read(self, max_bytes: int = 4096) -> bytes:
        port = self._serial
        if port is None:
            raise TransportError(self.port, 'read on a closed port (connect() first)')
        try:
            data = port.read(1)  # blocks up to read_timeout_s for the first byte
            if data:
                if self._readiness_only:
                    data += self._read_available(port, max_bytes - 1)
                else:
                    waiting = port.in_waiting
                    if waiting:
                        data += port.read(min(waiting, max_bytes - 1))
                return data
        except (serial.SerialException, OSError) as error:
            self.close()
            raise TransportError(self.port, f'read failed: {error}') from error
        if not is_url(self.port) and not os.path.exists(self.port):
            self.close()
            raise TransportError(self.port, 'device vanished (the path no longer exists)')
        return b''

    def __enter__(self) -> SerialTransport:
        self.connect()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.close()


class ByteFeed:
    """An in-memory :class:`ByteSource` for tests: chunks and faults pushed from the test thread.

    ``push(b'...')`` queues bytes (each push is one read); ``push_disconnect()`` makes the read
    after the queued bytes fail as a vanished device would; ``available = False`` makes
    ``connect`` fail, as an absent device does.

    :param port: the name used in error messages.
    :param read_timeout_s: longest a :meth:`read` blocks with nothing queued, seconds.
    """

    _DISCONNECT = object()

    def __init__(self, port: str = 'feed://', read_timeout_s: float = 0.05) -> None:
        self.port = port
        self.read_timeout_s = read_timeout_s
        self.available = True
        self.connects = 0
        self._open = False
        self._queue: collections.deque[object] = collections.deque()
        self._cond = threading.Condition()

    @property
    def is_open(self) -> bool:
        """True between :meth:`connect` and :meth:`close` (or a pushed disconnect)."""
        return self._open

    def push(self, data: bytes) -> None:
        """Queue ``data`` as the next read (longer than ``max_bytes``: the next reads)."""
        with self._cond:
            self._queue.append(bytes(data))
            self._cond.notify_all()

    def push_disconnect(self) -> None:
        """Make the read after the queued bytes fail as a vanished device would."""
        with self._cond:
            self._queue.append(self._DISCONNECT)
            self._cond.notify_all()

    def queued(self) -> int:
        """Reads still queued (bytes chunks and disconnects)."""
        with self._cond:
            return len(self._queue)

    def connect(self) -> None:
        if not self.available:
            raise TransportError(self.port, 'cannot open: device absent')
        self._open = True
        self.connects += 1

    def close(self) -> None:
        self._open = False

    def read(self, max_bytes: int = 4096) -> bytes:
        if not self._open:
            raise TransportError(self.port, 'read on a closed port (connect() first)')
        deadline = time.monotonic() + self.read_timeout_s
        with self._cond:
            while not self._queue:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return b''
                self._cond.wait(remaining)
            item = self._queue[0]
            if item is self._DISCONNECT:
                self._queue.popleft()
                self._open = False
                raise TransportError(self.port, 'read failed: device disconnected')
            assert isinstance(item, bytes)
            if len(item) > max_bytes:
                self._queue[0] = item[max_bytes:]
                return item[:max_bytes]
            self._queue.popleft()
            return item

    def __enter__(self) -> ByteFeed:
        self.connect()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.close()
