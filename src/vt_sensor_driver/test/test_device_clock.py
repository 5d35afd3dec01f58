"""Device clocks over a real pty: implausible clocks fall back to receive times; the offset across the wrap.

Fake device -> pty -> DriverNode (real-time executor) -> probe, as in test_end_to_end.py.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from vt_msgs_py.convert import stamp_to_ns
from vt_sensor_driver.fake_device import FakeDevice, Faults

RATE_HZ = 50.0


def stream(harness, tmp_path: Path, device: FakeDevice, seconds: float):
    device.open()
    h = harness({'port': device.path, 'protocol': device.protocol, 'baseline_samples': 0})
    assert h.spin_until(lambda: h.node.reader.connected), 'driver never connected'
    device.start()  # after the connect: pyserial flushes the input on open
    h.spin_for(seconds)
    device.stop_streaming()
    h.spin_until(lambda: len(h.raw) >= len(device.ledger), 3.0)
    h.node.reader.stop()
    device.close()
    return h


@pytest.mark.parametrize(('protocol', 'clock_scale'), [('csv', 0.001), ('vt1', 0.0)], ids=['millis', 'constant'])
def test_an_implausible_device_clock_falls_back_to_receive_times(harness, tmp_path: Path, protocol: str,
                                                                 clock_scale: float) -> None:
    """Firmware sending ``millis()`` as ``device_time_us``, or a constant: without the fallback
    every stamp lands within milliseconds of the first one, with the status OK."""
    device = FakeDevice(protocol, 2, 9, rate_hz=RATE_HZ, faults=Faults(clock_scale=clock_scale),
                        link=str(tmp_path / 'ttyVT'), start_device_time_us=7_000_000)
    h = stream(harness, tmp_path, device, 3.5)
    assert len(h.raw) == len(device.ledger) > 2.5 * RATE_HZ
    stamps = np.array([stamp_to_ns(m.header.stamp) for m in h.raw])
    truth = np.array([r.sample_ns for r in device.ledger]) + h.wall_minus_mono  # on the node clock
    received = np.array(h.receive_ns)
    after = slice(int(2.0 * RATE_HZ), None)  # detected ~1.5 s in (0.5 s over the bound, held 1 s)
    assert np.ptp(stamps[after]) > 0.9 * np.ptp(truth[after])  # not collapsed onto one instant
    assert abs(np.median(np.diff(stamps[after])) - 1e9 / RATE_HZ) < 3_000_000
    assert np.median(np.abs(stamps - truth)[after]) < 20_000_000  # receive times: the link latency
    assert np.all(stamps <= received) and np.all(np.diff(stamps) >= 0)
    assert h.node.clock.implausible and h.node.clock.implausible_count == 1
    status = h.status()
    assert status['_level'] == '1' and 'device clock implausible' in status['_message']
    # the status says the rate it measured: millis() advances 0.001 s per host second, give or take
    # the host's scheduling over the window (0.000999 under a loaded CI run)
    measured = re.search(r'it advanced (\S+) s per host second', status['_message'])
    assert measured is not None and float(measured[1]) == pytest.approx(clock_scale, rel=0.05, abs=1e-9)
    assert status['clock_implausible'] == '1' and 'implausible' in status['stamp_source']


def test_a_sane_device_clock_is_trusted(harness, tmp_path: Path) -> None:
    device = FakeDevice('csv', 2, 9, rate_hz=RATE_HZ, link=str(tmp_path / 'ttyVT'))
    h = stream(harness, tmp_path, device, 2.2)
    assert not h.node.clock.implausible and h.node.clock.implausible_count == 0
    status = h.status()
    assert status['stamp_source'] == 'device time' and status['clock_implausible'] == '0'
    assert 'device clock tracked' in status['_message']


def test_clock_offset_is_continuous_across_the_device_time_wrap(harness, tmp_path: Path) -> None:
    """README: the change of ``clock_offset_s`` over time is the drift; the uint32 wrap (every
    71.6 min) must not step it by 2^32 us."""
    device = FakeDevice('vt1', 2, 9, rate_hz=100.0, link=str(tmp_path / 'ttyVT'),
                        start_device_time_us=2**32 - 1_500_000)  # wraps 1.5 s in
    h = stream(harness, tmp_path, device, 3.3)
    sample_ns = np.array([r.sample_ns for r in device.ledger])
    offsets, wrapped = [], []
    for array in h.diagnostics:
        for status in array.status:
            values = {kv.key: kv.value for kv in status.values}
            if status.name.endswith(': sensor') and values.get('clock_offset_s', 'n/a') != 'n/a':
                at_mono = stamp_to_ns(array.header.stamp) - h.wall_minus_mono
                last = device.ledger[max(0, int(np.searchsorted(sample_ns, at_mono)) - 1)]
                offsets.append(float(values['clock_offset_s']))
                wrapped.append(last.device_time_us < 2**31)
    assert False in wrapped and True in wrapped, wrapped  # statuses from before and after the wrap
    assert h.node.clock.resets == 0
    assert np.ptp(offsets) < 0.005, offsets  # not 4294.967 s
