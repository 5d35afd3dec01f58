"""Paths, features and ``meta/info.json`` of a LeRobot v2.1 dataset.

The constants are those of ``lerobot/common/datasets/utils.py`` at the revision openpi pins:
one parquet file and one MP4 per camera for each episode, grouped in chunks of 1000 episodes;
``meta/episodes_stats.jsonl`` holds per-episode statistics (v2.1 aggregates them on load; without
them it falls back to the Hub). Feature names follow openpi's LIBERO conversion (``image``,
``wrist_image``, ``state``, ``actions``) so an openpi LIBERO-style data config reads the dataset
with only its ``repo_id`` changed.
"""

from __future__ import annotations

import dataclasses
from typing import Any

CODEBASE_VERSION = 'v2.1'
DEFAULT_CHUNK_SIZE = 1000
INFO_PATH = 'meta/info.json'
EPISODES_PATH = 'meta/episodes.jsonl'
EPISODES_STATS_PATH = 'meta/episodes_stats.jsonl'
TASKS_PATH = 'meta/tasks.jsonl'
DEFAULT_PARQUET_PATH = 'data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet'
DEFAULT_VIDEO_PATH = 'videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4'

#: Columns every v2.1 frame carries (``DEFAULT_FEATURES``).
DEFAULT_FEATURES: dict[str, dict[str, Any]] = {
    'timestamp': {'dtype': 'float32', 'shape': [1], 'names': None},
    'frame_index': {'dtype': 'int64', 'shape': [1], 'names': None},
    'episode_index': {'dtype': 'int64', 'shape': [1], 'names': None},
    'index': {'dtype': 'int64', 'shape': [1], 'names': None},
    'task_index': {'dtype': 'int64', 'shape': [1], 'names': None},
}


@dataclasses.dataclass(frozen=True)
class VectorFeature:
    """A float32 vector column (state, actions) with one name per component."""

    key: str
    names: tuple[str, ...]

    @property
    def size(self) -> int:
        return len(self.names)

    def feature(self) -> dict[str, Any]:
        return {'dtype': 'float32', 'shape': [self.size], 'names': list(self.names)}


@dataclasses.dataclass(frozen=True)
class VideoFeature:
    """A camera stored as MP4, frames (height, width, 3) RGB."""

    key: str
    height: int
    width: int

    def feature(self, info: dict[str, Any] | None = None) -> dict[str, Any]:
        out: dict[str, Any] = {'dtype': 'video', 'shape': [self.height, self.width, 3],
                               'names': ['height', 'width', 'channel']}
        if info is not None:
            out['info'] = info
        return out


@dataclasses.dataclass(frozen=True)
class DatasetLayout:
    """Which features a dataset has, its rate and its robot type."""

    fps: int
    videos: tuple[VideoFeature, ...]
    vectors: tuple[VectorFeature, ...]
    robot_type: str = 'xarm7'
    chunks_size: int = DEFAULT_CHUNK_SIZE

    def chunk(self, episode_index: int) -> int:
        return episode_index // self.chunks_size

    def data_path(self, episode_index: int) -> str:
        return DEFAULT_PARQUET_PATH.format(episode_chunk=self.chunk(episode_index), episode_index=episode_index)

    def video_path(self, episode_index: int, video_key: str) -> str:
        return DEFAULT_VIDEO_PATH.format(
            episode_chunk=self.chunk(episode_index), video_key=video_key, episode_index=episode_index
        )

    def features(self, video_infos: dict[str, dict[str, Any]] | None = None) -> dict[str, dict[str, Any]]:
        """The ``features`` of info.json: videos, vectors, then the default columns."""
        infos = video_infos or {}
        out: dict[str, dict[str, Any]] = {v.key: v.feature(infos.get(v.key)) for v in self.videos}
        out.update({v.key: v.feature() for v in self.vectors})
        out.update({k: dict(v) for k, v in DEFAULT_FEATURES.items()})
        return out

    def info(self, total_episodes: int, total_frames: int, total_tasks: int,
             video_infos: dict[str, dict[str, Any]] | None = None) -> dict[str, Any]:
        """``meta/info.json`` (``create_empty_dataset_info`` + the totals ``save_episode`` keeps)."""
        return {
            'codebase_version': CODEBASE_VERSION,
            'robot_type': self.robot_type,
            'total_episodes': total_episodes,
            'total_frames': total_frames,
            'total_tasks': total_tasks,
            'total_videos': total_episodes * len(self.videos),
            'total_chunks': (self.chunk(total_episodes - 1) + 1) if total_episodes else 0,
            'chunks_size': self.chunks_size,
            'fps': self.fps,
            'splits': {'train': f'0:{total_episodes}'},
            'data_path': DEFAULT_PARQUET_PATH,
            'video_path': DEFAULT_VIDEO_PATH if self.videos else None,
            'features': self.features(video_infos),
        }
