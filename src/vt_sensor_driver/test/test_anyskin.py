"""anyskin parser: trailer resync (backwards from the \r\n), plausibility, chunking."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vt_sensor_driver.protocols.anyskin import AnySkinParser, encode_sample, sample_size


def samples(count: int, pads: int = 1, taxels: int = 5, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [np.round(rng.normal(0, 300, (pads, taxels, 3)), 2) for _ in range(count)]


def as_f32(a: np.ndarray) -> np.ndarray:
    return a.astype(np.float32).astype(np.float64)


def test_layout_and_temperature_dropped() -> None:
    assert sample_size(1, 5) == 82
    readings = np.array([[[1.5, -2.0, 3.25]]])
    data = encode_sample(readings, temperature=31.0)
    assert data == struct.pack('<4f', 31.0, 1.5, -2.0, 3.25) + b'\r\n'
    (sample,) = AnySkinParser(1, 1).feed(data)
    assert sample.readings.tolist() == [[[1.5, -2.0, 3.25]]]
    assert sample.seq is None and sample.device_time_us is None


def test_sample_right_after_garbage_is_recovered() -> None:
    data = samples(3)
    parser = AnySkinParser(1, 5)
    out = parser.feed(encode_sample(data[0]) + b'\x00\x13noise' + encode_sample(data[1]) + encode_sample(data[2]))
    assert len(out) == 3
    assert all(np.array_equal(s.readings, as_f32(d)) for s, d in zip(out, data, strict=True))
    assert parser.stats.resyncs == 1 and parser.stats.bytes_discarded == 7


@pytest.mark.parametrize(('value', 'reason'), [(float('nan'), 'non_finite'), (float('inf'), 'non_finite'),
                                               (1e6, 'implausible')])
def test_bad_values_are_rejected(value: float, reason: str) -> None:
    bad = np.zeros((1, 5, 3))
    bad[0, 2, 1] = value
    good = samples(1)[0]
    parser = AnySkinParser(1, 5, limit=1e5)
    out = parser.feed(encode_sample(bad) + encode_sample(good))
    assert len(out) == 1 and np.array_equal(out[0].readings, as_f32(good))
    assert parser.stats.rejected[reason] >= 1


def test_start_mid_sample() -> None:
    data = samples(4)
    stream = b''.join(encode_sample(d) for d in data)
    out = AnySkinParser(1, 5).feed(stream[30:])
    assert [s.readings.tolist() for s in out] == [as_f32(d).tolist() for d in data[1:]]


def test_crlf_inside_float_data() -> None:
    # 0x0a0d.... as float bytes: a \r\n inside the payload must not break alignment
    value = struct.unpack('<f', b'\r\n\x10\x41')[0]
    readings = np.full((1, 5, 3), value)
    parser = AnySkinParser(1, 5)
    out = parser.feed(b'zz' + encode_sample(readings) * 3)
    assert len(out) == 3


@settings(max_examples=50, deadline=None)
@given(cuts=st.lists(st.integers(min_value=0, max_value=82 * 12), max_size=30),
       garbage=st.binary(max_size=60).filter(lambda g: b'\r\n' not in g))
def test_any_chunking_gives_the_same_samples(cuts: list[int], garbage: bytes) -> None:
    data = samples(12, seed=4)
    stream = b''.join(encode_sample(d) + (garbage if i == 5 else b'') for i, d in enumerate(data))
    whole = AnySkinParser(1, 5).feed(stream)
    bounds = sorted({0, len(stream), *(c % (len(stream) + 1) for c in cuts)})
    parser = AnySkinParser(1, 5)
    chunked = [s for lo, hi in zip(bounds, bounds[1:], strict=False) for s in parser.feed(stream[lo:hi])]
    assert [s.readings.tolist() for s in chunked] == [s.readings.tolist() for s in whole]
    assert [s.readings.tolist() for s in whole] == [as_f32(d).tolist() for d in data]
