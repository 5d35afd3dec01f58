"""Fake device -> real pty -> DriverNode (real-time executor) -> probe, for every fault class.

The fake's ledger says which frames went out intact; a correct driver publishes exactly those,
in order, with their exact readings (``baseline_samples: 0``, factor 1: counts arrive
unchanged), and never anything else; its counters must match what was injected.
"""

from __future__ import annotations

import socket
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from vt_msgs_py.convert import stamp_to_ns
from vt_sensor_driver.fake_device import FakeDevice, Faults, FrameRecord, intact
from vt_sensor_driver.protocols.vt1 import encode_frame

RATE_HZ = 500.0


def run(harness, tmp_path: Path, faults: Faults, protocol: str = 'vt1', seconds: float = 1.0,
        rate_hz: float = RATE_HZ, seed: int = 7, drain: bool = True):
    # corrupted frames: the same bytes every run (see FakeDevice's ideal_clock), so that a CRC-16
    # collision cannot come and go; the stamp tests keep the device clock on the host's
    corrupting = bool(faults.bit_flips or faults.drop_bytes or faults.truncate)
    device = FakeDevice(protocol, 2, 9, rate_hz=rate_hz, faults=faults, seed=seed, link=str(tmp_path / 'ttyVT'),
                        ideal_clock=corrupting and not faults.clock_drift_ppm)
    device.open()
    h = harness({'port': device.path, 'protocol': protocol, 'baseline_samples': 0})
    assert h.spin_until(lambda: h.node.reader.connected), 'driver never connected'
    device.start()  # after the connect: pyserial flushes the input on open
    h.spin_for(seconds)
    # on a loaded machine the fake may fall behind its schedule: keep going until it sent its frames
    h.spin_until(lambda: device.counters['frames'] >= 0.9 * seconds * rate_hz, 10.0)
    device.stop_streaming(closing_frame=drain)  # an intact last frame: the gap count is exact
    expected = intact(device.ledger)
    if drain:
        h.spin_until(lambda: len(h.raw) >= len(expected), 3.0)
    assert h.spin_until(lambda: h.node.reader.reconnects >= device.counters['reopens'], 10.0), (
        f"{h.node.reader.reconnects} reconnects for {device.counters['reopens']} new ptys")  # the last new pty
    h.spin_for(0.1)
    h.node.reader.stop()  # before the device closes: its final close is not one of the faults counted
    device.close()
    return h, device


def published_equals(h, records: list[FrameRecord]) -> None:
    got = h.readings()
    assert len(got) == len(records), f'published {len(got)}, expected {len(records)}'
    for i, (reading, record) in enumerate(zip(got, records, strict=True)):
        assert np.array_equal(reading, record.readings), f'sample {i} (seq {record.seq}) differs'


def gaps_and_drops(ledger: list[FrameRecord]) -> tuple[int, int]:
    """Expected resyncs and seq drops, up to the last intact frame."""
    last = max(i for i, r in enumerate(ledger) if not r.fault)
    first = min(i for i, r in enumerate(ledger) if not r.fault)
    gaps, in_gap = 0, False
    for record in ledger[: last + 1]:
        if (record.garbage_before or record.fault) and not in_gap:
            gaps, in_gap = gaps + 1, True
        if not record.fault:
            in_gap = False
    drops = sum(1 for r in ledger[first : last + 1] if r.fault)
    return gaps, drops


def test_clean_stream(harness, tmp_path: Path) -> None:
    h, device = run(harness, tmp_path, Faults())
    assert device.counters['overflow'] == 0
    published_equals(h, device.ledger)
    stats = h.node.parser.stats
    assert stats.resyncs == 0 and stats.bytes_discarded == 0 and not stats.rejected
    assert h.node.sequence.dropped == 0


def test_garbage(harness, tmp_path: Path) -> None:
    h, device = run(harness, tmp_path, Faults(garbage=0.15))
    assert device.counters['overflow'] == 0 and device.counters['garbage_bursts'] > 30
    published_equals(h, intact(device.ledger))
    stats = h.node.parser.stats
    assert stats.resyncs == device.counters['garbage_bursts']
    assert stats.bytes_discarded == device.counters['garbage_bytes']
    assert h.node.sequence.dropped == 0


