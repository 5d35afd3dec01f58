"""Writing a LeRobot v2.1 dataset: episodes in parallel, metadata once at the end.

Episode indices and the global frame ``index`` must be known before an episode is written, so
the exporter decides them from the first (cheap) pass over the recordings; each worker process
then writes its episodes' parquet and MP4 files with an :class:`EpisodeWriter` and returns an
:class:`EpisodeResult`; :func:`write_meta` writes ``meta/*`` in episode order. Parquet files carry
the ``huggingface`` schema metadata that ``datasets`` writes, so ``load_dataset('parquet')``
restores the exact feature types (fixed-length float32 sequences, int64 scalars).
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from vt_dataset.errors import DatasetError
from vt_dataset.lerobot.layout import (
    EPISODES_PATH,
    EPISODES_STATS_PATH,
    INFO_PATH,
    TASKS_PATH,
    DatasetLayout,
)
from vt_dataset.lerobot.stats import ImageStats, numeric_stats, serialize_stats
from vt_dataset.lerobot.video import VideoOptions, VideoWriter, probe, video_info


@dataclasses.dataclass(frozen=True)
class EpisodeResult:
    """What :func:`write_meta` needs from a written episode."""

    episode_index: int
    length: int
    task: str
    stats: dict[str, dict[str, np.ndarray]]


def _hf_feature(dtype: str, size: int | None) -> dict[str, Any]:
    value = {'dtype': dtype, '_type': 'Value'}
    return value if size is None else {'feature': value, 'length': size, '_type': 'Sequence'}


class EpisodeWriter:
    """One episode of one dataset: frames in, parquet + one MP4 per camera out.

    :param root: the dataset folder.
    :param episode_index: this episode's index (contiguous from 0 across the dataset).
    :param index_start: global index of this episode's first frame (sum of earlier lengths).
    :param task_index: index of the episode's task in ``meta/tasks.jsonl``.
    :param length: frames that will be added (fixes which frames the image stats sample).
    """

    def __init__(self, root: str | Path, layout: DatasetLayout, episode_index: int, index_start: int,
                 task_index: int, task: str, length: int, video: VideoOptions | None = None) -> None:
        self.root = Path(root)
        self.layout = layout
        self.episode_index = episode_index
        self.index_start = index_start
        self.task_index = task_index
        self.task = task
        self.length = length
        self.frames = 0
        self._vectors: dict[str, list[np.ndarray]] = {v.key: [] for v in layout.vectors}
        self._videos = {
            v.key: VideoWriter(self.root / layout.video_path(episode_index, v.key), v.width, v.height,
                               layout.fps, video)
            for v in layout.videos
        }
        self._image_stats = {v.key: ImageStats(length) for v in layout.videos}

    def add(self, images: Mapping[str, np.ndarray], vectors: Mapping[str, np.ndarray]) -> None:
        """Append frame ``self.frames``: one RGB uint8 image per video key, one vector per vector key."""
        if self.frames >= self.length:
            raise DatasetError(f'episode {self.episode_index}: more than the announced {self.length} frames')
        for key, writer in self._videos.items():
            writer.write(images[key])
            self._image_stats[key].add(self.frames, images[key])
        for spec in self.layout.vectors:
            value = np.asarray(vectors[spec.key], dtype=np.float32).reshape(-1)
            if value.shape[0] != spec.size or not np.all(np.isfinite(value)):
                raise DatasetError(f'episode {self.episode_index} frame {self.frames}: {spec.key} = {value!r} '
                                   f'is not {spec.size} finite numbers')
            self._vectors[spec.key].append(value)
        self.frames += 1

    def close(self) -> EpisodeResult:
        """Finish the videos, write the parquet file, return the episode's stats."""
        for writer in self._videos.values():
            writer.close()
        if self.frames != self.length:
            raise DatasetError(f'episode {self.episode_index}: {self.frames} frames written, {self.length} announced')
        n = self.frames
        columns: dict[str, np.ndarray] = {k: np.stack(v) if v else np.zeros((0, 0), np.float32)
                                          for k, v in self._vectors.items()}
        frame_index = np.arange(n, dtype=np.int64)
        columns['timestamp'] = (frame_index / self.layout.fps).astype(np.float32)
        columns['frame_index'] = frame_index
        columns['episode_index'] = np.full(n, self.episode_index, dtype=np.int64)
        columns['index'] = self.index_start + frame_index
        columns['task_index'] = np.full(n, self.task_index, dtype=np.int64)
        self._write_parquet(columns)
        stats: dict[str, dict[str, np.ndarray]] = {k: s.result() for k, s in self._image_stats.items()}
        stats.update({k: numeric_stats(v) for k, v in columns.items()})
        return EpisodeResult(self.episode_index, n, self.task, stats)

    def _write_parquet(self, columns: dict[str, np.ndarray]) -> None:
        arrays, fields, hf = [], [], {}
        for spec in self.layout.vectors:
            values = columns[spec.key].astype(np.float32)
            flat = pa.array(values.reshape(-1), type=pa.float32())
            if spec.size == 1:  # LeRobot stores a shape-(1,) feature as a scalar Value column
                arrays.append(flat)
                fields.append(pa.field(spec.key, pa.float32()))
                hf[spec.key] = _hf_feature('float32', None)
                continue
            arrays.append(pa.FixedSizeListArray.from_arrays(flat, spec.size))
            fields.append(pa.field(spec.key, pa.list_(pa.float32(), spec.size)))
            hf[spec.key] = _hf_feature('float32', spec.size)
        for key, dtype, pa_type in (('timestamp', 'float32', pa.float32()), ('frame_index', 'int64', pa.int64()),
                                    ('episode_index', 'int64', pa.int64()), ('index', 'int64', pa.int64()),
                                    ('task_index', 'int64', pa.int64())):
            arrays.append(pa.array(columns[key], type=pa_type))
            fields.append(pa.field(key, pa_type))
            hf[key] = _hf_feature(dtype, None)
        schema = pa.schema(fields, metadata={'huggingface': json.dumps({'info': {'features': hf}})})
        path = self.root / self.layout.data_path(self.episode_index)
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(pa.Table.from_arrays(arrays, schema=schema), path)

    def abort(self) -> None:
        """Close and delete this episode's partial files (after a failure)."""
        for writer in self._videos.values():
            writer.close()
            writer.path.unlink(missing_ok=True)
        (self.root / self.layout.data_path(self.episode_index)).unlink(missing_ok=True)


