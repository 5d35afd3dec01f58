"""Counts -> baseline-subtracted microtesla -> [-1, 1], as the Visible Touch paper normalizes.

Per channel (pad, taxel, axis), docs/serial-protocol.md "Normalization":

1. convert counts with ``counts_to_microtesla`` (per sensor model);
2. subtract the baseline, the mean of the first ``baseline_samples`` readings (the magnet and
   the earth's field at rest), re-recorded on request (:meth:`Normalizer.request_zero`, behind
   the node's ``zero`` service at the start of every episode);
3. divide by the channel's scale (max-abs over a demonstration dataset, from the scale file)
   and clip to [-1, 1].

The reader thread calls :meth:`Normalizer.process` for each sample while the executor thread
requests re-zeroing, so the state is guarded by one lock. While a re-zero is collecting, the
old baseline stays in force (the stream does not stop); the request's
:class:`~vt_runtime.context.Future` completes on the sample that puts the new baseline in
place, so a caller that awaits it sees zeroed readings from then on.
"""

from __future__ import annotations

import threading

import numpy as np

from vt_runtime.context import Future
from vt_sensor_driver.errors import ZeroAbortedError


class Normalizer:
    """Thread-safe baseline and scale state for one sensor link.

    :param shape: ``(P, N, 3)`` of the readings.
    :param counts_to_microtesla: microtesla per count.
    :param baseline_samples: readings averaged into a baseline; 0 takes none (readings are
        counts × factor, published from the first sample).
    :param scale: ``(P, N, 3)`` positive per-channel scale, microtesla, or ``None`` (then
        :meth:`process` returns no normalized readings).
    """

    def __init__(
        self,
        shape: tuple[int, int, int],
        counts_to_microtesla: float,
        baseline_samples: int,
        scale: np.ndarray | None = None,
    ) -> None:
        if baseline_samples < 0:
            raise ValueError(f'baseline_samples must be >= 0, got {baseline_samples}')
        if scale is not None:
            scale = np.asarray(scale, dtype=np.float64)
            if scale.shape != shape or not np.all(np.isfinite(scale)) or not np.all(scale > 0):
                raise ValueError(f'scale must be a positive finite array of shape {shape}, got shape {scale.shape}')
        self.shape = shape
        self.factor = float(counts_to_microtesla)
        self.baseline_samples = baseline_samples
        self.scale = scale
        self._lock = threading.Lock()
        self._baseline: np.ndarray | None = np.zeros(shape) if baseline_samples == 0 else None
        self._sum = np.zeros(shape)
        self._count = 0
        self._collecting = baseline_samples > 0
        self._pending: list[Future] = []
        self.baselines_taken = 0

    @property
    def has_baseline(self) -> bool:
        """True once a baseline is in force (the raw topic is published from then on)."""
        with self._lock:
            return self._baseline is not None

    @property
    def collecting(self) -> bool:
        """True while a baseline (initial or re-zero) is being averaged."""
        with self._lock:
            return self._collecting

    def baseline(self) -> np.ndarray | None:
        """A copy of the baseline in force, microtesla, or ``None`` before the first one."""
        with self._lock:
            return None if self._baseline is None else self._baseline.copy()

    def request_zero(self) -> Future:
        """Start re-recording the baseline from the next ``baseline_samples`` readings.

        Requests made while one is collecting share it. The future's result is the new
        baseline (``(P, N, 3)`` microtesla) once it is in force; :meth:`cancel_pending` fails it.

        :raises ValueError: when ``baseline_samples`` is 0 (there is no baseline to re-record).
        """
        if self.baseline_samples == 0:
            raise ValueError('baseline_samples is 0: this node takes no baseline, so there is nothing to zero')
        future = Future()
        with self._lock:
            if not self._collecting:
                self._collecting = True
                self._sum[...] = 0.0
                self._count = 0
            self._pending.append(future)
        return future

    def withdraw(self, future: Future) -> None:
        """Give up on one zero request (its caller timed out).

        When nobody else waits for it and a baseline is already in force, the collection stops
        and the old baseline stays: a re-zero must not land later, in the middle of a contact.
        """
        with self._lock:
            if future in self._pending:
                self._pending.remove(future)
            if not self._pending and self._baseline is not None and self._collecting:
                self._collecting = False

    def cancel_pending(self, reason: str) -> None:
        """Fail every waiting zero request (node shutdown), with ``ZeroAbortedError(reason)``."""
        with self._lock:
            pending, self._pending = self._pending, []
        for future in pending:
            future.set_exception(ZeroAbortedError(reason))

    def process(self, counts: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None]:
        """Convert one sample.

        :param counts: ``(P, N, 3)`` raw readings in counts, chip axes.
        :return: ``(raw, normalized)``: baseline-subtracted microtesla (``None`` before the first
            baseline exists) and scaled, clipped readings (``None`` without a scale file or a
            baseline).
        """
        microtesla = counts * self.factor
        completed: list[Future] = []
        with self._lock:
            if self._collecting:
                self._sum += microtesla
                self._count += 1
                if self._count >= self.baseline_samples:
                    self._baseline = self._sum / self._count
                    self._collecting = False
                    self.baselines_taken += 1
                    completed, self._pending = self._pending, []
            baseline = self._baseline
            new_baseline = baseline.copy() if completed else None
        for future in completed:
            future.set_result(new_baseline)
        if baseline is None:
            return None, None
        raw = microtesla - baseline
        if self.scale is None:
            return raw, None
        return raw, np.clip(raw / self.scale, -1.0, 1.0)
