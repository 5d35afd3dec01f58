"""vt1 parser: the spec's example bytes, every receiver rule, and property tests on chunking and noise."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vt_sensor_driver.crc import crc16_ccitt_false
from vt_sensor_driver.errors import FrameError
from vt_sensor_driver.protocols.vt1 import Vt1Parser, encode_frame, frame_size

SPEC_FRAME = bytes.fromhex('a5 5a 01 01 02 01 07 00 00 00 e8 03 00 00 64 00 38 ff 2c 01 ff ff 00 00 ff 7f c0 8e')


def frames(count: int, pads: int = 2, taxels: int = 9, seed: int = 0, start_seq: int = 0) -> list[tuple[bytes, np.ndarray]]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        readings = rng.integers(-32768, 32768, (pads, taxels, 3))
        out.append((encode_frame(readings, start_seq + i, 1000 * i), readings))
    return out


def test_spec_example_frame_verbatim() -> None:
    parser = Vt1Parser(pads=1, taxels=2)
    (sample,) = parser.feed(SPEC_FRAME)
    assert sample.seq == 7
    assert sample.device_time_us == 1000
    assert not sample.saturated
    assert sample.readings.tolist() == [[[100.0, -200.0, 300.0], [-1.0, 0.0, 32767.0]]]
    assert sample.offset == 0
    assert parser.stats.accepted == 1 and parser.stats.bytes_discarded == 0 and parser.stats.resyncs == 0


def test_encoder_reproduces_spec_example() -> None:
    readings = np.array([[[100, -200, 300], [-1, 0, 32767]]])
    assert encode_frame(readings, seq=7, device_time_us=1000) == SPEC_FRAME
    assert len(SPEC_FRAME) == frame_size(1, 2) == 28
    assert frame_size(2, 9) == 124


def test_encoder_refuses_values_outside_int16() -> None:
    with pytest.raises(FrameError, match='int16'):
        encode_frame(np.full((1, 1, 3), 40000), 0, 0)
    with pytest.raises(FrameError, match='shape'):
        encode_frame(np.zeros((1, 3)), 0, 0)


def test_flags_time_invalid_and_saturated() -> None:
    frame = encode_frame(np.zeros((1, 2, 3), dtype=int), 3, None, saturated=True)
    (sample,) = Vt1Parser(1, 2).feed(frame)
    assert sample.device_time_us is None
    assert sample.saturated


def _with_header(frame: bytes, offset: int, value: int) -> bytes:
    """Change one header byte and fix the CRC, so only the header rule can reject it."""
    data = bytearray(frame)
    data[offset] = value
    crc = crc16_ccitt_false(bytes(data[2:-2]))
    data[-2:] = struct.pack('<H', crc)
    return bytes(data)


@pytest.mark.parametrize(('offset', 'value', 'reason'), [
    (2, 2, 'bad_version'), (3, 2, 'layout'), (4, 3, 'layout'), (5, 0x05, 'reserved_flags'), (5, 0x80, 'reserved_flags'),
])
def test_header_rejections_are_counted_by_reason(offset: int, value: int, reason: str) -> None:
    good = encode_frame(np.ones((1, 2, 3), dtype=int), 1, 5)
    parser = Vt1Parser(1, 2)
    samples = parser.feed(_with_header(good, offset, value) + good)
    assert [s.seq for s in samples] == [1]
    assert parser.stats.rejected == {reason: 1}
    assert parser.stats.bytes_discarded == len(good) and parser.stats.resyncs == 1


def test_corrupt_header_does_not_make_the_receiver_wait() -> None:
    """P/N of a big layout must be rejected as soon as the 6 header bytes are in."""
    parser = Vt1Parser(2, 9)
    assert parser.feed(b'\xa5\x5a\x01\x04\x40\x00') == []  # claims 4 x 64 taxels = a 1552-byte frame
    assert parser.stats.rejected == {'layout': 1}
    assert parser.pending() == 0  # nothing held back waiting for 1552 bytes
    good = encode_frame(np.zeros((2, 9, 3), dtype=int), 9, 0)
    assert [s.seq for s in parser.feed(good)] == [9]


def test_crc_failure_resumes_one_byte_after_the_rejected_sync() -> None:
    """A valid frame that starts inside a rejected one is still found."""
    inner = encode_frame(np.zeros((1, 1, 3), dtype=int), 42, 0)
    # A plausible header (version 1, 1 x 1, flags 0) whose 22-byte frame would swallow the real
    # frame starting 8 bytes later; its CRC cannot match.
    fake = b'\xa5\x5a\x01\x01\x01\x00\x00\x00'
    parser = Vt1Parser(1, 1)
    samples = parser.feed(fake + inner)
    assert [s.seq for s in samples] == [42]
    assert samples[0].offset == len(fake)
    assert parser.stats.rejected == {'crc': 1}
    assert parser.stats.bytes_discarded == len(fake) and parser.stats.resyncs == 1


def test_sync_pattern_inside_payload_is_legal() -> None:
    readings = np.zeros((1, 2, 3), dtype=int)
    readings[0, 0, 0] = 0x5AA5  # int16 23205: bytes a5 5a in the payload
    frame = encode_frame(readings, 1, 0)
    assert frame.count(b'\xa5\x5a') >= 2
    parser = Vt1Parser(1, 2)
    assert [s.seq for s in parser.feed(frame + frame)] == [1, 1]
    assert parser.stats.rejected == {}


def test_every_single_bit_flip_is_rejected() -> None:
    """CRC-16 detects all single-bit errors; header flips are caught by the header rules."""
    good = encode_frame(np.arange(54).reshape(2, 9, 3), 5, 77)
    for bit in range(len(good) * 8):
        corrupt = bytearray(good)
        corrupt[bit // 8] ^= 1 << (bit % 8)
        parser = Vt1Parser(2, 9)
        samples = parser.feed(bytes(corrupt) + good)
        assert [s.seq for s in samples] == [5], f'bit {bit}'
        assert np.array_equal(samples[0].readings, np.arange(54).reshape(2, 9, 3))


def test_stream_offsets_and_reset() -> None:
    (a, _), (b, _) = frames(2, 1, 1)
    parser = Vt1Parser(1, 1)
    assert [s.offset for s in parser.feed(b'xx' + a + b)] == [2, 2 + len(a)]
    parser.feed(a[:10])
    assert parser.pending() == 10
    parser.reset()
    assert parser.pending() == 0
    assert [s.offset for s in parser.feed(b)] == [2 + 2 * len(a) + 10]


@settings(max_examples=60, deadline=None)
@given(cuts=st.lists(st.integers(min_value=0, max_value=124 * 20), max_size=40))
def test_any_chunking_gives_the_same_samples(cuts: list[int]) -> None:
    data = frames(20)
    stream = b''.join(f for f, _ in data)
    bounds = sorted({0, len(stream), *cuts})
    parser = Vt1Parser(2, 9)
    samples = []
    for lo, hi in zip(bounds, bounds[1:], strict=False):
        samples += parser.feed(stream[lo:hi])
    assert [s.seq for s in samples] == list(range(20))
    assert all(np.array_equal(s.readings, r) for s, (_, r) in zip(samples, data, strict=True))


def test_one_byte_at_a_time_equals_all_at_once() -> None:
    stream = b''.join(f for f, _ in frames(30, seed=3))
    one = Vt1Parser(2, 9)
    by_byte = [s for i in range(len(stream)) for s in one.feed(stream[i : i + 1])]
    whole = Vt1Parser(2, 9).feed(stream)
    assert [(s.seq, s.offset) for s in by_byte] == [(s.seq, s.offset) for s in whole]


@settings(max_examples=80, deadline=None)
@given(noise=st.binary(min_size=0, max_size=3000), flips=st.lists(st.integers(0, 10**6), max_size=30))
def test_garbage_and_bit_flips_never_produce_a_sample_with_a_bad_crc(noise: bytes, flips: list[int]) -> None:
    data = frames(12, seed=1)
    stream = bytearray(noise[: len(noise) // 2] + b''.join(f for f, _ in data) + noise[len(noise) // 2 :])
    for flip in flips:
        stream[flip % len(stream)] ^= 1 << (flip % 8)
    parser = Vt1Parser(2, 9)
    samples = parser.feed(bytes(stream))
    for sample in samples:
        raw = bytes(stream[sample.offset : sample.offset + 124])
        assert raw[:2] == b'\xa5\x5a'
        assert crc16_ccitt_false(raw[2:-2]) == struct.unpack('<H', raw[-2:])[0]
    assert parser.stats.accepted == len(samples)


@settings(max_examples=80, deadline=None)
@given(garbage=st.lists(st.binary(max_size=200), min_size=11, max_size=11))
def test_every_valid_frame_interleaved_with_garbage_is_found(garbage: list[bytes]) -> None:
    data = frames(10, seed=2)
    stream = garbage[0] + b''.join(f + g for (f, _), g in zip(data, garbage[1:], strict=True))
    samples = Vt1Parser(2, 9).feed(stream)
    assert [s.seq for s in samples] == list(range(10))
    assert all(np.array_equal(s.readings, r) for s, (_, r) in zip(samples, data, strict=True))
