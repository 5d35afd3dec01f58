"""Device time -> host time: stamps that carry the device's sampling instant, not USB jitter.

A frame reaches the host some time after the device sampled it: a fixed floor (UART, USB
frames, driver) plus jitter (USB polling, scheduler). For each frame we know the device time
``d`` (microseconds, uint32, wraps every ~71.6 min) and the host receive time ``r`` on the
monotonic clock, so ``r - d`` is the clock offset plus that frame's latency. The smallest
values of ``r - d`` are the frames that had the floor latency; following them gives the
offset without the jitter (the standard minimum filter, as in NTP/PTP servo front ends).

:class:`ClockSync` keeps the minimum of ``r - d`` per bucket of device time (0.5 s) over a
sliding window (a few seconds) and fits a straight line through those minima, so a device
crystal that runs fast or slow (tens of ppm) is followed without lag. A frame is stamped at
``d + offset(d)``, never later than its receive time.

Restart rules (counted in :attr:`ClockSync.resets`): device time went backwards, jumped
forward more than the host clock advanced (plus a tolerance), or so much host time passed that
a wrap cannot be told from none; the caller also calls :meth:`ClockSync.reset` when the
sequence counter says the device restarted. Only ``time.monotonic_ns`` values go in; mapping
onto the node's clock is :func:`to_node_clock`.

Implausible device clocks: the restart rules catch device time running *ahead* of the host, but a
clock that falls behind (firmware printing ``millis()`` where ``micros()`` belongs, a stalled timer,
a constant) would otherwise map every frame near the first one's instant, because the minimum
filter takes the ever-growing ``r - d`` as latency. So when the latency above the floor stays over
``implausible_latency_s`` for ``implausible_hold_s`` of host time while device time advanced at
less than ``implausible_rate`` of host time over that window, the clock is declared implausible
(a host stall delivers a burst at one receive time and never sustains it; a backlog drained over a
UART or by a starved reader catching up does sustain it, but its device time runs *faster* than
the host's as it drains, so it keeps its device-time stamps)
(:attr:`ClockSync.implausible`, counted in :attr:`ClockSync.implausible_count`): the estimate
restarts and :meth:`ClockSync.map` returns receive times. A fresh estimate keeps running in the
background; once device time has advanced with host time (within ``reset_tolerance_s``) over
``recover_s`` of host time, its mapping is used again.
"""

from __future__ import annotations

import collections

DEVICE_TIME_MODULUS = 2**32  # microseconds
_HALF = 2**31


