"""A disk that refuses to grow the file: a BagError naming the file and byte, a readable file, true counts.

RLIMIT_FSIZE in a child process makes the real file refuse to grow past a size (EFBIG), as a
full disk does (ENOSPC): the write that crosses it is taken in part, the next one fails.
"""

from __future__ import annotations

import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from vt_msgs_py.bag import BagTruncatedWarning, open_bag

T0 = 1_700_000_000_000_000_000
_PRELUDE = '''
import os, resource, signal
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
from vt_msgs_py.bag import BagWriter
from vt_msgs_py.errors import BagError
payload = b'\\x00\\x01\\x00\\x00' + bytes(2044)
soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
def limit(size):
    resource.setrlimit(resource.RLIMIT_FSIZE, (size, hard))
'''


def _run(script: str) -> list[str]:
    done = subprocess.run([sys.executable, '-c', textwrap.dedent(_PRELUDE) + textwrap.dedent(script)],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    return done.stdout.splitlines()


def _read(folder: Path) -> list[int]:
    with pytest.warns(BagTruncatedWarning, match='between records'):
        return [m.log_time_ns - T0 for m in open_bag(folder)]


def test_a_chunk_the_disk_refuses_is_a_bag_error_and_is_cut_off(tmp_path: Path) -> None:
    folder = tmp_path / 'bag'
    lines = _run(f'''
        w = BagWriter({str(folder)!r}, chunk_size=4096, compression='none')
        for i in range(8):  # two messages fill a chunk: 4 chunks on disk
            w.write_raw('/blob', 'std_msgs/msg/ByteMultiArray', payload, {T0} + i)
        good = os.path.getsize(w.path)
        limit(good + 1000)  # the next chunk gets 1000 bytes in, then the disk is full
        try:
            for i in range(8, 20):
                w.write_raw('/blob', 'std_msgs/msg/ByteMultiArray', payload, {T0} + i)
        except BagError as exc:
            print(good, i, w.saved_message_count)
            print(exc)
        limit(hard)  # space frees up: finishing must not write the failed chunk after its partial bytes
        w.finish()
        w.finish()
        print(os.path.getsize(w.path))
        try:
            w.write_raw('/blob', 'std_msgs/msg/ByteMultiArray', payload, {T0} + 99)
        except BagError as exc:
            print('AGAIN', exc)
    ''')
    good, failed_at, saved = map(int, lines[0].split())
    assert (failed_at, saved) == (9, 8)  # the 10th message closed the chunk of messages 8 and 9
    path = re.escape(str(folder / 'bag_0.mcap'))
    assert re.fullmatch(rf'{path}: byte {good}: cannot write a chunk of 2 message\(s\): File too large; '
                        r'the file keeps the 8 message\(s\) before that byte \(no metadata.yaml\)', lines[1])
    assert int(lines[2]) == good  # the partial chunk was cut off, nothing written after it
    assert lines[3] == f'AGAIN {lines[1]}'
    assert _read(folder) == list(range(8))
    assert not (folder / 'metadata.yaml').exists()


def test_a_summary_the_disk_refuses_leaves_every_chunk_readable(tmp_path: Path) -> None:
    folder = tmp_path / 'bag'
    lines = _run(f'''
        w = BagWriter({str(folder)!r}, chunk_size=1 << 20)
        for i in range(30):
            w.write_raw('/blob', 'std_msgs/msg/ByteMultiArray', payload, {T0} + i)
        w.flush()
        good = os.path.getsize(w.path)
        limit(good + 10)
        try:
            w.finish()
        except BagError as exc:
            print(good, w.saved_message_count, os.path.getsize(w.path))
            print(exc)
    ''')
    good, saved, size = map(int, lines[0].split())
    assert saved == 30 and size == good
    assert lines[1].startswith(f'{folder / "bag_0.mcap"}: byte {good}: cannot write the summary: File too large')
    assert _read(folder) == list(range(30))


def test_a_file_that_cannot_be_started_is_a_bag_error(tmp_path: Path) -> None:
    lines = _run(f'''
        limit(4)  # not even the header fits
        try:
            BagWriter({str(tmp_path / 'bag')!r}).open()
        except BagError as exc:
            print(exc)
    ''')
    assert lines == [f'{tmp_path / "bag" / "bag_0.mcap"}: cannot create: File too large']
