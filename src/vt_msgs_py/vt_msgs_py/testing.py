"""Where the shared third-party material lives, for tests and benchmarks.

The xArm URDF, the real rosbag2 recordings and the D435 intrinsics are read in place from the
``shared/data`` folder that sits beside the checkout (never copied into the repository). CI
clones the repository next to a copy of that folder, so a missing folder is a broken setup,
not a reason to skip: :func:`shared_data` fails loudly, naming where it looked.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from vt_msgs_py.errors import ConfigError

#: The checkout's root (src/vt_msgs_py/vt_msgs_py/testing.py -> three levels up).
REPO_ROOT = Path(__file__).resolve().parents[3]


def shared_data_dir() -> Path:
    """``$VT_SHARED_DATA`` if set, else ``<checkout>/../shared/data``."""
    override = os.environ.get('VT_SHARED_DATA')
    return Path(override) if override else REPO_ROOT.parent / 'shared' / 'data'


def shared_data(relative: str) -> Path:
    """The path of ``relative`` inside the shared data folder; ConfigError if it is not there."""
    path = shared_data_dir() / relative
    if not path.exists():
        raise ConfigError(str(path), '', 'shared third-party data not found (set VT_SHARED_DATA to its folder)')
    return path


def plain_fields(msg: Any) -> Any:
    """A decoded message as nested plain values, to compare what different readers decode (rosbags'
    dataclasses, mcap-ros2-support's classes, numpy arrays for sequences)."""
    slots = getattr(msg, '__slots__', None) or getattr(msg, '__dataclass_fields__', None)
    if slots is None:
        if isinstance(msg, np.ndarray):
            return msg.tolist()
        return [plain_fields(m) for m in msg] if isinstance(msg, (list, tuple)) else msg
    return {k: plain_fields(getattr(msg, k)) for k in slots if not k.startswith('_') and not k.isupper()}


def corrupt_first_chunk(recording: Path, copy: Path) -> Any:
    """Copy one ``.mcap`` file and flip a byte in the middle of its first chunk's records (a
    damaged disk or transfer); returns that chunk's index record (its offset, time span, size)."""
    import shutil

    from mcap.reader import make_reader

    copy.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(recording, copy)
    with open(copy, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None, f'{recording}: no summary to find its chunks by'
    first = min(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    data = bytearray(copy.read_bytes())
    data[first.chunk_start_offset + first.chunk_length // 2] ^= 0xFF
    copy.write_bytes(bytes(data))
    return first