def _expected_reasons(ledger: list[FrameRecord]) -> dict[str, int]:
    reasons = {'crc': 0, 'layout': 0, 'reserved_flags': 0, 'bad_version': 0}
    for record in ledger:
        if record.fault != 'bit_flip':
            continue
        byte, bit = record.detail
        if byte in (0, 1):
            continue  # the sync is gone: skipped as noise, no rejection
        reason = {2: 'bad_version', 3: 'layout', 4: 'layout'}.get(byte)
        if byte == 5:
            reason = 'crc' if bit in (0, 1) else 'reserved_flags'
        reasons[reason or 'crc'] += 1
    return reasons


def test_bit_flips(harness, tmp_path: Path) -> None:
    h, device = run(harness, tmp_path, Faults(bit_flips=0.15))
    assert device.counters['bit_flip'] > 30
    published_equals(h, intact(device.ledger))
    gaps, drops = gaps_and_drops(device.ledger)
    stats = h.node.parser.stats
    assert h.node.sequence.dropped == drops
    assert stats.resyncs == gaps
    expected = _expected_reasons(device.ledger[: max(i for i, r in enumerate(device.ledger) if not r.fault)])
    for reason in ('crc', 'layout', 'reserved_flags'):
        assert stats.rejected.get(reason, 0) == expected[reason], reason
    assert stats.rejected.get('bad_version', 0) >= expected['bad_version']


@pytest.mark.parametrize('fault', ['drop_bytes', 'truncate'])
def test_dropped_bytes_and_truncated_frames(harness, tmp_path: Path, fault: str) -> None:
    h, device = run(harness, tmp_path, Faults(**{fault: 0.15}, garbage=0.05))
    assert device.counters[fault] > 30
    published_equals(h, intact(device.ledger))
    gaps, drops = gaps_and_drops(device.ledger)
    assert h.node.sequence.dropped == drops
    assert h.node.parser.stats.resyncs == gaps
    assert sum(h.node.parser.stats.rejected.values()) >= 1


def test_disconnect_and_reconnect_without_restart(harness, tmp_path: Path) -> None:
    h, device = run(harness, tmp_path, Faults(disconnect_every_s=0.4, reconnect_after_s=0.1, bit_flips=0.05),
                    seconds=1.5, rate_hz=300.0, drain=False)
    disconnects = device.counters['disconnects']
    assert disconnects >= 2 and device.counters['reopens'] >= disconnects - 1
    assert h.node.reader.disconnects == disconnects  # every vanishing was noticed ...
    assert h.node.reader.reconnects == device.counters['reopens']  # ... and every new pty reconnected
    good = intact(device.ledger)
    index = {r.readings.tobytes(): i for i, r in enumerate(device.ledger) if not r.fault}
    positions = [index.get(reading.tobytes()) for reading in h.readings()]
    assert None not in positions, 'published a sample the device never sent intact'
    assert positions == sorted(positions)  # in order, no duplicates
    seqs = [device.ledger[p].seq for p in positions]
    assert h.node.sequence.dropped == sum(b - a - 1 for a, b in zip(seqs, seqs[1:], strict=False))
    # samples came through in every connection, not just the first: split the ledger at the
    # disconnected runs; every connection but the last (which may end before the driver is back)
    segments, current = [], []
    for i, record in enumerate(device.ledger):
        if record.fault == 'disconnected':
            if current:
                segments.append(current)
            current = []
        else:
            current.append(i)
    assert len(segments) >= disconnects
    for segment in segments:
        assert any(segment[0] <= p <= segment[-1] for p in positions), f'nothing published from {segment[0]}..'
    assert len(positions) > 0.4 * len(good)