def prepare_root(root: str | Path, overwrite: bool = False) -> Path:
    """Create an empty dataset folder; an existing non-empty one is refused unless ``overwrite``."""
    root = Path(root)
    if root.exists() and any(root.iterdir()):
        if not overwrite:
            raise DatasetError(f'{root}: exists and is not empty (use --overwrite to replace it)')
        shutil.rmtree(root)
    root.mkdir(parents=True, exist_ok=True)
    return root


def _jsonl(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open('w') as handle:
        for row in rows:
            handle.write(json.dumps(row, ensure_ascii=False) + '\n')


def write_meta(root: str | Path, layout: DatasetLayout, episodes: Sequence[EpisodeResult],
               tasks: Sequence[str]) -> dict[str, Any]:
    """Write ``meta/info.json``, ``episodes.jsonl``, ``tasks.jsonl``, ``episodes_stats.jsonl``.

    :param episodes: every written episode (any order; indices must be 0..n-1).
    :param tasks: task strings in task-index order.
    :return: the info dict written.
    """
    root = Path(root)
    episodes = sorted(episodes, key=lambda e: e.episode_index)
    if [e.episode_index for e in episodes] != list(range(len(episodes))):
        raise DatasetError(f'{root}: episode indices {[e.episode_index for e in episodes]} are not 0..n-1')
    infos = {}
    if episodes:
        for spec in layout.videos:
            infos[spec.key] = video_info(probe(root / layout.video_path(0, spec.key), timestamps=False), layout.fps)
    info = layout.info(len(episodes), sum(e.length for e in episodes), len(tasks), infos)
    path = root / INFO_PATH
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(info, indent=4, ensure_ascii=False))
    _jsonl(root / TASKS_PATH, [{'task_index': i, 'task': t} for i, t in enumerate(tasks)])
    _jsonl(root / EPISODES_PATH, [{'episode_index': e.episode_index, 'tasks': [e.task], 'length': e.length}
                                  for e in episodes])
    _jsonl(root / EPISODES_STATS_PATH, [{'episode_index': e.episode_index, 'stats': serialize_stats(e.stats)}
                                        for e in episodes])
    return info
