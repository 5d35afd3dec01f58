"""Check a folder against the LeRobot v2.1 layout rules the pinned loader relies on.

What ``LeRobotDatasetMetadata`` / ``LeRobotDataset`` (openpi's pinned revision) read and assume:
``meta/info.json`` with ``codebase_version`` v2.1 and the path templates; ``tasks.jsonl``,
``episodes.jsonl`` and ``episodes_stats.jsonl`` (aggregated on load: every stat an array of at
least one dimension, ``count`` of shape (1,), and image-like keys (3, 1, 1)); every parquet file
under ``data/`` is one episode (``load_dataset('parquet', data_dir=...)`` reads them all); frames
1/fps apart within 1e-4 s (``check_timestamps_sync``); a global ``index`` contiguous across
episodes; and, for video features, one MP4 per episode whose frame k decodes at k / fps within
the same tolerance. Every problem found is collected, so one run shows them all.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from vt_dataset.errors import DatasetError, LayoutError
from vt_dataset.lerobot.layout import (
    CODEBASE_VERSION,
    DEFAULT_FEATURES,
    EPISODES_PATH,
    EPISODES_STATS_PATH,
    INFO_PATH,
    TASKS_PATH,
)
from vt_dataset.lerobot.video import probe

TOLERANCE_S = 1e-4
_INFO_KEYS = ('codebase_version', 'robot_type', 'total_episodes', 'total_frames', 'total_tasks', 'total_videos',
              'total_chunks', 'chunks_size', 'fps', 'splits', 'data_path', 'video_path', 'features')
_STAT_KEYS = ('min', 'max', 'mean', 'std', 'count')
_ARROW = {'float32': pa.float32(), 'float64': pa.float64(), 'int64': pa.int64(), 'bool': pa.bool_()}


def _jsonl(path: Path, problems: list[str]) -> list[dict[str, Any]]:
    rows = []
    try:
        lines = path.read_text().splitlines()
    except OSError:
        problems.append(f'{path.name}: missing')
        return rows
    for n, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError as exc:
            problems.append(f'{path.name}:{n}: not JSON: {exc.msg}')
    return rows


def _check_features(features: Any, problems: list[str]) -> dict[str, dict[str, Any]]:
    if not isinstance(features, dict):
        problems.append('info.json: features is not an object')
        return {}
    for key, default in DEFAULT_FEATURES.items():
        ft = features.get(key)
        if ft is None or ft.get('dtype') != default['dtype'] or list(ft.get('shape', [])) != default['shape']:
            problems.append(f'info.json: features.{key} must be {default}, got {ft}')
    for key, ft in features.items():
        if not isinstance(ft, dict) or not {'dtype', 'shape', 'names'} <= set(ft):
            problems.append(f'info.json: features.{key} needs dtype, shape and names')
            continue
        if ft['dtype'] == 'video':
            if len(ft['shape']) != 3 or ft['shape'][2] != 3:
                problems.append(f'info.json: features.{key}.shape {ft["shape"]} is not (h, w, 3)')
            if 'info' not in ft:
                problems.append(f'info.json: features.{key} has no video info')
        elif ft['dtype'] not in _ARROW and ft['dtype'] not in ('image', 'string'):
            problems.append(f'info.json: features.{key}.dtype {ft["dtype"]!r} unknown')
    return features


def _check_stats(row: dict[str, Any], features: dict[str, dict[str, Any]], problems: list[str]) -> None:
    where = f'episodes_stats.jsonl episode {row.get("episode_index")}'
    stats = row.get('stats')
    if not isinstance(stats, dict):
        problems.append(f'{where}: no stats object')
        return
    missing = sorted(set(features) - set(stats))
    if missing:
        problems.append(f'{where}: no stats for {", ".join(missing)}')
    for key, ft_stats in stats.items():
        if key not in features:
            problems.append(f'{where}: stats for unknown feature {key!r}')
            continue
        if not isinstance(ft_stats, dict) or set(ft_stats) != set(_STAT_KEYS):
            problems.append(f'{where}: {key} stats must have exactly {", ".join(_STAT_KEYS)}')
            continue
        for name, value in ft_stats.items():
            arr = np.asarray(value, dtype=np.float64)
            if arr.ndim == 0 or not np.all(np.isfinite(arr)):
                problems.append(f'{where}: {key}.{name} must be a finite array of >= 1 dimension')
            elif name == 'count' and arr.shape != (1,):
                problems.append(f'{where}: {key}.count has shape {arr.shape}, not (1,)')
            elif name != 'count':
                ft = features[key]
                want = (3, 1, 1) if ft['dtype'] in ('video', 'image') or 'image' in key else tuple(ft['shape'])
                if arr.shape != want:
                    problems.append(f'{where}: {key}.{name} has shape {arr.shape}, expected {want}')


def _check_parquet(path: Path, rel: str, ep: dict[str, Any], first_index: int, fps: int,
                   features: dict[str, dict[str, Any]], task_indices: set[int], problems: list[str]) -> None:
    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowInvalid) as exc:
        problems.append(f'{rel}: unreadable parquet: {exc}')
        return
    columns = {k for k, ft in features.items() if ft['dtype'] not in ('video',)}
    if set(table.column_names) != columns:
        problems.append(f'{rel}: columns {sorted(table.column_names)} != features {sorted(columns)}')
        return
    for key in columns:
        ft, field = features[key], table.schema.field(key)
        shape, base = list(ft['shape']), _ARROW.get(ft['dtype'])
        if shape == [1] and field.type != base:
            problems.append(f'{rel}: {key} is {field.type}, expected {base}')
        elif shape != [1] and not (pa.types.is_list(field.type) or pa.types.is_fixed_size_list(field.type)):
            problems.append(f'{rel}: {key} is {field.type}, expected a list of {base}')
        elif shape != [1]:
            values = np.asarray(table.column(key).to_pylist(), dtype=np.float64)
            if values.shape != (table.num_rows, shape[0]) or not np.all(np.isfinite(values)):
                problems.append(f'{rel}: {key} values are not {table.num_rows} x {shape[0]} finite numbers')
    n = ep['length']
    if table.num_rows != n:
        problems.append(f'{rel}: {table.num_rows} rows, episodes.jsonl says {n}')
        return
    col = {k: table.column(k).to_numpy() for k in DEFAULT_FEATURES}
    if not np.array_equal(col['frame_index'], np.arange(n)):
        problems.append(f'{rel}: frame_index is not 0..{n - 1}')
    if not np.all(col['episode_index'] == ep['episode_index']):
        problems.append(f'{rel}: episode_index column differs from {ep["episode_index"]}')
    if not np.array_equal(col['index'], first_index + np.arange(n)):
        problems.append(f'{rel}: index is not {first_index}..{first_index + n - 1}')
    err = np.abs(col['timestamp'].astype(np.float64) - np.arange(n) / fps)
    if err.size and err.max() > TOLERANCE_S:
        problems.append(f'{rel}: timestamp differs from frame_index / fps by up to {err.max():.2e} s')
    if not set(np.unique(col['task_index']).tolist()) <= task_indices:
        problems.append(f'{rel}: task_index values not in tasks.jsonl')


def _check_video(path: Path, rel: str, ft: dict[str, Any], n: int, fps: int, problems: list[str]) -> None:
    try:
        result = probe(path)
    except DatasetError as exc:
        problems.append(f'{rel}: {exc}')
        return
    if [result.height, result.width] != list(ft['shape'][:2]):
        problems.append(f'{rel}: {result.width}x{result.height}, feature shape is {ft["shape"]}')
    if len(result.pts_s) != n:
        problems.append(f'{rel}: {len(result.pts_s)} frames, episode has {n}')
        return
    err = np.abs(np.asarray(result.pts_s) - np.arange(n) / fps)
    if err.size and err.max() > TOLERANCE_S:
        problems.append(f'{rel}: frame times differ from frame_index / fps by up to {err.max():.2e} s')


def validate(root: str | Path, check_videos: bool = True) -> list[str]:
    """Every rule the dataset at ``root`` breaks (empty list: valid)."""
    root = Path(root)
    problems: list[str] = []
    try:
        info = json.loads((root / INFO_PATH).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        return [f'{INFO_PATH}: {exc}']
    for key in _INFO_KEYS:
        if key not in info:
            problems.append(f'info.json: no {key!r}')
    if problems:
        return problems
    if info['codebase_version'] != CODEBASE_VERSION:
        problems.append(f'info.json: codebase_version {info["codebase_version"]!r}, expected {CODEBASE_VERSION!r}')
    fps = info['fps']
    if not isinstance(fps, int) or fps <= 0:
        problems.append(f'info.json: fps {fps!r} is not a positive integer')
        return problems
    features = _check_features(info['features'], problems)
    tasks = _jsonl(root / TASKS_PATH, problems)
    if [t.get('task_index') for t in tasks] != list(range(len(tasks))) or len(tasks) != info['total_tasks']:
        problems.append(f'tasks.jsonl: task_index must run 0..{info["total_tasks"] - 1}')
    task_names = {t.get('task'): t.get('task_index') for t in tasks}
    episodes = _jsonl(root / EPISODES_PATH, problems)
    if [e.get('episode_index') for e in episodes] != list(range(info['total_episodes'])):
        problems.append(f'episodes.jsonl: episode_index must run 0..{info["total_episodes"] - 1} in order')
    if sum(int(e.get('length', 0)) for e in episodes) != info['total_frames']:
        problems.append('episodes.jsonl: lengths do not sum to total_frames')
    if info['splits'] != {'train': f'0:{info["total_episodes"]}'}:
        problems.append(f'info.json: splits {info["splits"]} != train 0:{info["total_episodes"]}')
    videos = [k for k, ft in features.items() if ft.get('dtype') == 'video']
    if info['total_videos'] != len(videos) * len(episodes):
        problems.append(f'info.json: total_videos {info["total_videos"]} != {len(videos)} x {len(episodes)}')
    stats_rows = _jsonl(root / EPISODES_STATS_PATH, problems)
    if [s.get('episode_index') for s in stats_rows] != [e.get('episode_index') for e in episodes]:
        problems.append('episodes_stats.jsonl: one row per episode, in episode order, is required')
    for row in stats_rows:
        _check_stats(row, features, problems)
    expected_files: set[Path] = set()
    first_index = 0
    chunks_size = int(info['chunks_size'])
    for ep in episodes:
        if 'length' not in ep or not isinstance(ep.get('tasks'), list):
            problems.append(f'episodes.jsonl: episode {ep.get("episode_index")} needs length and tasks')
            continue
        unknown = [t for t in ep['tasks'] if t not in task_names]
        if unknown:
            problems.append(f'episodes.jsonl: episode {ep["episode_index"]} tasks {unknown} not in tasks.jsonl')
        chunk = ep['episode_index'] // chunks_size
        rel = info['data_path'].format(episode_chunk=chunk, episode_index=ep['episode_index'])
        expected_files.add(root / rel)
        if not (root / rel).is_file():
            problems.append(f'{rel}: missing')
        else:
            _check_parquet(root / rel, rel, ep, first_index, fps, features,
                           {task_names[t] for t in ep['tasks'] if t in task_names}, problems)
        for key in videos:
            vrel = info['video_path'].format(episode_chunk=chunk, video_key=key, episode_index=ep['episode_index'])
            if not (root / vrel).is_file():
                problems.append(f'{vrel}: missing')
            elif check_videos:
                _check_video(root / vrel, vrel, features[key], int(ep['length']), fps, problems)
        first_index += int(ep['length'])
    extra = sorted(str(p.relative_to(root)) for p in (root / 'data').rglob('*.parquet') if p not in expected_files)
    if extra:
        problems.append(f'data/: parquet files that are no episode: {", ".join(extra)}')
    return problems


def check(root: str | Path, check_videos: bool = True) -> None:
    """Raise :class:`LayoutError` listing every broken rule."""
    problems = validate(root, check_videos)
    if problems:
        raise LayoutError(str(root), problems)
