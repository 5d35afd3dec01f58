"""The vt-sensor verbs: record (the contract other tools rely on), fake-device and stats."""

from __future__ import annotations

import dataclasses
import os
import signal
import subprocess
import sys
import threading
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from vt_msgs_py.bag import BagTruncatedWarning, BagWriter, bag_info, open_bag
from vt_msgs_py.convert import numpy_to_taxels, taxels_to_numpy
from vt_msgs_py.scale_file import load_scale
from vt_sensor_driver.cli import main as vt_sensor
from vt_sensor_driver.fake_device import FakeDevice, Faults
from vt_sensor_driver.protocols import make_parser
from vt_sensor_driver.transport import SerialTransport

BIN = Path(sys.executable).parent


def record_args(port: str, out: Path, *extra: str, duration: float = 1.0) -> list[str]:
    return ['record', '--port', port, '--protocol', 'vt1', '--pads', '2', '--taxels', '9',
            '--duration', str(duration), '-o', str(out), '--no-progress', *extra]


def test_record_from_a_pty(tmp_path: Path) -> None:
    out = tmp_path / 'rec'
    with FakeDevice('vt1', 2, 9, rate_hz=200, link=str(tmp_path / 'tty')) as device:
        device.start()
        start = time.monotonic()
        assert vt_sensor(record_args(device.path, out, '--baseline-samples', '0', '--counts-to-microtesla', '0.5')) == 0
        elapsed = time.monotonic() - start
    assert 1.0 <= elapsed < 15.0  # it ran its duration (then stopped; the bound is only against a hang)
    info = bag_info(out)
    assert list(info.topics) == ['/vt/taxels/raw']
    assert info.custom_data['vt_sensor.baseline_samples'] == '0'
    frames = [taxels_to_numpy(m.decode()) for m in open_bag(out)]
    assert 20 < len(frames) <= 210  # 1 s at 200 Hz (a loaded machine sends fewer)
    sent = {(r.readings * 0.5).tobytes() for r in device.ledger}
    assert all(f.readings.tobytes() in sent for f in frames)  # counts x factor, unchanged
    assert frames[0].pads == ('left', 'right') and not frames[0].normalized


def test_record_refuses_an_existing_out_and_bad_arguments(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / 'exists').mkdir()
    for argv in (record_args('/dev/null', tmp_path / 'exists'),
                 record_args('/dev/null', tmp_path / 'o1', '--pad-names', 'a,b,c'),
                 record_args('/dev/null', tmp_path / 'o2', duration=-1),
                 ['record', '--port', 'x', '--protocol', 'json', '--pads', '2', '--taxels', '9', '--duration', '1',
                  '-o', str(tmp_path / 'o3')],
                 ['record', '--port', 'x', '--protocol', 'vt1', '--pads', '5', '--taxels', '9', '--duration', '1',
                  '-o', str(tmp_path / 'o4')]):
        with pytest.raises(SystemExit) as info:
            vt_sensor(argv)
        assert info.value.code == 2
    assert 'exists' in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ['exists']  # nothing was created


def test_record_exit_status_of_the_console_script(tmp_path: Path) -> None:
    """The installed script: exit 1 when the device never appears, 2 for bad arguments."""
    script = str(BIN / 'vt-sensor')
    absent = subprocess.run([script, *record_args(str(tmp_path / 'no_such_tty'), tmp_path / 'none', duration=0.5)],
                            capture_output=True, text=True, timeout=30)
    assert absent.returncode == 1, absent.stderr
    assert 'no samples recorded' in absent.stderr
    bad = subprocess.run([script, 'record', '--port', 'x'], capture_output=True, text=True, timeout=30)
    assert bad.returncode == 2 and 'required' in bad.stderr
    assert subprocess.run([script, 'nope'], capture_output=True, timeout=30).returncode == 2


def test_record_retries_a_device_that_appears_late(tmp_path: Path) -> None:
    link = str(tmp_path / 'late')
    device = FakeDevice('vt1', 2, 9, rate_hz=200, link=link)

    def appear() -> None:
        time.sleep(0.5)
        device.start()

    thread = threading.Thread(target=appear)
    thread.start()
    try:
        assert vt_sensor(record_args(link, tmp_path / 'rec', '--baseline-samples', '5', duration=1.5)) == 0
    finally:
        thread.join()
        device.stop()
    frames = list(open_bag(tmp_path / 'rec'))
    assert len(frames) > 20
    assert bag_info(tmp_path / 'rec').custom_data['vt_sensor.baseline_samples'] == '5'


