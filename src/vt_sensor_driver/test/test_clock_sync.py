"""Device-time -> host-time mapping: jitter rejection, drift, wraps and resets (synthetic clocks)."""

from __future__ import annotations

import numpy as np

from vt_sensor_driver.clock_sync import ClockSync, to_node_clock

RATE_HZ = 100.0
FLOOR_NS = 300_000  # 0.3 ms: the fixed part of the link latency


def simulate(seconds: float, drift_ppm: float = 0.0, start_device_us: int = 5_000_000, seed: int = 0,
             sync: ClockSync | None = None, t0_ns: int = 10**12) -> tuple[ClockSync, np.ndarray, np.ndarray, np.ndarray]:
    """Return (sync, true sample times, receive times, stamps), host monotonic ns."""
    rng = np.random.default_rng(seed)
    sync = sync or ClockSync()
    n = int(seconds * RATE_HZ)
    true = t0_ns + (np.arange(n) * 1e9 / RATE_HZ).astype(np.int64)
    jitter = rng.exponential(800_000, n).astype(np.int64)  # mean 0.8 ms
    jitter[rng.random(n) < 0.02] += 8_000_000  # and a few 8 ms USB stalls
    receive = true + FLOOR_NS + jitter
    device = (start_device_us + ((true - t0_ns) / 1000 * (1 + drift_ppm * 1e-6)).astype(np.int64)) % 2**32
    stamps = np.array([sync.map(int(d), int(r)) for d, r in zip(device, receive, strict=True)])
    return sync, true, receive, stamps


def test_stamps_reject_link_jitter() -> None:
    _, true, receive, stamps = simulate(6.0)
    settled = slice(int(RATE_HZ), None)  # after the first second
    naive_error = receive[settled] - true[settled]
    error = stamps[settled] - true[settled]
    assert np.all(stamps <= receive)  # never later than the bytes arrived
    assert np.std(naive_error) > 1_000_000  # the receive times jitter by > 1 ms ...
    assert np.std(error) < 30_000  # ... the stamps by < 30 us
    assert abs(np.median(error) - FLOOR_NS) < 100_000  # and sit on the latency floor


def test_drift_is_followed() -> None:
    sync, true, _, stamps = simulate(10.0, drift_ppm=400.0)
    error = stamps[int(2 * RATE_HZ):] - true[int(2 * RATE_HZ):]
    assert abs(sync.drift_ppm - 400.0) < 40.0
    assert np.ptp(error - np.median(error)) < 200_000  # < 0.2 ms although the clocks part by 4 ms
    assert sync.resets == 0


def test_device_time_wrap_is_seamless() -> None:
    start = 2**32 - 1_500_000  # wraps 1.5 s in
    sync, true, _, stamps = simulate(4.0, start_device_us=start)
    assert sync.resets == 0
    gaps = np.diff(stamps[int(RATE_HZ):])  # after the first second's warm-up; the wrap is at 1.5 s
    assert np.all(np.abs(gaps - 10_000_000) < 100_000)  # 100 Hz stamps straight through the wrap


def test_device_time_going_backwards_restarts_the_estimate() -> None:
    sync = ClockSync()
    for i in range(50):
        sync.map(10_000_000 + i * 10_000, 10**12 + i * 10_000_000 + 500_000)
    stamp = sync.map(1_000, 10**12 + 50 * 10_000_000 + 400_000)  # rebooted: time near 0
    assert sync.resets == 1
    assert stamp == 10**12 + 50 * 10_000_000 + 400_000  # a fresh estimate: its own receive time


def test_forward_jump_and_long_silence_restart_the_estimate() -> None:
    sync = ClockSync()
    sync.map(0, 10**12)
    sync.map(10_000, 10**12 + 10_000_000)
    sync.map(10_000 + 30_000_000, 10**12 + 20_000_000)  # device 30 s ahead after 10 ms of host time
    assert sync.resets == 1
    sync.map(10_000 + 30_010_000, 10**12 + 30_000_000)
    sync.map(5_000, 10**12 + 30_000_000 + 3 * 3600 * 10**9)  # 3 h of silence: a wrap cannot be told
    assert sync.resets == 2


def test_explicit_reset_counts_only_after_data() -> None:
    sync = ClockSync()
    sync.reset()
    assert sync.resets == 0
    sync.map(1, 2)
    sync.reset()
    assert sync.resets == 1 and sync.offset_ns is None


def test_to_node_clock() -> None:
    # sampled 2 ms before the paired reading: 2 ms before the node time of that reading
    assert to_node_clock(1_000_000_000, 1_002_000_000, 1_700_000_000_000_000_000) == 1_699_999_999_998_000_000


