"""MP4 per camera and episode, streamed through imageio-ffmpeg's bundled ffmpeg.

LeRobot encodes with ``ffmpeg -r fps -vcodec <codec> -pix_fmt yuv420p -g 2 -crf 30`` (its
``encode_video_frames``); we pass the same options, with libx264 as the default codec because every
decoder LeRobot uses (torchcodec, PyAV, torchvision) reads H.264, and ``libsvtav1`` (LeRobot's own
default) selectable. ``-g 2`` keeps a key frame every other frame so random access during
training decodes at most one extra frame. :func:`probe` reads a file back (codec, pixel format,
size, rate, and every frame's presentation time) for the validator and ``info.json``.
"""

from __future__ import annotations

import dataclasses
import re
import subprocess
from pathlib import Path

import imageio_ffmpeg
import numpy as np

from vt_dataset.errors import DatasetError

#: Codecs this writer offers and the ``video.codec`` name ffmpeg reports for each.
CODECS = {'libx264': 'h264', 'libsvtav1': 'av1', 'libaom-av1': 'av1'}
_PTS_RE = re.compile(r'pts_time:\s*([-0-9.e]+)')


@dataclasses.dataclass(frozen=True)
class VideoOptions:
    """Encoder settings (LeRobot's defaults for pix_fmt, g and crf)."""

    codec: str = 'libx264'
    pix_fmt: str = 'yuv420p'
    g: int = 2
    crf: int = 30

    def __post_init__(self) -> None:
        if self.codec not in CODECS:
            raise DatasetError(f'video codec {self.codec!r} not supported (choose from {", ".join(CODECS)})')


class VideoWriter:
    """Streams RGB uint8 frames of one size into an MP4; :meth:`close` finishes the file.

    :param path: output file (parent folders are created).
    :param width: frame width, pixels; :param height: frame height, pixels.
    :param fps: frame rate, Hz; frame k is presented at k / fps seconds.
    """

    def __init__(self, path: str | Path, width: int, height: int, fps: float,
                 options: VideoOptions | None = None) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.options = options or VideoOptions()
        self.size = (int(width), int(height))
        self.frames = 0
        output = ['-g', str(self.options.g), '-crf', str(self.options.crf)]
        if self.options.codec == 'libx264':
            output += ['-preset', 'veryfast']
        self._gen = imageio_ffmpeg.write_frames(
            str(self.path), self.size, pix_fmt_in='rgb24', pix_fmt_out=self.options.pix_fmt, fps=fps,
            quality=None, codec=self.options.codec, macro_block_size=1, ffmpeg_log_level='error',
            output_params=output,
        )
        self._gen.send(None)

    def write(self, rgb: np.ndarray) -> None:
        """Append one (height, width, 3) uint8 RGB frame."""
        if rgb.shape != (self.size[1], self.size[0], 3) or rgb.dtype != np.uint8:
            raise DatasetError(
                f'{self.path}: frame {self.frames} is {rgb.shape} {rgb.dtype}, '
                f'expected ({self.size[1]}, {self.size[0]}, 3) uint8'
            )
        self._gen.send(np.ascontiguousarray(rgb))
        self.frames += 1

    def close(self) -> None:
        """Flush and finish the file (idempotent)."""
        if self._gen is not None:
            self._gen.close()
            self._gen = None

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclasses.dataclass(frozen=True)
class VideoProbe:
    """What a decoder sees in an MP4."""

    codec: str
    pix_fmt: str
    width: int
    height: int
    fps: float
    pts_s: tuple[float, ...]


def probe(path: str | Path, timestamps: bool = True) -> VideoProbe:
    """Read ``path`` back with ffmpeg: stream metadata and, unless ``timestamps`` is off, every
    frame's presentation time (s), which decodes the whole file (the validator needs it;
    ``info.json`` needs only the metadata).
    """
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f'{path}: no such video')
    reader = imageio_ffmpeg.read_frames(str(path), pix_fmt='rgb24')
    meta = reader.__next__()
    reader.close()
    pts: tuple[float, ...] = ()
    if timestamps:
        cmd = [imageio_ffmpeg.get_ffmpeg_exe(), '-hide_banner', '-nostdin', '-i', str(path),
               '-map', '0:v:0', '-vf', 'showinfo', '-f', 'null', '-']
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            raise DatasetError(f'{path}: ffmpeg cannot decode it: {done.stderr.strip()[-400:]}')
        pts = tuple(float(m) for m in _PTS_RE.findall(done.stderr))
    codec = str(meta.get('codec', '')).split()[0] if meta.get('codec') else ''
    pix_fmt = str(meta.get('pix_fmt', '')).split('(')[0].strip()
    width, height = (int(v) for v in meta.get('size', (0, 0)))
    return VideoProbe(codec, pix_fmt, width, height, float(meta.get('fps', 0.0)), pts)


def video_info(probe_result: VideoProbe, fps: float) -> dict[str, object]:
    """The ``features[key]['info']`` dict LeRobot writes for a video feature (``get_video_info``)."""
    return {
        'video.fps': float(fps),
        'video.height': probe_result.height,
        'video.width': probe_result.width,
        'video.channels': 3,
        'video.codec': probe_result.codec,
        'video.pix_fmt': probe_result.pix_fmt,
        'video.is_depth_map': False,
        'has_audio': False,
    }
