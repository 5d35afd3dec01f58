"""Episodes as ``.npz`` archives, written frame by frame in constant memory.

One archive per episode, ``<root>/episode_NNNNNN.npz``, holding one array per feature (images
(L, H, W, 3) uint8, ``state``/``actions`` (L, d) float32), ``timestamp`` (L,) float32 =
frame_index / fps, ``frame_index`` (L,) int64 and ``prompt`` (a 0-d unicode array); ``np.load``
reads it as usual. The length is known before the first frame (from the first pass), so each
array's image array is a memory-mapped ``.npy`` on disk next to the archive, filled frame by frame
(nothing is held back in memory), and copied into the zip when the episode closes (a zip file
takes one member at a time). ``episodes.jsonl`` lists index, task and length.
"""

from __future__ import annotations

import json
import shutil
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from vt_dataset.errors import DatasetError
from vt_dataset.lerobot.layout import DatasetLayout
from vt_dataset.lerobot.writer import EpisodeResult


def npz_path(root: str | Path, episode_index: int) -> Path:
    return Path(root) / f'episode_{episode_index:06d}.npz'


class NpzEpisodeWriter:
    """The npz counterpart of :class:`~vt_dataset.lerobot.writer.EpisodeWriter` (same ``add``/``close``)."""

    def __init__(self, root: str | Path, layout: DatasetLayout, episode_index: int, task: str, length: int) -> None:
        self.path = npz_path(root, episode_index)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.layout, self.episode_index, self.task, self.length = layout, episode_index, task, length
        self.frames = 0
        self._tmp = self.path.with_suffix('.npz.part')
        self._parts = self.path.with_suffix('.parts')
        self._parts.mkdir(exist_ok=True)
        self._maps: dict[str, np.memmap] = {
            v.key: np.lib.format.open_memmap(self._parts / f'{v.key}.npy', mode='w+', dtype=np.uint8,
                                             shape=(length, v.height, v.width, 3))
            for v in layout.videos
        }
        self._vectors: dict[str, list[np.ndarray]] = {v.key: [] for v in layout.vectors}

    def add(self, images: Mapping[str, np.ndarray], vectors: Mapping[str, np.ndarray]) -> None:
        if self.frames >= self.length:
            raise DatasetError(f'{self.path}: more than the announced {self.length} frames')
        for v in self.layout.videos:
            img = np.ascontiguousarray(images[v.key], dtype=np.uint8)
            if img.shape != (v.height, v.width, 3):
                raise DatasetError(f'{self.path}: {v.key} frame {self.frames} is {img.shape}')
            self._maps[v.key][self.frames] = img
        for v in self.layout.vectors:
            self._vectors[v.key].append(np.asarray(vectors[v.key], dtype=np.float32).reshape(v.size))
        self.frames += 1

    def _small(self, key: str, array: np.ndarray) -> None:
        with self._zip.open(f'{key}.npy', 'w', force_zip64=True) as handle:
            np.lib.format.write_array(handle, np.asarray(array), allow_pickle=False)

    def close(self) -> EpisodeResult:
        if self.frames != self.length:
            self.abort()
            raise DatasetError(f'{self.path}: {self.frames} frames written, {self.length} announced')
        self._zip = zipfile.ZipFile(self._tmp, 'w', compression=zipfile.ZIP_STORED, allowZip64=True)
        for key, mapped in self._maps.items():
            mapped.flush()
            del mapped
            self._zip.write(self._parts / f'{key}.npy', arcname=f'{key}.npy')
        self._maps = {}
        frame_index = np.arange(self.length, dtype=np.int64)
        for v in self.layout.vectors:
            self._small(v.key, np.stack(self._vectors[v.key]) if self.length else np.zeros((0, v.size), np.float32))
        self._small('timestamp', (frame_index / self.layout.fps).astype(np.float32))
        self._small('frame_index', frame_index)
        self._small('prompt', np.array(self.task))
        self._zip.close()
        self._tmp.replace(self.path)
        shutil.rmtree(self._parts, ignore_errors=True)
        return EpisodeResult(self.episode_index, self.length, self.task, {})

    def abort(self) -> None:
        self._maps = {}
        shutil.rmtree(self._parts, ignore_errors=True)
        self._tmp.unlink(missing_ok=True)


def write_npz_index(root: str | Path, episodes: Sequence[EpisodeResult], fps: float) -> None:
    """``episodes.jsonl``: one line per episode (index, task, length, fps)."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    with (root / 'episodes.jsonl').open('w') as handle:
        for e in sorted(episodes, key=lambda e: e.episode_index):
            handle.write(json.dumps({'episode_index': e.episode_index, 'task': e.task, 'length': e.length,
                                     'fps': fps, 'file': npz_path(root, e.episode_index).name}) + '\n')