def test_record_survives_the_device_going_away_and_coming_back(tmp_path: Path) -> None:
    """The board vanishes mid-recording (pty closed, link removed) and a new one appears behind the
    same link: the recording goes on until the duration ends, with the samples of both."""
    link = str(tmp_path / 'tty')
    first = FakeDevice('vt1', 2, 9, rate_hz=200, link=link, seed=1)
    second = FakeDevice('vt1', 2, 9, rate_hz=200, link=link, seed=2)
    first.open()
    first.start()

    def swap() -> None:
        time.sleep(0.6)
        first.stop()
        time.sleep(0.4)
        second.start()

    thread = threading.Thread(target=swap)
    thread.start()
    try:
        assert vt_sensor(record_args(link, tmp_path / 'rec', '--baseline-samples', '0', duration=2.5)) == 0
    finally:
        thread.join()
        second.stop()
    got = [taxels_to_numpy(m.decode()).readings.tobytes() for m in open_bag(tmp_path / 'rec')]
    before = {r.readings.tobytes() for r in first.ledger}
    after = {r.readings.tobytes() for r in second.ledger}
    assert set(got) <= before | after  # nothing the devices did not send
    assert sum(g in before for g in got) > 20 and sum(g in after for g in got) > 20  # both devices recorded


def _record_child(link: str, out: Path, log: Path) -> subprocess.Popen:
    return subprocess.Popen([str(BIN / 'vt-sensor'), *record_args(link, out, '--baseline-samples', '0',
                                                                  duration=60.0)],
                            stdout=subprocess.DEVNULL, stderr=log.open('w'))


def test_a_killed_recorder_loses_at_most_about_a_second(tmp_path: Path) -> None:
    """SIGKILL mid-recording: the bag (no metadata.yaml, a truncated MCAP) still holds every sample the
    device sent until about a second before the kill, and only samples it sent."""
    link, out = str(tmp_path / 'tty'), tmp_path / 'rec'
    with FakeDevice('vt1', 2, 9, rate_hz=100, link=link) as device:
        device.start()
        child = _record_child(link, out, tmp_path / 'record.log')
        try:
            deadline = time.monotonic() + 30.0
            while time.monotonic() < deadline and not (out / 'rec_0.mcap').exists():
                time.sleep(0.05)
            time.sleep(3.5)
            killed_at = time.monotonic_ns()
            child.send_signal(signal.SIGKILL)
            child.wait(10)
        finally:
            child.kill()
            child.wait()
    assert child.returncode == -signal.SIGKILL, (tmp_path / 'record.log').read_text()
    assert not (out / 'metadata.yaml').exists()
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', BagTruncatedWarning)  # expected: the file has no footer
        got = {taxels_to_numpy(m.decode()).readings.tobytes() for m in open_bag(out)}
    sent = [r for r in device.ledger if r.write_ns]
    assert got <= {r.readings.tobytes() for r in sent}
    # from the first sample the recorder read (what came before its port opened is flushed by the
    # open) to two seconds before the kill, every sample is in the bag
    first = next(i for i, r in enumerate(sent) if r.readings.tobytes() in got)
    old = {r.readings.tobytes() for r in sent[first:] if r.write_ns < killed_at - 2_000_000_000}
    assert len(old) > 100 and old <= got, f'{len(old - got)} of {len(old)} samples older than 2 s lost'


def test_fake_device_cli_prints_its_pty_and_streams(tmp_path: Path) -> None:
    link = str(tmp_path / 'fake')
    process = subprocess.Popen([str(BIN / 'vt-sensor'), 'fake-device', '--protocol', 'vt1', '--rate', '300',
                                '--duration', '1.5', '--link', link, '--garbage', '0.2', '--seed', '3'],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        slave, shown_link = process.stdout.readline().split()
        assert slave.startswith('/dev/pts/') and shown_link == link and os.path.islink(link)
        parser = make_parser('vt1', 2, 9)
        samples = []
        with SerialTransport(link, read_timeout_s=0.05) as port:
            deadline = time.monotonic() + 10.0  # 50 frames take 0.17 s at 300 Hz; a loaded machine only delays them
            while time.monotonic() < deadline and len(samples) < 50:
                samples += parser.feed(port.read())
        assert len(samples) >= 50
        seqs = [s.seq for s in samples]
        assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))  # garbage never costs a frame
        # the device clock runs at real rate by default (once a field inserted into Faults shifted the
        # CLI's positional arguments and streamed a stalled clock)
        # (device time is when the fake board sampled: the 300 Hz period plus the host's scheduling jitter)
        steps = np.diff([s.device_time_us for s in samples])
        assert (steps > 0).all() and abs(np.median(steps) - 1e6 / 300) < 100, steps
        _, err = process.communicate(timeout=10)
    finally:
        process.kill()
    assert process.returncode == 0
    assert 'garbage_bursts' in err and not os.path.exists(link)


