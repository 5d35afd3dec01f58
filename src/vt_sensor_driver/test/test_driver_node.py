"""DriverNode on the byte-feed double: publishing, stamps, zero service, diagnostics, parameters."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest

from vt_msgs_py.convert import stamp_to_ns, taxels_to_numpy
from vt_msgs_py.errors import ConfigError
from vt_msgs_py.scale_file import write_scale
from vt_msgs_py.typestore import msg_class
from vt_runtime.executor import Executor
from vt_runtime.params import parameter_table
from vt_sensor_driver.driver_node import DriverNode, Params, resolve_frame_ids
from vt_sensor_driver.protocols.csv_text import MAX_LINE, CsvParser, encode_line
from vt_sensor_driver.protocols.vt1 import encode_frame
from vt_sensor_driver.transport import ByteFeed

README = Path(__file__).resolve().parents[1] / 'README.md'
SHAPE = (2, 9, 3)


def frame(value: float, seq: int, time_us: int | None = None) -> bytes:
    return encode_frame(np.full(SHAPE, value, dtype=np.int64), seq, time_us if time_us is not None else seq * 20000)


def trigger(harness) -> object:
    client = harness.probe.create_client('std_srvs/srv/Trigger', '/vt/zero')
    return client.call_async(msg_class('std_srvs/srv/Trigger_Request')())


def test_publishes_baseline_subtracted_microtesla(harness) -> None:
    feed = ByteFeed(read_timeout_s=0.01)
    h = harness({'baseline_samples': 3, 'counts_to_microtesla': 0.5, 'pad_names': ['a', 'b']}, lambda: feed)
    assert h.spin_until(lambda: h.node.reader.connected)
    for seq, value in enumerate([10, 20, 30, 100]):
        feed.push(frame(value, seq))
    assert h.spin_until(lambda: len(h.raw) == 2)  # the 3rd sample completes the baseline and is published
    first, second = (taxels_to_numpy(m) for m in h.raw)
    assert first.pads == ('a', 'b') and first.frame_ids == ('a_pad', 'b_pad') and not first.normalized
    assert np.allclose(first.readings, 15.0 - 10.0) and np.allclose(second.readings, 50.0 - 10.0)
    assert h.normalized == []  # no scale file: no normalized topic
    assert stamp_to_ns(h.raw[1].header.stamp) >= stamp_to_ns(h.raw[0].header.stamp)
    h.close()


def test_a_counter_that_does_not_advance_is_counted_at_every_frame_and_warned_of_once(harness, caplog) -> None:
    """seq 7 in every frame (a stuck firmware counter): by the contract each repeat is a device
    reset (counted, the clock estimate restarts), but the warning came at every frame, 50 a second."""
    feed = ByteFeed(read_timeout_s=0.01)
    with caplog.at_level(logging.WARNING, logger='vt.driver_node'):
        h = harness({'baseline_samples': 0}, lambda: feed)
        assert h.spin_until(lambda: h.node.reader.connected)
        feed.push(b''.join(frame(k, 7, 1000 + k * 20000) for k in range(60)))
        assert h.spin_until(lambda: len(h.raw) == 60)
        h.close()
    assert h.node.sequence.resets == 59 and h.node.clock.resets == 59
    warned = [r.getMessage() for r in caplog.records if r.getMessage().startswith('device reset')]
    assert warned == ['device reset: seq jumped to 7; clock estimate restarted (1 so far)']


def test_normalized_topic_with_a_scale_file(harness, tmp_path: Path) -> None:
    scale = np.full(SHAPE, 20.0)
    write_scale(tmp_path / 'scale.yaml', ['left', 'right'], scale)
    feed = ByteFeed(read_timeout_s=0.01)
    h = harness({'baseline_samples': 1, 'scale_file': str(tmp_path / 'scale.yaml')}, lambda: feed)
    feed.push(frame(100, 0) + frame(110, 1) + frame(200, 2))
    assert h.spin_until(lambda: len(h.normalized) == 3)
    values = [taxels_to_numpy(m) for m in h.normalized]
    assert all(v.normalized for v in values)
    assert np.allclose(values[1].readings, 0.5) and np.allclose(values[2].readings, 1.0)  # 100/20 clipped
    assert [stamp_to_ns(m.header.stamp) for m in h.normalized] == [stamp_to_ns(m.header.stamp) for m in h.raw]
    h.close()


def test_zero_answers_only_once_the_new_baseline_is_in_force(harness) -> None:
    feed = ByteFeed(read_timeout_s=0.01)
    h = harness({'baseline_samples': 5}, lambda: feed)
    for seq in range(5):
        feed.push(frame(10, seq))
    assert h.spin_until(lambda: len(h.raw) == 1)
    future = trigger(h)
    baseline_when_answered: list[np.ndarray] = []
    future.add_done_callback(lambda f: baseline_when_answered.append(h.node.normalizer.baseline()))
    h.spin_for(0.2)
    assert not future.done()  # no samples yet: no answer
    for seq in range(5, 9):
        feed.push(frame(50, seq))
    assert h.spin_until(lambda: len(h.raw) == 5)  # the reader thread delivered all 4
    assert not future.done()  # 4 of 5 samples
    assert np.allclose(taxels_to_numpy(h.raw[-1]).readings, 40.0)  # the old baseline stays meanwhile
    feed.push(frame(50, 9))
    assert h.spin_until(future.done)
    response = future.result()
    assert response.success and 'new baseline from 5 samples' in response.message
    assert np.allclose(baseline_when_answered[0], 50.0)  # in force at the moment the answer was sent
    feed.push(frame(50, 10))
    assert h.spin_until(lambda: len(h.raw) == 7)
    assert np.allclose(taxels_to_numpy(h.raw[-1]).readings, 0.0)
    h.close()


def test_zero_times_out_without_samples(harness) -> None:
    feed = ByteFeed(read_timeout_s=0.01)
    h = harness({'baseline_samples': 1, 'zero_timeout_s': 0.2}, lambda: feed)
    feed.push(frame(10, 0))
    assert h.spin_until(lambda: len(h.raw) == 1)
    future = trigger(h)
    assert h.spin_until(future.done, 2.0)
    assert not future.result().success
    assert 'no new baseline within 0.2 s' in future.result().message
    feed.push(frame(30, 1))
    assert h.spin_until(lambda: len(h.raw) == 2)
    assert np.allclose(taxels_to_numpy(h.raw[-1]).readings, 20.0)  # the abandoned re-zero did not land later
    h.close()


def test_zero_with_no_baseline_fails_clearly(harness) -> None:
    h = harness({'baseline_samples': 0}, lambda: ByteFeed())
    future = trigger(h)
    assert h.spin_until(future.done)
    assert not future.result().success and 'baseline_samples is 0' in future.result().message
    h.close()


def test_diagnostics_count_losses(harness) -> None:
    feed = ByteFeed(read_timeout_s=0.01)
    h = harness({'baseline_samples': 0}, lambda: feed)
    bad = bytearray(frame(1, 1))
    bad[40] ^= 0x10
    feed.push(frame(1, 0) + bytes(bad) + frame(1, 2) + b'noise' + frame(1, 6))
    assert h.spin_until(lambda: len(h.raw) == 3)
    assert h.spin_until(lambda: h.diagnostics, 2.5)
    status = h.status()
    assert status['connected'] == 'True' and status['protocol'] == 'vt1'
    assert status['crc_failures'] == '1' and status['rejected.crc'] == '1'
    assert status['dropped'] == '4'  # seq 1 (CRC) and 3, 4, 5 (never sent)
    assert status['resyncs'] == '2' and status['bytes_discarded'] == str(len(bad) + 5)
    assert status['published'] == '3' and status['reconnects'] == '0'
    assert status['_level'] == '1'  # WARN: losses in this period
    h.close()


def test_diagnostics_report_a_missing_device_as_error(harness) -> None:
    feed = ByteFeed()
    feed.available = False
    h = harness({}, lambda: feed)
    assert h.spin_until(lambda: h.diagnostics, 2.5)
    status = h.status()
    assert status['_level'] == '2' and 'absent' in status['_message'] and status['connected'] == 'False'
    assert int(status['failed_attempts']) >= 1
    h.close()


def test_parameter_errors() -> None:
    with Executor(realtime=True) as executor:
        with pytest.raises(ConfigError, match='pad_names'):
            executor.spawn(DriverNode, 'a', parameters={'pads': 1})
        with pytest.raises(ConfigError, match='protocol'):
            executor.spawn(DriverNode, 'b', parameters={'protocol': 'json'})
        with pytest.raises(ConfigError, match='frame_ids'):
            executor.spawn(DriverNode, 'c', parameters={'frame_ids': ['x', 'y', 'z']})
        with pytest.raises(ConfigError, match='cannot read'):
            executor.spawn(DriverNode, 'd', parameters={'scale_file': '/nonexistent/scale.yaml'})


def test_duplicate_pad_names_are_refused() -> None:
    """Pads are keyed by name downstream (scale file, rig file, overlay), as ``vt-sensor record`` knows."""
    with Executor(realtime=True) as executor:
        with pytest.raises(ConfigError, match=r"pad_names.*left repeated") as error:
            executor.spawn(DriverNode, 'a', parameters={'pad_names': ['left', 'left']})
        assert "node 'a' parameters" in str(error.value)
        with pytest.raises(ConfigError, match='pad_names.*non-empty'):
            executor.spawn(DriverNode, 'b', parameters={'pad_names': ['left', '']})


def test_csv_layout_over_the_line_limit_warns_at_start(harness, caplog: pytest.LogCaptureFixture) -> None:
    """4 x 64 taxels of int16 counts need up to 5400-byte csv lines; the spec rejects those over 4096."""
    too_long = encode_line(np.full((4, 64, 3), -32768.0), 2**32 - 1, 2**32 - 1)
    assert len(too_long) > MAX_LINE and not CsvParser(4, 64).feed(too_long)  # what the warning is about
    with caplog.at_level(logging.WARNING, logger='vt.driver_node'):
        h = harness({'protocol': 'csv', 'pads': 4, 'taxels_per_pad': 64,
                     'pad_names': ['a', 'b', 'c', 'd']}, lambda: ByteFeed())
        h.close()
        warned = [r.getMessage() for r in caplog.records if 'line limit' in r.getMessage()]
        assert len(warned) == 1 and '4 x 64' in warned[0] and f'can be {len(too_long) - 2} bytes' in warned[0]
        caplog.clear()
        for parameters in ({'protocol': 'csv'}, {'pads': 4, 'taxels_per_pad': 64, 'pad_names': ['a', 'b', 'c', 'd']}):
            harness(parameters, lambda: ByteFeed()).close()  # 2 x 9 csv, and vt1 (binary): nothing to say
        assert not [r for r in caplog.records if 'line limit' in r.getMessage()]


def test_frame_ids() -> None:
    assert resolve_frame_ids(['left', 'right'], ['{pad}_pad']) == ['left_pad', 'right_pad']
    assert resolve_frame_ids(['left', 'right'], ['l', 'r']) == ['l', 'r']


def test_readme_contains_the_parameter_table() -> None:
    assert parameter_table(Params) in README.read_text()
