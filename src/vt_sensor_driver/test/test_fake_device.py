"""The fake device and its signal models: faults as recorded, links, presses, bag replay, monitor."""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest

from vt_msgs_py.bag import BagWriter
from vt_msgs_py.convert import numpy_to_taxels
from vt_msgs_py.errors import BagError, ConfigError
from vt_sensor_driver.cli import main as vt_sensor
from vt_sensor_driver.fake_device import FakeDevice, Faults, corrupted, intact
from vt_sensor_driver.protocols import make_parser
from vt_sensor_driver.protocols.vt1 import encode_frame
from vt_sensor_driver.signal_model import BagSignal, Press, SignalModel, parse_press
from vt_sensor_driver.transport import SerialTransport


def read_all(port: SerialTransport, seconds: float) -> bytes:
    data = bytearray()
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        data += port.read()
    return bytes(data)


def test_faults_validation() -> None:
    with pytest.raises(ValueError, match='probability'):
        Faults(garbage=1.5)
    with pytest.raises(ValueError, match='exceed 1'):
        Faults(bit_flips=0.6, truncate=0.6)
    with pytest.raises(ValueError, match='disconnect_every_s'):
        Faults(disconnect_every_s=0)


def test_ledger_describes_exactly_what_went_out(tmp_path: Path) -> None:
    device = FakeDevice('vt1', 1, 2, rate_hz=400, faults=Faults(bit_flips=0.3, garbage=0.2), seed=5,
                        link=str(tmp_path / 'l'))
    device.open()
    with SerialTransport(device.path) as port:
        device.start()
        time.sleep(0.3)
        device.stop_streaming()
        stream = read_all(port, 0.2)
    device.close()
    rebuilt = b''
    for record in device.ledger:
        frame = bytearray(encode_frame(record.readings.astype(int), record.seq, record.device_time_us))
        if record.fault == 'bit_flip':
            byte, bit = record.detail
            frame[byte] ^= 1 << bit
        rebuilt += record.garbage + bytes(frame)
    assert stream == rebuilt  # the ledger is a faithful account of the bytes on the wire
    assert len(corrupted(device.ledger)) == device.counters['bit_flip'] > 0
    assert len(intact(device.ledger)) + device.counters['bit_flip'] == device.counters['frames']
    assert all(r.write_ns >= r.sample_ns for r in device.ledger)


def test_closing_frame_is_intact_even_when_every_frame_is_corrupted(tmp_path: Path) -> None:
    device = FakeDevice('vt1', 1, 2, rate_hz=400, faults=Faults(bit_flips=1.0), seed=3, link=str(tmp_path / 'l'))
    device.open()
    with SerialTransport(device.path) as port:
        device.start()
        time.sleep(0.1)
        device.stop_streaming(closing_frame=True)
        stream = read_all(port, 0.2)
    device.close()
    *streamed, last = device.ledger
    assert streamed and all(r.fault == 'bit_flip' for r in streamed)
    assert not last.fault and last.seq == streamed[-1].seq + 1
    assert stream.endswith(encode_frame(last.readings.astype(int), last.seq, last.device_time_us))


def test_an_ideal_clock_sends_the_same_bytes_every_run(tmp_path: Path) -> None:
    """Same seed, same faults: two runs' streams agree byte for byte (one a prefix of the other)."""
    streams = []
    for run in range(2):
        device = FakeDevice('vt1', 1, 2, rate_hz=400, faults=Faults(drop_bytes=0.3, garbage=0.2), seed=5,
                            link=str(tmp_path / f'l{run}'), start_device_time_us=2**32 - 5000, ideal_clock=True)
        device.open()
        with SerialTransport(device.path) as port:
            device.start()
            time.sleep(0.1 + 0.1 * run)
            device.stop_streaming()
            streams.append(read_all(port, 0.2))
        device.close()
        times = [r.device_time_us for r in device.ledger]
        assert times == [(2**32 - 5000 + 2500 * k) % 2**32 for k in range(len(times))]  # one period a frame, wrapped
    short, long = sorted(streams, key=len)
    assert len(short) > 1000 and long.startswith(short)


def test_clock_drift_and_start_values() -> None:
    device = FakeDevice('vt1', 1, 1, faults=Faults(clock_drift_ppm=1000.0), start_device_time_us=2**32 - 10)
    device._clock_origin_ns = 0
    assert device.device_time_us(0) == 2**32 - 10
    assert device.device_time_us(10_000_000_000) == (2**32 - 10 + 10_010_000) % 2**32  # 10 s at +1000 ppm, wrapped