class ClockSync:
    """Running estimate of ``host_monotonic - device_time``; one instance per device stream.

    :param window_s: how much device time the line fit looks back over, seconds.
    :param bucket_s: device time per minimum bucket, seconds.
    :param reset_tolerance_s: a forward jump of device time larger than the host's elapsed
        time by more than this restarts the estimate, seconds.
    :param max_drift_ppm: the fitted drift is clipped to ±this, parts per million.
    :param implausible_latency_s: latency above the floor beyond which the device clock is suspect, seconds.
    :param implausible_hold_s: how long (host time) the latency must stay beyond that bound before
        stamps fall back to receive times, seconds.
    :param recover_s: host time over which device time must advance with host time before its
        mapping is trusted again, seconds.
    :param implausible_rate: device seconds per host second below which sustained latency means a
        clock that falls behind (``millis()``: 0.001, stalled: 0) rather than a draining backlog (> 1).
    """

    def __init__(
        self,
        window_s: float = 8.0,
        bucket_s: float = 0.5,
        reset_tolerance_s: float = 0.25,
        max_drift_ppm: float = 1000.0,
        implausible_latency_s: float = 0.5,
        implausible_hold_s: float = 1.0,
        recover_s: float = 2.0,
        implausible_rate: float = 0.5,
    ) -> None:
        if not (0 < bucket_s < window_s):
            raise ValueError(f'need 0 < bucket_s < window_s, got bucket_s={bucket_s}, window_s={window_s}')
        self._bucket_ns = int(bucket_s * 1e9)
        self._buckets: collections.deque[tuple[int, int]] = collections.deque(maxlen=max(2, int(window_s / bucket_s)))
        self._tolerance_us = reset_tolerance_s * 1e6
        self._max_drift = max_drift_ppm * 1e-6
        self.resets = 0
        self._late_bound_ns = int(implausible_latency_s * 1e9)
        self._hold_ns = int(implausible_hold_s * 1e9)
        self._recover_ns = int(recover_s * 1e9)
        self._slow_rate = implausible_rate
        #: whether stamps are receive times because the device clock fell behind the host's
        self.implausible = False
        #: how often the device clock was found implausible
        self.implausible_count = 0
        #: device seconds per host second measured when it was last found implausible
        self.implausible_rate = 1.0
        self._init_state()

    def _init_state(self) -> None:
        self._last_device_us: int | None = None
        self._last_receive_ns = 0
        self._device_ns = 0  # unwrapped device time since the last reset
        self._buckets.clear()
        self._bucket_start_ns = 0
        self._bucket_min: tuple[int, int] | None = None  # (device_ns, offset_ns) of the bucket's minimum
        self._all_min_ns: int | None = None
        self._fit: tuple[int, float, float] | None = None  # (reference device_ns, offset at ref, slope)
        self.offset_ns: int | None = None
        self.latency_ns = 0
        self._late_since: tuple[int, int] | None = None  # (receive_ns, device_ns) when latency went over the bound
        self._trial_start: tuple[int, int] | None = None  # (receive_ns, device_ns): start of the recovery window

    def reset(self) -> None:
        """Forget everything (device reset, reconnect to another device); counted in ``resets``."""
        if self._last_device_us is not None:
            self.resets += 1
        self._init_state()

    @property
    def device_ns(self) -> int:
        """Unwrapped device time of the last mapped frame, ns (continuous across the uint32 wrap;
        restarts with the estimate)."""
        return self._device_ns

    @property
    def drift_ppm(self) -> float:
        """How fast the device clock runs against the host's, ppm (from the fit; 0 before one)."""
        return -self._fit[2] * 1e6 if self._fit else 0.0

    def map(self, device_time_us: int, receive_ns: int) -> int:
        """Return the host monotonic time (ns) at which the device sampled this frame.

        :param device_time_us: the frame's device time, microseconds, 0..2**32-1.
        :param receive_ns: ``time.monotonic_ns()`` when the frame's bytes were read.
        """
        if self._last_device_us is None:
            self._device_ns = device_time_us * 1000
            self._bucket_start_ns = self._device_ns
        else:
            delta_us = (device_time_us - self._last_device_us) % DEVICE_TIME_MODULUS
            elapsed_us = (receive_ns - self._last_receive_ns) / 1000
            allowance = self._tolerance_us + self._max_drift * max(elapsed_us, 0.0)
            if delta_us >= _HALF or elapsed_us >= _HALF or delta_us > elapsed_us + allowance:
                self.reset()
                return self.map(device_time_us, receive_ns)
            self._device_ns += delta_us * 1000
        self._last_device_us = device_time_us
        self._last_receive_ns = receive_ns
        device_ns = self._device_ns
        raw = receive_ns - device_ns
        self._add_minimum(device_ns, raw)
        offset = self._predict(device_ns)
        if raw < offset:
            offset = raw  # faster than the estimate: the estimate was high
        self.offset_ns = offset
        self.latency_ns = raw - offset
        return self._plausibility(device_ns, receive_ns, device_ns + offset)

    def _plausibility(self, device_ns: int, receive_ns: int, mapped_ns: int) -> int:
        """Return ``mapped_ns``, or ``receive_ns`` while the device clock is implausible (module docstring)."""
        if self.latency_ns <= self._late_bound_ns:
            self._late_since = None
        elif self._late_since is None:
            self._late_since = (receive_ns, device_ns)
        elif receive_ns - self._late_since[0] >= self._hold_ns:
            host_elapsed = receive_ns - self._late_since[0]
            rate = (device_ns - self._late_since[1]) / host_elapsed
            if rate >= self._slow_rate and not self.implausible:  # a backlog draining: device time is fine
                self._late_since = (receive_ns, device_ns)
                return mapped_ns
            if not self.implausible:
                self.implausible, self.implausible_rate = True, rate
                self.implausible_count += 1
            self._init_state()  # the estimate is built on a clock that fell behind: start afresh
            self._device_ns = device_ns  # still this frame's (``device_ns`` is read after ``map``)
            return receive_ns
        if not self.implausible:
            return mapped_ns
        if self._trial_start is None:
            self._trial_start = (receive_ns, device_ns)
        elif receive_ns - self._trial_start[0] >= self._recover_ns:
            lag_ns = (receive_ns - self._trial_start[0]) - (device_ns - self._trial_start[1])
            if abs(lag_ns) <= self._tolerance_us * 1000:
                self.implausible = False
                return mapped_ns
            self._trial_start = (receive_ns, device_ns)
        return receive_ns

    def _add_minimum(self, device_ns: int, raw: int) -> None:
        if self._all_min_ns is None or raw < self._all_min_ns:
            self._all_min_ns = raw
        if device_ns - self._bucket_start_ns >= self._bucket_ns and self._bucket_min is not None:
            self._buckets.append(self._bucket_min)
            self._bucket_min = None
            self._bucket_start_ns = device_ns
            self._refit()
        if self._bucket_min is None or raw < self._bucket_min[1]:
            self._bucket_min = (device_ns, raw)

    def _refit(self) -> None:
        """Fit the offset line to the bucket minima (least-squares slope; needs two buckets)."""
        if len(self._buckets) < 2:
            return
        reference = self._buckets[-1][0]
        xs = [(d - reference) / 1e9 for d, _ in self._buckets]
        ys = [float(o - self._buckets[-1][1]) for _, o in self._buckets]
        count = len(xs)
        mean_x, mean_y = sum(xs) / count, sum(ys) / count  # seconds, ns
        sxx = sum((x - mean_x) ** 2 for x in xs)
        if sxx <= 0:
            return
        slope = sum((x - mean_x) * (y - mean_y) for x, y in zip(xs, ys, strict=True)) / sxx / 1e9  # ns per ns
        slope = max(-self._max_drift, min(self._max_drift, slope))
        # The lower support line with that slope: every bucket minimum lies on or above it, so
        # near-floor frames are stamped by the line rather than by their own (noisier) receive time.
        intercept = min(y - slope * 1e9 * x for x, y in zip(xs, ys, strict=True)) + self._buckets[-1][1]
        self._fit = (reference, intercept, slope)

    def _predict(self, device_ns: int) -> int:
        if self._fit is None:
            return self._all_min_ns  # type: ignore[return-value]
        reference, intercept, slope = self._fit
        return int(round(intercept + slope * (device_ns - reference)))


def to_node_clock(sample_monotonic_ns: int, receive_monotonic_ns: int, receive_node_ns: int) -> int:
    """Carry a monotonic-clock instant onto the node's clock through one paired reading.

    :param sample_monotonic_ns: the instant to convert (from :meth:`ClockSync.map`).
    :param receive_monotonic_ns: ``time.monotonic_ns()`` read together with ``receive_node_ns``.
    :param receive_node_ns: the node clock (``ctx.now_ns()``) at the same moment.
    :return: the instant on the node clock, ns (ROS time on the robot).
    """
    return receive_node_ns - (receive_monotonic_ns - sample_monotonic_ns)