def test_clock_drift_is_taken_out_of_the_stamps(harness, tmp_path: Path) -> None:
    h, device = run(harness, tmp_path, Faults(clock_drift_ppm=600.0), seconds=3.0, rate_hz=200.0)
    published_equals(h, device.ledger)
    stamps = np.array([stamp_to_ns(m.header.stamp) for m in h.raw])
    truth = np.array([r.sample_ns for r in device.ledger]) + h.wall_minus_mono  # on the node clock
    error = (stamps - truth)[int(1.5 * 200):]  # after the estimator settled
    device_drift_ns = 600e-6 * 3e9  # 1.8 ms: what uncorrected device time would be off by
    spread = np.percentile(error, 99.5) - np.percentile(error, 0.5)
    assert spread < 0.25 * device_drift_ns
    assert abs(np.median(error)) < 1_000_000
    assert abs(h.node.clock.drift_ppm - 600.0) < 120.0
    assert np.all(np.diff(stamps) >= 0)  # never backwards (a refit may not move a stamp before its predecessor)


def test_device_time_and_seq_wrap_on_the_wire(harness, tmp_path: Path) -> None:
    device = FakeDevice('vt1', 2, 9, rate_hz=RATE_HZ, link=str(tmp_path / 'ttyVT'), start_seq=2**32 - 100,
                        start_device_time_us=2**32 - 150_000)
    device.open()
    h = harness({'port': device.path, 'baseline_samples': 0})
    assert h.spin_until(lambda: h.node.reader.connected)
    device.start()
    h.spin_for(0.6)
    device.stop_streaming()
    h.spin_until(lambda: len(h.raw) >= len(device.ledger))
    device.close()
    published_equals(h, device.ledger)
    assert h.node.sequence.resets == 0 and h.node.sequence.dropped == 0 and h.node.clock.resets == 0
    assert device.ledger[-1].seq < 1000 and device.ledger[-1].device_time_us < 10**6  # both wrapped
    stamps = np.array([stamp_to_ns(m.header.stamp) for m in h.raw])
    truth = np.array([r.sample_ns for r in device.ledger])
    # the wrap leaves no step in the stamps: a wrap taken wrongly steps them by minutes (2^32 us), while
    # the clock fit's refits move them by a few hundred us on a loaded machine (0.36 ms seen once)
    assert np.ptp((np.diff(stamps) - np.diff(truth))[50:]) < 1_000_000


@pytest.mark.parametrize('protocol', ['csv', 'anyskin'])
def test_text_and_anyskin_streams_with_garbage(harness, tmp_path: Path, protocol: str) -> None:
    """No checksum here: every sample published must be one the device sent intact, and every
    intact sample that no noise touched must be published."""
    h, device = run(harness, tmp_path, Faults(garbage=0.1), protocol=protocol, seconds=0.8, drain=False)
    h_readings = h.readings()
    assert device.counters['garbage_bursts'] > 10
    sent = {r.readings.astype(np.float32).tobytes() if protocol == 'anyskin' else r.readings.tobytes(): i
            for i, r in enumerate(device.ledger)}
    positions = [sent.get(r.astype(np.float32).tobytes() if protocol == 'anyskin' else r.tobytes()) for r in h_readings]
    assert None not in positions and positions == sorted(positions)
    untouched = {i for i, r in enumerate(device.ledger) if not r.fault and not r.garbage_before}
    if protocol == 'anyskin':  # the trailer resync also recovers the sample right after noise
        untouched |= {i for i, r in enumerate(device.ledger) if not r.fault and b'\r\n' not in r.garbage}
    missing = untouched - set(positions)
    assert not missing or max(missing) >= len(device.ledger) - 2, f'lost untouched samples {sorted(missing)[:5]}'
    assert h.node.parser.stats.resyncs >= 1


def _spread(values: np.ndarray) -> float:
    """p5..p95 width: the jitter, robust to the odd scheduling outlier of a loaded machine."""
    return float(np.percentile(values, 95) - np.percentile(values, 5))