def test_link_is_replaced_on_reopen_and_removed_on_close(tmp_path: Path) -> None:
    link = tmp_path / 'ttyVT'
    device = FakeDevice(link=str(link))
    device.open()
    first = os.readlink(link)
    device.close()
    assert not link.exists()
    device.open()
    assert os.readlink(link).startswith('/dev/pts/')
    device.close()
    assert first.startswith('/dev/pts/')


def test_signal_model_presses() -> None:
    press = Press(1.0, 1.0, pad=1, taxel=4, force=(0.0, 0.0, -1000.0))
    model = SignalModel(2, 9, [press], noise_counts=0.0, offset_counts=0.0, spread=0.5)
    assert np.all(model(0, 0.5) == 0)
    peak = model(0, 1.5)
    assert peak[1, 4, 2] == -1000.0 and peak[0].max() == 0 == -peak[0].min()
    assert peak[1, 1, 2] == -500.0 and peak[1, 0, 2] == -250.0  # neighbours: spread ** distance²
    assert 0 > model(0, 1.05)[1, 4, 2] > -1000.0  # ramping in
    assert parse_press('1:0.5:right:4:0,0,-800', ['left', 'right']) == Press(1.0, 0.5, 1, 4, (0.0, 0.0, -800.0))
    with pytest.raises(ValueError, match='expected'):
        parse_press('1:2:3', ['left'])
    with pytest.raises(ValueError, match='outside'):
        SignalModel(1, 9, [Press(0, 1, 0, 12, (0, 0, 1))])


def test_replay_a_bag_through_the_fake(tmp_path: Path) -> None:
    readings = [np.full((2, 9, 3), 2.0 * i) for i in range(10)]
    with BagWriter(tmp_path / 'bag') as bag:
        for i, r in enumerate(readings):
            bag.write('/vt/taxels/raw', numpy_to_taxels(r, ['left', 'right'], False, i), i)
    source = BagSignal(tmp_path / 'bag', counts_to_microtesla=0.5)
    device = FakeDevice('csv', 2, 9, rate_hz=500, source=source, link=str(tmp_path / 'l'))
    device.open()
    with SerialTransport(device.path) as port:
        device.start()
        assert device.finished.wait(2.0)  # the bag ran out
        samples = make_parser('csv', 2, 9).feed(read_all(port, 0.2))
    device.close()
    assert [s.readings[0, 0, 0] for s in samples] == [4.0 * i for i in range(10)]


def test_a_bag_without_the_topic_or_a_missing_bag_is_refused_up_front(tmp_path: Path,
                                                                      capsys: pytest.CaptureFixture[str]) -> None:
    with BagWriter(tmp_path / 'bag') as bag:
        bag.write('/vt/taxels', numpy_to_taxels(np.zeros((2, 9, 3)), ['left', 'right'], True, 0), 0)
    with pytest.raises(ConfigError, match=r"/vt/taxels/raw: not a vt_msgs/msg/TaxelArray topic .*/vt/taxels \("):
        BagSignal(tmp_path / 'bag')
    with pytest.raises(BagError, match='no such bag'):
        BagSignal(tmp_path / 'missing')
    with pytest.raises(SystemExit) as info:
        vt_sensor(['fake-device', '--bag', str(tmp_path / 'missing'), '--duration', '0.1'])
    assert info.value.code == 2 and 'no such bag' in capsys.readouterr().err


def test_a_source_failing_mid_stream_stops_the_stream_and_says_why(tmp_path: Path) -> None:
    def source(index: int, t_s: float) -> np.ndarray:
        if index == 3:
            raise BagError('bag.mcap: byte 4096: corrupt zstd chunk')
        return np.full((1, 1, 3), float(index))

    with FakeDevice('vt1', 1, 1, rate_hz=200, source=source, link=str(tmp_path / 'f')) as device:
        device.start()
        assert device.finished.wait(5.0)
    assert [r.seq for r in device.ledger] == [0, 1, 2] and 'byte 4096' in device.source_error


def test_monitor_shows_the_link(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with FakeDevice('vt1', 2, 9, rate_hz=200, link=str(tmp_path / 'm'), faults=Faults(bit_flips=0.2)) as device:
        device.start()
        assert vt_sensor(['monitor', device.path, '--duration', '1.2', '--interval', '0.4', '--lines']) == 0
    lines = [line for line in capsys.readouterr().out.splitlines() if line]
    assert lines and lines[-1].startswith('UP') and 'crc' in lines[-1] and '|left' in lines[-1]
    assert int(lines[-1].split('crc ')[1].split()[0]) > 0
