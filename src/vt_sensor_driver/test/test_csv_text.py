"""csv parser: line rules of the firmware contract, log lines, limits, chunking."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vt_sensor_driver.errors import FrameError
from vt_sensor_driver.protocols.csv_text import MAX_LINE, CsvParser, encode_line, worst_case_line_bytes


def line(seq: int, time_us: int, values: list[float] | None = None) -> bytes:
    values = values if values is not None else [1, 2, 3, 4, 5, 6]
    return (f'{seq},{time_us},' + ','.join(str(v) for v in values) + '\n').encode()


def test_integers_decimals_and_crlf() -> None:
    parser = CsvParser(1, 2)
    samples = parser.feed(b'7,1000,1,-2.5,3e2,.5,+6,7.\r\n')
    assert len(samples) == 1
    assert samples[0].seq == 7 and samples[0].device_time_us == 1000
    assert samples[0].readings.tolist() == [[[1.0, -2.5, 300.0], [0.5, 6.0, 7.0]]]


def test_log_lines_go_to_the_callback_and_are_never_samples() -> None:
    logged: list[str] = []
    parser = CsvParser(1, 2, log_callback=logged.append)
    assert parser.feed(b'# boot ok, 1,2,3,4,5,6,7,8\r\n' + line(1, 5)) != []
    assert logged == ['boot ok, 1,2,3,4,5,6,7,8']
    assert parser.stats.log_lines == 1 and parser.stats.accepted == 1 and parser.stats.rejected == {}


@pytest.mark.parametrize(('text', 'reason'), [
    (b'1,2,3\n', 'field_count'),
    (b'1,2,1,2,3,4,5,6,7\n', 'field_count'),
    (b'\n', 'field_count'),
    (b'1,2,1,2,x,4,5,6\n', 'bad_field'),
    (b'1,2,1,2,1_0,4,5,6\n', 'bad_field'),
    (b'1.5,2,1,2,3,4,5,6\n', 'bad_field'),
    (b'1,-2,1,2,3,4,5,6\n', 'bad_field'),
    (b'1,2,1,2,nan,4,5,6\n', 'non_finite'),
    (b'1,2,1,2,-inf,4,5,6\n', 'non_finite'),
    (b'1,2,1,2,1e999,4,5,6\n', 'non_finite'),
])
def test_rejections_by_reason(text: bytes, reason: str) -> None:
    parser = CsvParser(1, 2)
    assert [s.seq for s in parser.feed(text + line(9, 9))] == [9]
    assert parser.stats.rejected == {reason: 1}
    assert parser.stats.resyncs == 1 and parser.stats.bytes_discarded == len(text)


def test_long_line_is_rejected_without_buffering_it() -> None:
    parser = CsvParser(1, 2)
    assert parser.feed(b'1' * (MAX_LINE + 10)) == []
    assert parser.stats.rejected == {'line_too_long': 1}
    assert parser.pending() == 0
    assert parser.feed(b'2' * 100000) == []  # still the same line: skipped, not buffered, counted once
    assert parser.pending() == 0 and parser.stats.rejected == {'line_too_long': 1}
    assert [s.seq for s in parser.feed(b'333\n' + line(4, 4))] == [4]


def test_long_line_in_one_chunk_and_a_line_of_exactly_the_limit() -> None:
    parser = CsvParser(1, 2)
    assert parser.feed(b'#' + b'x' * MAX_LINE + b'\n') == []  # 4097 bytes: too long, even as a log line
    assert parser.stats.rejected == {'line_too_long': 1} and parser.stats.log_lines == 0
    padded = b'5,6,1,2,3,4,5,' + b'0' * (MAX_LINE - 15) + b'6'
    assert len(padded) == MAX_LINE
    assert [s.seq for s in parser.feed(padded[:100])] == []
    assert [s.seq for s in parser.feed(padded[100:] + b'\r')] == []  # 4097 bytes pending, '\n' may follow
    assert [s.seq for s in parser.feed(b'\n')] == [5]


def test_encoder_round_trip_and_errors() -> None:
    readings = np.arange(6, dtype=float).reshape(1, 2, 3) - 2.5
    (sample,) = CsvParser(1, 2).feed(encode_line(readings, 3, 40, decimals=2))
    assert np.array_equal(sample.readings, readings)
    with pytest.raises(FrameError):
        encode_line(np.full((1, 2, 3), np.nan), 0, 0)
    with pytest.raises(FrameError):
        encode_line(readings, -1, 0)


def test_seq_and_time_wrap_to_uint32() -> None:
    (sample,) = CsvParser(1, 1).feed(f'{2**32 + 5},{2**32 + 7},1,2,3\n'.encode())
    assert sample.seq == 5 and sample.device_time_us == 7


@settings(max_examples=60, deadline=None)
@given(cuts=st.lists(st.integers(min_value=0, max_value=2000), max_size=30))
def test_any_chunking_gives_the_same_samples(cuts: list[int]) -> None:
    rng = np.random.default_rng(0)
    stream = b''.join(encode_line(rng.normal(0, 100, (2, 9, 3)), i, i * 20000, decimals=3) +
                      (b'# log\n' if i % 3 == 0 else b'') for i in range(15))
    whole = CsvParser(2, 9).feed(stream)
    bounds = sorted({0, len(stream), *(c % (len(stream) + 1) for c in cuts)})
    parser = CsvParser(2, 9)
    chunked = [s for lo, hi in zip(bounds, bounds[1:], strict=False) for s in parser.feed(stream[lo:hi])]
    assert [s.seq for s in chunked] == [s.seq for s in whole] == list(range(15))
    assert all(np.array_equal(a.readings, b.readings) for a, b in zip(chunked, whole, strict=True))


@pytest.mark.parametrize(('pads', 'taxels'), [(3, 64), (4, 49), (1, 1)])
def test_worst_case_line_bytes_is_what_the_limit_measures(pads: int, taxels: int) -> None:
    line = encode_line(np.full((pads, taxels, 3), -32768.0), 2**32 - 1, 2**32 - 1)
    assert len(line) - 2 == worst_case_line_bytes(pads, taxels)  # without the \r\n
    parsed = CsvParser(pads, taxels).feed(line)
    fits = worst_case_line_bytes(pads, taxels) <= MAX_LINE
    assert len(parsed) == int(fits) and fits == (pads * taxels <= 192)  # 3 x 64 fit, 4 x 49 do not
