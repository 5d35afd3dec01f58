"""The reader thread: keeps a :class:`~vt_sensor_driver.transport.ByteSource` connected.

USB serial adapters vanish (a cable knock, a re-enumeration, an ESP32 brown-out); the node
must survive that without a restart. :class:`ReconnectingReader` opens the source, reads with
its timeout and hands every chunk, with its ``time.monotonic_ns()`` receive time, to a
callback; when the open or a read fails it closes the source and tries again with
exponential backoff (``backoff_s``, doubling up to ``backoff_max_s``, back to ``backoff_s``
after a connection that delivered data), until :meth:`stop`. Its state and counters are read
by the node's diagnostics from another thread; they are plain ints and a bool written by
this thread only.
"""

from __future__ import annotations

import collections
import logging
import os
import threading
import time
from collections.abc import Callable

from vt_sensor_driver.errors import TransportError
from vt_sensor_driver.transport import ByteSource

_LOG = logging.getLogger('vt_sensor_driver.source')

#: chunk, receive time (``time.monotonic_ns()``)
ChunkCallback = Callable[[bytes, int], None]
#: connected, reason
StateCallback = Callable[[bool, str], None]


class ReconnectingReader:
    """Read a byte source on a thread, reconnecting with backoff.

    :param make_source: builds a fresh, unopened source for each connection attempt.
    :param on_chunk: called on the reader thread with each chunk and its receive time.
    :param on_state: called on the reader thread with ``(True, port)`` after a connect and
        ``(False, reason)`` after a disconnect or failed attempt (optional).
    :param backoff_s: first wait after a failure, seconds.
    :param backoff_max_s: longest wait between attempts, seconds.
    :param on_idle: called after each read that timed out (optional; e.g. to expire requests).
    :param logger: where connection events are logged (default: this module's logger).
    :param realtime_priority: run the reader thread under ``SCHED_FIFO`` at this priority (1-99),
        so a frame is read the moment it arrives instead of when the scheduler gets round to it
        (byte-to-publish p99 on a loaded PC); 0: normal scheduling. Needs ``CAP_SYS_NICE`` or an
        ``rtprio`` limit; refused, the thread reads at normal priority and says so once.
    """

    def __init__(
        self,
        make_source: Callable[[], ByteSource],
        on_chunk: ChunkCallback,
        on_state: StateCallback | None = None,
        backoff_s: float = 0.1,
        backoff_max_s: float = 2.0,
        on_idle: Callable[[], None] | None = None,
        logger: logging.Logger | None = None,
        realtime_priority: int = 0,
    ) -> None:
        if not (0 < backoff_s <= backoff_max_s):
            raise ValueError(f'need 0 < backoff_s <= backoff_max_s, got {backoff_s}, {backoff_max_s}')
        self._make_source = make_source
        self._on_chunk = on_chunk
        self._on_state = on_state
        self._on_idle = on_idle
        self.backoff_s = backoff_s
        self.backoff_max_s = backoff_max_s
        self._log = logger or _LOG
        if not 0 <= realtime_priority <= 99:
            raise ValueError(f'realtime_priority must be 0 (off) or 1..99, got {realtime_priority}')
        self.realtime_priority = realtime_priority
        #: whether the reader thread got SCHED_FIFO (False when off, refused or not started yet)
        self.realtime = False
        #: whether the kernel refused ``realtime_priority``
        self.realtime_refused = False
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.connected = False
        self.connects = 0
        self.disconnects = 0
        self.failed_attempts = 0
        self.callback_errors = 0
        self.bytes_read = 0
        self.last_error = ''
        #: the most recent waits between attempts, seconds (newest last), for diagnostics and tests
        self.recent_backoffs_s: collections.deque[float] = collections.deque(maxlen=32)
        self._warned = False

    @property
    def reconnects(self) -> int:
        """Successful connections after the first one."""
        return max(0, self.connects - 1)

    def start(self) -> None:
        """Start the thread (idempotent). No I/O happens before this call."""
        if self._thread is not None:
            return
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name='vt-sensor-reader', daemon=True)
        self._thread.start()

    def stop(self, timeout_s: float = 2.0) -> None:
        """Ask the thread to finish and wait for it (at most one read timeout plus ``timeout_s``)."""
        self._stop.set()
        thread, self._thread = self._thread, None
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout_s)
            if thread.is_alive():
                self._log.warning('reader thread did not stop within %.1f s', timeout_s)

    def _run(self) -> None:
        if self.realtime_priority:
            self._enter_realtime()
        backoff = self.backoff_s
        while not self._stop.is_set():
            source = self._make_source()
            try:
                source.connect()
            except TransportError as error:
                self.failed_attempts += 1
                self._note_failure(str(error))
                backoff = self._wait(backoff)
                continue
            self.connected = True
            self.connects += 1
            self._warned = False  # the next outage is worth a warning again
            self._log.info('connected to %s%s', source.port, '' if self.connects == 1 else ' (reconnected)')
            self._state(True, source.port)
            delivered = self._pump(source)
            source.close()
            self.connected = False
            if self._stop.is_set():
                break
            self.disconnects += 1
            self._state(False, self.last_error)
            if delivered:
                backoff = self.backoff_s
            backoff = self._wait(backoff)

    def _enter_realtime(self) -> None:
        """Put this thread (pid 0: the calling thread on Linux) under SCHED_FIFO, or say why not."""
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.realtime_priority))
        except (AttributeError, OSError) as error:  # not Linux, or no CAP_SYS_NICE / rtprio limit
            reason = getattr(error, 'strerror', None) or str(error)
            self._log.warning('realtime_priority %d refused (%s): reading at normal priority; allow it with '
                              "an rtprio limit ('@realtime - rtprio 99' in /etc/security/limits.conf) "
                              'or CAP_SYS_NICE', self.realtime_priority, reason)
            self.realtime_refused = True
            return
        self.realtime = True
        self._log.info('reader thread runs SCHED_FIFO at priority %d', self.realtime_priority)

    def _wait(self, backoff: float) -> float:
        """Wait ``backoff`` seconds (or until stop) before the next attempt; return the next backoff."""
        self.recent_backoffs_s.append(backoff)
        self._stop.wait(backoff)
        return min(backoff * 2, self.backoff_max_s)

    def _pump(self, source: ByteSource) -> bool:
        """Read until stop or failure; True if any byte arrived."""
        delivered = False
        while not self._stop.is_set():
            try:
                data = source.read(4096)
            except TransportError as error:
                self.last_error = str(error)
                self._log.warning('%s; reconnecting', error)
                return delivered
            received = time.monotonic_ns()
            if not data:
                self._call(self._on_idle)
                continue
            delivered = True
            self.bytes_read += len(data)
            self._call(self._on_chunk, data, received)
        return delivered

    def _note_failure(self, reason: str) -> None:
        self.last_error = reason
        if not self._warned:
            self._warned = True
            self._log.warning('%s; retrying with backoff up to %.1f s', reason, self.backoff_max_s)
        else:
            self._log.debug('%s', reason)
        self._state(False, reason)

    def _state(self, connected: bool, reason: str) -> None:
        self._call(self._on_state, connected, reason)

    def _call(self, callback: Callable[..., None] | None, *args: object) -> None:
        if callback is None:
            return
        try:
            callback(*args)
        except Exception:  # noqa: BLE001 - a callback bug must not kill the reader; counted and logged
            self.callback_errors += 1
            self._log.exception('reader callback %s failed', getattr(callback, '__qualname__', callback))