def feed_clock(sync: ClockSync, seconds: float, device_us_per_s: float, t0_ns: int = 10**12,
               start_us: int = 1_000_000, rate_hz: float = 50.0) -> tuple[np.ndarray, np.ndarray]:
    """Frames at ``rate_hz`` with a device clock advancing ``device_us_per_s``; (receive, stamps)."""
    n = int(seconds * rate_hz)
    receive = t0_ns + (np.arange(n) * 1e9 / rate_hz).astype(np.int64) + 300_000
    device = (start_us + np.arange(n) / rate_hz * device_us_per_s).astype(np.int64) % 2**32
    stamps = np.array([sync.map(int(d), int(r)) for d, r in zip(device, receive, strict=True)])
    return receive, stamps


def test_a_stalled_device_clock_falls_back_to_receive_times() -> None:
    sync = ClockSync()
    receive, stamps = feed_clock(sync, 4.0, device_us_per_s=0.0)  # constant device time
    assert sync.implausible and sync.implausible_count == 1 and sync.implausible_rate == 0.0
    late = slice(int(1.6 * 50), None)  # detected after 0.5 s over the bound + 1 s held
    assert np.array_equal(stamps[late], receive[late])  # not the first frame's instant
    assert np.ptp(stamps[: int(1.4 * 50)]) < 1_000_000  # before the detection they did collapse
    assert sync.resets == 0


def test_a_millisecond_device_clock_falls_back_and_reports_its_rate() -> None:
    sync = ClockSync()
    receive, stamps = feed_clock(sync, 4.0, device_us_per_s=1000.0)  # millis() sent as micros
    assert sync.implausible and sync.implausible_count == 1
    assert abs(sync.implausible_rate - 0.001) < 0.0002
    assert np.array_equal(stamps[int(1.6 * 50):], receive[int(1.6 * 50):])
    assert np.all(np.diff(stamps) >= 0)


def test_a_host_stall_does_not_make_the_clock_implausible() -> None:
    sync = ClockSync()
    feed_clock(sync, 2.0, device_us_per_s=1e6)
    # the reader was not scheduled for 3 s: 150 frames arrive in one burst, all at the same time
    burst = 10**12 + 5 * 10**9
    burst_stamps = np.array([sync.map(3_000_000 + i * 20_000, burst) for i in range(150)])
    receive, stamps = feed_clock(sync, 3.0, device_us_per_s=1e6, t0_ns=burst + 20_000_000, start_us=6_020_000)
    assert not sync.implausible and sync.implausible_count == 0
    # device time still used: the burst keeps its sampling instants (not the one receive time) ...
    assert np.all(np.abs(np.diff(burst_stamps) - 20_000_000) < 2_000_000)
    # ... and so do the frames after it (the stalled bucket minima tilt the fit by a few ms for a window)
    assert np.all(np.abs(stamps - receive) < 10_000_000) and abs(np.median(np.diff(stamps)) - 20_000_000) < 100_000


def test_recovers_once_the_device_clock_keeps_pace_again() -> None:
    sync = ClockSync()
    feed_clock(sync, 3.0, device_us_per_s=1000.0)
    assert sync.implausible
    # the firmware is fixed and the board keeps running (no seq reset): micros from here on
    receive, stamps = feed_clock(sync, 4.0, device_us_per_s=1e6, t0_ns=10**12 + 3 * 10**9, start_us=4_000_000)
    assert not sync.implausible and sync.implausible_count == 1
    trusted = stamps[int(2.5 * 50):]  # a 2 s window proves the pace
    assert np.all(trusted <= receive[int(2.5 * 50):])
    assert np.all(np.abs(trusted - receive[int(2.5 * 50):]) < 100_000)


def test_a_backlog_drained_faster_than_real_time_keeps_device_time_stamps() -> None:
    """After a 3 s host stall the 150 queued frames arrive at 2x real time (a UART draining, a starved
    reader catching up): latency stays high for 3 s, but device time runs ahead of host time, so
    the frames keep their sampling instants instead of their late receive times."""
    sync = ClockSync()
    feed_clock(sync, 2.0, device_us_per_s=1e6)
    t_stall = 10**12 + 2 * 10**9
    true = t_stall + np.arange(300) * 20_000_000                         # sampled on time, 50 Hz
    receive = t_stall + 3 * 10**9 + np.arange(300) * 10_000_000          # from 3 s late, 2 frames per 20 ms
    receive = np.maximum(receive, true + 300_000)                        # never before it was sent
    device = 3_000_000 + (true - t_stall) // 1000                        # feed_clock ended at 2.98 s of device time
    stamps = np.array([sync.map(int(d), int(r)) for d, r in zip(device, receive, strict=True)])
    assert not sync.implausible and sync.implausible_count == 0
    assert np.max(np.abs(stamps - true)) < 10_000_000  # within the usual few ms of the sampling instant