def test_fake_device_flags_set_their_own_fault_fields() -> None:
    from vt_sensor_driver.cli.fake_device import build_parser, faults_from

    defaults = faults_from(build_parser().parse_args([]))
    assert defaults == Faults()
    flags = {'--garbage': ('garbage', 0.1), '--garbage-max-bytes': ('garbage_max_bytes', 7),
             '--bit-flips': ('bit_flips', 0.2), '--drop-bytes': ('drop_bytes', 0.3), '--truncate': ('truncate', 0.4),
             '--disconnect-every': ('disconnect_every_s', 5.0), '--reconnect': ('reconnect_after_s', 1.5),
             '--clock-drift-ppm': ('clock_drift_ppm', -80.0), '--clock-scale': ('clock_scale', 0.001),
             '--latency-jitter': ('latency_jitter_s', 0.002)}
    for flag, (field, value) in flags.items():
        given = str(value * 1000 if flag == '--latency-jitter' else value)
        got = faults_from(build_parser().parse_args([flag, given]))
        assert got == dataclasses.replace(defaults, **{field: value}), flag
    got = faults_from(build_parser().parse_args(['--reset-on-reconnect']))
    assert got == dataclasses.replace(defaults, reset_on_reconnect=True)


def _write_bag(path: Path, readings: list[np.ndarray], custom: dict[str, str] | None = None) -> None:
    with BagWriter(path, custom_data=custom) as bag:
        for i, reading in enumerate(readings):
            bag.write('/vt/taxels/raw', numpy_to_taxels(reading, ['left', 'right'], False, i * 20_000_000),
                      i * 20_000_000)


def test_stats_max_abs_over_recordings(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rest = np.full((2, 9, 3), 100.0)
    first = [rest] * 3 + [rest + 5.0, rest - 30.0]
    second = [rest * 0] * 3 + [np.full((2, 9, 3), 12.0)]
    second[-1][1, 4, 2] = -70.0
    _write_bag(tmp_path / 'a', first)  # no custom data: auto would take a baseline of 25 readings
    _write_bag(tmp_path / 'b', second, {'vt_sensor.baseline_samples': '25'})  # already baseline-subtracted
    out = tmp_path / 'scale.yaml'
    assert vt_sensor(['stats', str(tmp_path / 'a'), '-o', str(out), '--no-progress']) == 1  # 5 < 25 readings
    assert 'fewer readings than its baseline needs' in capsys.readouterr().err
    assert vt_sensor(['stats', str(tmp_path / 'a'), str(tmp_path / 'b'), '-o', str(out), '--no-progress',
                      '--baseline-samples', '3']) == 0
    pads, scale = load_scale(out, ['left', 'right'], 9)
    expected = np.full((2, 9, 3), 30.0)  # |100 - 30 - 100| from bag a beats 12 from bag b
    expected[1, 4, 2] = 70.0
    assert np.allclose(scale, expected)


def test_stats_auto_baseline_and_errors(tmp_path: Path) -> None:
    rest = np.full((2, 9, 3), -40.0)
    _write_bag(tmp_path / 'a', [rest] * 25 + [rest + 3.0])
    out = tmp_path / 'scale.yaml'
    assert vt_sensor(['stats', str(tmp_path / 'a'), '-o', str(out), '--no-progress', '--min-scale', '0.5']) == 0
    assert np.allclose(load_scale(out)[1], 3.0)
    assert vt_sensor(['stats', str(tmp_path / 'missing'), '-o', str(out), '--no-progress']) == 2
    with pytest.raises(SystemExit) as info:
        vt_sensor(['stats', str(tmp_path / 'a'), '-o', str(out), '--baseline-samples', 'x'])
    assert info.value.code == 2
