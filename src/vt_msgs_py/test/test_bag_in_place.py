"""``BagWriter.write_raw_in_place``: what is edited in the chunk's copy is what the file holds."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vt_msgs_py.bag import BagWriter, open_bag

T0 = 1_700_000_000_000_000_000
TYPE = 'sensor_msgs/msg/CompressedImage'


@pytest.mark.parametrize('compression', ['zstd', 'none'])
def test_edits_in_the_view_are_written_and_the_frame_before_it_is_not(tmp_path: Path, compression: str) -> None:
    rng = np.random.default_rng(2)
    frames = [rng.bytes(300_000) for _ in range(6)]
    with BagWriter(tmp_path / 'bag', compression=compression, chunk_size=1 << 20) as bag:
        for i, frame in enumerate(frames):
            t = T0 + i * 33_000_000
            bag.write_raw('/frame', TYPE, frame, t)
            with bag.write_raw_in_place('/overlay', TYPE, frame, t) as payload:
                pixels = np.frombuffer(payload, np.uint8)
                assert pixels.flags.writeable and bytes(payload) == frame
                pixels[1000 + i : 2000 : 7] ^= 0xFF  # "draw"
                del pixels
    got: dict[str, list[bytes]] = {'/frame': [], '/overlay': []}
    for msg in open_bag(tmp_path / 'bag'):
        got[msg.topic].append(bytes(msg.data))
    assert got['/frame'] == frames
    for i, (frame, overlay) in enumerate(zip(frames, got['/overlay'], strict=True)):
        diff = np.flatnonzero(np.frombuffer(frame, np.uint8) != np.frombuffer(overlay, np.uint8))
        assert diff.tolist() == list(range(1000 + i, 2000, 7))


def test_nothing_else_can_be_written_while_the_view_is_open(tmp_path: Path) -> None:
    with BagWriter(tmp_path / 'bag') as bag, bag.write_raw_in_place('/overlay', TYPE, bytes(5000), T0), \
            pytest.raises(BufferError):
        bag.write_raw('/other', TYPE, bytes(100), T0)


def test_a_full_chunk_closes_after_the_edit_not_before(tmp_path: Path) -> None:
    """The chunk reaches its size with the edited message: the edit must still be in it."""
    with BagWriter(tmp_path / 'bag', compression='zstd', chunk_size=10_000) as bag:
        with bag.write_raw_in_place('/overlay', TYPE, bytes(20_000), T0) as payload:
            payload[100:104] = b'edit'
        bag.write_raw('/frame', TYPE, bytes(10), T0 + 1)
    overlay = next(m for m in open_bag(tmp_path / 'bag') if m.topic == '/overlay')
    assert bytes(overlay.data[100:104]) == b'edit' and len(overlay.data) == 20_000


def test_flushing_or_finishing_inside_the_block_is_refused_and_the_edit_still_lands(tmp_path: Path) -> None:
    """A flush there would close the chunk under the view: the edits after it would be lost."""
    with BagWriter(tmp_path / 'bag') as bag:
        with bag.write_raw_in_place('/overlay', TYPE, bytes(5000), T0) as payload:
            for call in (bag.flush, bag.finish):
                with pytest.raises(BufferError, match='inside write_raw_in_place'):
                    call()
            payload[10:14] = b'kept'
        bag.write_raw('/frame', TYPE, bytes(10), T0 + 1)  # the bag goes on after the block
    messages = {m.topic: bytes(m.data) for m in open_bag(tmp_path / 'bag')}
    assert messages['/overlay'][10:14] == b'kept' and len(messages) == 2


def test_an_array_left_on_the_view_after_the_block_is_an_error_not_a_dangling_pointer(tmp_path: Path) -> None:
    """``np.ndarray(buffer=view)`` holds the chunk without locking it: were the chunk to grow, the
    array would point at freed memory. The block's end refuses to go on while one lives."""
    kept = []
    with BagWriter(tmp_path / 'bag') as bag:
        with pytest.raises(BufferError, match='outlives its block'), \
                bag.write_raw_in_place('/overlay', TYPE, bytes(5000), T0) as payload:
            kept.append(np.ndarray((100,), np.uint8, payload, 4))
        kept.clear()
        bag.write_raw('/frame', TYPE, bytes(100_000), T0 + 1)  # grows the chunk: safe now
    assert len(list(open_bag(tmp_path / 'bag'))) == 2


def test_an_error_inside_the_block_resets_the_message_and_goes_on(tmp_path: Path) -> None:
    frame = np.random.default_rng(1).bytes(20_000)
    with BagWriter(tmp_path / 'bag') as bag, pytest.raises(ZeroDivisionError), \
            bag.write_raw_in_place('/overlay', TYPE, frame, T0) as payload:
        payload[:100] = bytes(100)  # drawn halfway ...
        _ = 1 / 0  # ... then a bug
    assert [bytes(m.data) for m in open_bag(tmp_path / 'bag')] == [frame]


def test_a_memoryview_of_wider_items_is_edited_byte_by_byte(tmp_path: Path) -> None:
    words = np.arange(10, dtype=np.uint32)
    with BagWriter(tmp_path / 'bag') as bag, bag.write_raw_in_place('/overlay', TYPE, memoryview(words), T0) as payload:
        assert payload.nbytes == len(payload) == 40
        payload[-4:] = b'\xff' * 4
    got = np.frombuffer(next(iter(open_bag(tmp_path / 'bag'))).data, np.uint32)
    assert got.tolist() == [*range(9), 2**32 - 1]
