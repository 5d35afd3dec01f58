"""The background bag writer: same bytes as a plain BagWriter, bounded queue, failures kept and raised."""

from __future__ import annotations

import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from vt_msgs_py.bag import BagWriter, bag_info, open_bag
from vt_msgs_py.bag.background import BackgroundBagWriter
from vt_msgs_py.convert import dict_to_joint_state, numpy_to_image
from vt_msgs_py.errors import BagError

T0 = 1_700_000_000_000_000_000


def _traffic(n: int) -> list[tuple[str, object, int]]:
    rng = np.random.default_rng(3)
    out: list[tuple[str, object, int]] = []
    for i in range(n):
        t = T0 + i * 10_000_000
        out.append(('/joint_states', dict_to_joint_state({'joint1': float(i)}, t), t))
        if i % 3 == 0:
            out.append(('/camera/image_raw', numpy_to_image(rng.integers(0, 255, (48, 64, 3), dtype=np.uint8),
                                                             'rgb8', t, 'cam'), t + 1))
    return out


def test_the_bag_is_byte_for_byte_what_a_plain_writer_writes(tmp_path: Path) -> None:
    traffic = _traffic(300)  # 3 s of log time: several chunks, closed by size and by span
    with BagWriter(tmp_path / 'plain' / 'bag', custom_data={'task': 'lift'}) as plain:
        for topic, msg, t in traffic:
            plain.write(topic, msg, t)
            if t % 1_000_000_000 == 0:
                plain.flush()
    background = BackgroundBagWriter(BagWriter(tmp_path / 'background' / 'bag', custom_data={'task': 'lift'}))
    for topic, msg, t in traffic:
        assert background.write(topic, msg, t)
        if t % 1_000_000_000 == 0:
            background.flush()
    background.finish()
    assert background.message_count == len(traffic) and background.dropped == 0
    plain_bytes = (tmp_path / 'plain' / 'bag' / 'bag_0.mcap').read_bytes()
    assert (tmp_path / 'background' / 'bag' / 'bag_0.mcap').read_bytes() == plain_bytes
    assert bag_info(tmp_path / 'background' / 'bag').custom_data == {'task': 'lift'}


def test_misuse_is_refused_on_the_caller_and_the_bag_stays_writable(tmp_path: Path) -> None:
    writer = BackgroundBagWriter(BagWriter(tmp_path / 'bag'))
    writer.write('/a', dict_to_joint_state({'j': 1.0}, T0), T0)
    with pytest.raises(BagError, match="'/a' is sensor_msgs/msg/JointState"):
        writer.write_raw('/a', 'std_msgs/msg/String', b'\x00\x01\x00\x00\x01\x00\x00\x00\x00', T0)
    with pytest.raises(ValueError, match='log_time_ns'):
        writer.write_raw('/b', 'std_msgs/msg/String', b'\x00\x01\x00\x00\x01\x00\x00\x00\x00', -5)
    with pytest.raises(BagError, match='cannot serialize'):
        writer.write('/c', dict_to_joint_state({'j': 1.0}, T0), T0, msgtype='sensor_msgs/msg/Image')
    with pytest.raises(BagError, match="'nope/msg/Nope' is not in the typestore"):  # not once per message later
        writer.write_raw('/d', 'nope/msg/Nope', b'\x00\x01\x00\x00', T0)
    with pytest.raises(ValueError, match='strings'):
        writer.set_custom_data('attempt', 3)  # type: ignore[arg-type]
    writer.write('/a', dict_to_joint_state({'j': 2.0}, T0 + 1), T0 + 1)
    writer.finish()
    assert writer.error is None and writer.dropped == 0
    assert [m.decode().position[0] for m in open_bag(tmp_path / 'bag')] == [1.0, 2.0]
    with pytest.raises(BagError, match='finished'):
        writer.write('/a', dict_to_joint_state({'j': 3.0}, T0 + 2), T0 + 2)


def test_a_full_queue_drops_and_counts_instead_of_blocking(tmp_path: Path) -> None:
    """10 x 1 KiB queued while the writing thread cannot take any (this thread holds the queue's lock).

    The lock is re-entrant, so the writes go through it; a timing trick (a long GIL switch
    interval) was not enough: the drop's log message releases the GIL and lets the thread drain.
    """
    writer = BackgroundBagWriter(BagWriter(tmp_path / 'bag'), max_queued_bytes=4096)
    payload = b'\x00\x01\x00\x00' + bytes(1020)
    with writer._cond:  # private, the one way to hold the thread off without sleeping on a race
        accepted = [writer.write_raw('/blob', 'std_msgs/msg/ByteMultiArray', payload, T0 + i) for i in range(10)]
    assert accepted == [True] * 4 + [False] * 6
    writer.finish()
    assert writer.dropped == 6 and writer.message_count == 4 and writer.queued_bytes == 0
    assert [m.log_time_ns - T0 for m in open_bag(tmp_path / 'bag')] == [0, 1, 2, 3]


def test_a_failing_disk_is_kept_raised_at_finish_and_the_bag_keeps_what_was_written(tmp_path: Path) -> None:
    """RLIMIT_FSIZE in a child makes the file refuse to grow (EFBIG), as a full disk would."""
    script = textwrap.dedent(f'''
        import resource, signal, sys
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        from vt_msgs_py.bag import BagWriter
        from vt_msgs_py.bag.background import BackgroundBagWriter
        from vt_msgs_py.errors import BagError
        writer = BackgroundBagWriter(BagWriter({str(tmp_path / 'bag')!r}, chunk_size=4096))
        payload = b'\\x00\\x01\\x00\\x00' + bytes(2044)
        for i in range(8):
            writer.write_raw('/blob', 'std_msgs/msg/ByteMultiArray', payload, {T0} + i)
        writer.flush()
        import time
        while writer.queued_bytes:
            time.sleep(0.01)
        resource.setrlimit(resource.RLIMIT_FSIZE, (0, resource.getrlimit(resource.RLIMIT_FSIZE)[1]))
        for i in range(8, 200):
            writer.write_raw('/blob', 'std_msgs/msg/ByteMultiArray', payload, {T0} + i)
        try:
            writer.finish()
        except BagError as exc:
            print('RAISED', writer.dropped, writer.message_count)
            print(exc)
    ''')
    done = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    raised = lines[0].split()
    assert raised[0] == 'RAISED', done.stdout
    # a BagError naming the file and the byte where the failed chunk starts, not a bare OSError
    assert re.fullmatch(rf'{re.escape(str(tmp_path / "bag" / "bag_0.mcap"))}: byte \d+: cannot write a chunk '
                        r'of 2 message\(s\): File too large; the file keeps the 8 message\(s\) .*', lines[1])
    dropped, kept = int(raised[1]), int(raised[2])
    # the 2 messages of the chunk that failed count as dropped, not as kept: the counts are the file's
    assert (dropped, kept) == (192, 8)
    # the 8 messages written before the failure are in the file (no metadata.yaml: the crash path)
    with pytest.warns(Warning, match='between records'):
        got = [m.log_time_ns - T0 for m in open_bag(tmp_path / 'bag' / 'bag_0.mcap')]
    assert got == list(range(8))
    assert not (tmp_path / 'bag' / 'metadata.yaml').exists()