def test_stamps_jitter_far_less_than_receive_times(harness, tmp_path: Path) -> None:
    """A USB-like link: every frame leaves the device 0..4 ms after it was sampled. Receive times
    carry that jitter (and the host's); device-time stamps do not."""
    h, device = run(harness, tmp_path, Faults(latency_jitter_s=0.004), seconds=3.0, rate_hz=100.0)
    published_equals(h, device.ledger)
    settled = slice(150, None)  # after the estimator's first 1.5 s
    truth = np.array([r.sample_ns for r in device.ledger]) + h.wall_minus_mono  # on the node clock
    stamps = np.array([stamp_to_ns(m.header.stamp) for m in h.raw])
    received = np.array(h.receive_ns)  # node clock when the sample reached a subscriber
    injected = np.array([r.write_ns - r.sample_ns for r in device.ledger])
    stamp_jitter = _spread((stamps - truth)[settled])
    receive_jitter = _spread((received - truth)[settled])
    assert _spread(injected[settled]) > 2_500_000  # the link really jittered by ~3.6 ms (p5..p95)
    assert receive_jitter > 2_500_000  # ... and so did the receive times
    assert stamp_jitter < 0.2 * receive_jitter, (stamp_jitter, receive_jitter)  # the stamps did not
    assert np.all(stamps <= received) and np.all(np.diff(stamps) >= 0)


def test_device_reboot_on_reconnect_restarts_seq_and_clock(harness, tmp_path: Path) -> None:
    """The board reboots with every reconnect: seq and device time start again at 0. Each restart is
    counted once as a device reset and restarts the clock estimate; stamps still never run backwards."""
    h, device = run(harness, tmp_path, Faults(disconnect_every_s=0.4, reconnect_after_s=0.1, reset_on_reconnect=True),
                    seconds=1.5, rate_hz=300.0, drain=False)
    assert device.counters['reopens'] >= 2
    index = {r.readings.tobytes(): i for i, r in enumerate(device.ledger) if not r.fault}
    positions = [index.get(reading.tobytes()) for reading in h.readings()]
    assert None not in positions and positions == sorted(positions)
    seqs = [device.ledger[p].seq for p in positions]
    restarts = sum(1 for a, b in zip(seqs, seqs[1:], strict=False) if b <= a)
    assert restarts >= 1
    assert h.node.sequence.resets == restarts and h.node.clock.resets == restarts
    assert h.node.sequence.dropped == sum(b - a - 1 for a, b in zip(seqs, seqs[1:], strict=False) if b > a)
    stamps = np.array([stamp_to_ns(m.header.stamp) for m in h.raw])
    assert np.all(np.diff(stamps) >= 0)


def test_reconnects_to_a_socket_url_without_restarting(harness) -> None:
    """The driver on ``socket://`` (a board behind a TCP bridge): the bridge drops the connection
    between two bursts; every frame of both is published once, in order, and the reconnect is counted."""
    server = socket.socket()
    server.bind(('127.0.0.1', 0))
    server.listen(2)
    server.settimeout(10.0)
    frames = [encode_frame(np.full((2, 9, 3), seq - 20), seq, 1_000_000 + seq * 20_000) for seq in range(40)]
    finished = threading.Event()

    harnesses: list = []

    def serve() -> None:
        for k, burst in enumerate((frames[:20], frames[20:]), start=1):
            connection, _ = server.accept()
            with connection:
                # pyserial drains the socket on open: send once the driver's reader counts this connect
                deadline = time.monotonic() + 10.0
                while not (harnesses and harnesses[0].node.reader.connects >= k) and time.monotonic() < deadline:
                    time.sleep(0.005)
                for frame in burst:
                    connection.sendall(frame)
                    time.sleep(0.005)
                time.sleep(0.1)
        finished.wait(10.0)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        h = harness({'port': f'socket://127.0.0.1:{server.getsockname()[1]}', 'baseline_samples': 0})
        harnesses.append(h)
        assert h.spin_until(lambda: len(h.raw) >= 40, 10.0), len(h.raw)
        assert [int(r[0, 0, 0]) for r in h.readings()] == list(range(-20, 20))
        assert h.node.reader.reconnects >= 1 and h.node.sequence.dropped == 0 and h.node.sequence.resets == 0
    finally:
        finished.set()
        thread.join(5.0)
        server.close()
