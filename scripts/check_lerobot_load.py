#!/usr/bin/env python3
"""Load exported LeRobot v2.1 datasets with real LeRobot and check every frame, as openpi reads them.

Our exporter (``vt-dataset export --format lerobot``) writes LeRobot v2.1 without importing
LeRobot; this script is the proof that LeRobot itself accepts the result. It runs in a separate
virtualenv holding ``lerobot`` (the v2.1 codebase: PyPI ``lerobot==0.3.3``, the closest
installable stand-in for the git revision openpi pins) and imports nothing of this project:
only the standard library, numpy, and lerobot with its own dependencies (torch, PyAV).

For each dataset folder it

1. loads ``LeRobotDatasetMetadata`` and checks the codebase version, the totals and the
   statistics aggregated from ``meta/episodes_stats.jsonl`` (every feature present, shapes
   (d,) / (1,) / (3, 1, 1), finite; vector and scalar min/max/mean equal to those of the frames);
2. for each video backend, builds ``LeRobotDataset(repo_id, root=DIR, video_backend=...)`` and
   reads every frame ``ds[i]``: tensor shape and dtype of every feature against
   ``meta/info.json``, images in [0, 1] and equal (mean absolute difference, 8-bit levels) to
   frame ``frame_index`` of the episode's MP4 decoded independently with PyAV, ``timestamp ==
   frame_index / fps``, ``index == i``, ``episode_index`` and ``frame_index`` from the episode
   lengths, and the task string (``meta.tasks[task_index]``, one of the episode's tasks);
3. builds the dataset exactly as openpi's data loader does -- no ``root`` (so LeRobot resolves
   ``HF_LEROBOT_HOME/<repo_id>``; the script points ``HF_LEROBOT_HOME`` at a temporary folder of
   symlinks) and ``delta_timestamps={ACTION_KEY: [t / fps for t in range(H)]}`` -- and checks
   every action chunk: shape (H, d), ``<key>_is_pad`` true exactly past the episode's end, and
   each step equal to the single-frame value of frame ``i + t`` (the episode's last frame when
   padded).

``HF_HUB_OFFLINE=1`` is set before LeRobot is imported, so a dataset LeRobot finds incomplete
fails here instead of being fetched from the Hub. Exit status 0 when every dataset passes, 1 on
the first mismatch (the message names the dataset, frame and key) or when LeRobot raises.

Example (from the repository root, after ``scripts/lerobot_check.sh`` made ``.venv-lerobot``)::

    .venv/bin/vt-dataset export data/sample --rig config/rig/xarm7_d435.yaml \\
        --scale data/sample/scale.yaml --baseline-samples 5 --task 'pick up the red cube' \\
        --variant none,multi_arrows -o /tmp/lr-export
    .venv-lerobot/bin/python scripts/check_lerobot_load.py /tmp/lr-export/none /tmp/lr-export/multi_arrows
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import warnings
from pathlib import Path
from typing import Any

import numpy as np

DEFAULT_BACKENDS = 'pyav,default'


class CheckError(Exception):
    """A dataset does not read back as its metadata says (the message names where)."""


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        description='Load LeRobot v2.1 dataset folders with real LeRobot (LeRobotDataset, '
        'LeRobotDatasetMetadata) and check every frame and every openpi-style action chunk.\n'
        'Exit status 0: every dataset passed; 1: a mismatch or a LeRobot error (message on stderr).',
        epilog='example:\n  .venv-lerobot/bin/python scripts/check_lerobot_load.py /tmp/lr-export/none '
        '/tmp/lr-export/multi_arrows',
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        'datasets',
        nargs='+',
        type=Path,
        metavar='DIR',
        help='dataset folders (each holding meta/info.json), e.g. vt-dataset export -o OUT '
        'gives OUT/<variant>',
    )
    parser.add_argument(
        '--backends',
        default=DEFAULT_BACKENDS,
        help='comma-separated video backends to read every frame with: pyav, torchcodec, '
        'video_reader, or "default" (no video_backend argument: LeRobot picks torchcodec '
        f'when installed, else pyav); default {DEFAULT_BACKENDS}',
    )
    parser.add_argument(
        '--action-key',
        default='actions',
        help='the feature openpi reads as an action chunk (its action_sequence_keys); '
        'default actions (our schemas and openpi LIBERO)',
    )
    parser.add_argument(
        '--horizon',
        type=int,
        default=10,
        help='action horizon H, in frames: delta_timestamps = [t / fps for t in range(H)]; default 10',
    )
    parser.add_argument(
        '--pixel-tolerance',
        type=float,
        default=0.5,
        help='largest mean absolute difference, in 8-bit levels, allowed between a frame '
        'LeRobot decodes and the same frame decoded with PyAV (and no other frame of the episode may be '
        'less than half as far); default 0.5',
    )
    parser.add_argument(
        '--timestamp-tolerance',
        type=float,
        default=1e-5,
        help='largest |timestamp - frame_index / fps| allowed, seconds (float32 storage); default 1e-5',
    )
    parser.add_argument(
        '--stats-tolerance',
        type=float,
        default=1e-4,
        help='largest difference allowed between the aggregated mean of a vector or scalar '
        'feature and the mean of its frames; default 1e-4',
    )
    args = parser.parse_args(argv)
    args.backends = [b.strip() for b in args.backends.split(',') if b.strip()]
    if not args.backends:
        parser.error('--backends names no backend')
    if args.horizon < 1:
        parser.error(f'--horizon must be >= 1, got {args.horizon}')
    return args


def _fail(where: str, problem: str) -> CheckError:
    return CheckError(f'{where}: {problem}')


def _array(value: Any) -> np.ndarray:
    """A tensor (or number) as numpy, without importing torch here."""
    return value.numpy() if hasattr(value, 'numpy') else np.asarray(value)


def _check_stats(name: str, meta: Any, features: dict[str, dict[str, Any]]) -> None:
    missing = sorted(set(features) - set(meta.stats))
    if missing:
        raise _fail(name, f'aggregated stats have no {", ".join(missing)}')
    for key, ft in features.items():
        for stat in ('min', 'max', 'mean', 'std', 'count'):
            if stat not in meta.stats[key]:
                raise _fail(name, f'stats[{key!r}] has no {stat!r}')
            value = np.asarray(meta.stats[key][stat], dtype=np.float64)
            if ft['dtype'] in ('video', 'image') and stat != 'count':
                want = (3, 1, 1)
            elif stat == 'count':
                want = (1,)
            else:
                want = tuple(ft['shape'])
            if value.shape != want:
                raise _fail(name, f'stats[{key!r}][{stat!r}] has shape {value.shape}, expected {want}')
            if not np.all(np.isfinite(value)):
                raise _fail(name, f'stats[{key!r}][{stat!r}] is not finite: {value.tolist()}')


def _check_stats_values(name: str, meta: Any, columns: dict[str, list[np.ndarray]], tol: float) -> None:
    """Aggregated min/max/mean of numeric features against the frames LeRobot returned."""
    for key, rows in columns.items():
        values = np.stack([np.atleast_1d(r).astype(np.float64) for r in rows])
        stats = meta.stats[key]
        for stat, got in (
            ('min', values.min(axis=0)),
            ('max', values.max(axis=0)),
            ('mean', values.mean(axis=0)),
        ):
            want = np.asarray(stats[stat], dtype=np.float64).reshape(got.shape)
            if not np.allclose(got, want, atol=tol, rtol=0):
                raise _fail(
                    name, f'stats[{key!r}][{stat!r}] = {want.tolist()} but the frames give {got.tolist()}'
                )
        if int(np.asarray(stats['count']).reshape(-1)[0]) != len(rows):
            raise _fail(name, f'stats[{key!r}][count] = {stats["count"]} but {len(rows)} frames were read')


class _Videos:
    """Frames of each episode's MP4 decoded with PyAV (LeRobot's own dependency), for comparison."""

    def __init__(self, root: Path, info: dict[str, Any]) -> None:
        self.root = root
        self.info = info
        self._cache: dict[tuple[int, str], np.ndarray] = {}

    def frames(self, episode: int, key: str) -> np.ndarray:
        """Every frame of one episode's video, (n, h, w, 3) uint8 RGB."""
        import av

        if (episode, key) not in self._cache:
            if any(k[0] != episode for k in self._cache):
                self._cache.clear()  # frames are read in episode order: keep one episode's videos only
            rel = self.info['video_path'].format(
                episode_chunk=episode // self.info['chunks_size'], video_key=key, episode_index=episode
            )
            with av.open(str(self.root / rel)) as container:
                self._cache[(episode, key)] = np.stack(
                    [f.to_ndarray(format='rgb24') for f in container.decode(video=0)]
                )
        return self._cache[(episode, key)]


def _check_pixels(where: str, key: str, img_chw: np.ndarray, frames: np.ndarray, k: int, tol: float) -> None:
    """LeRobot's frame must be MP4 frame ``k`` (within ``tol`` levels), no other a clearly better fit."""
    if k >= len(frames):
        raise _fail(where, f'{key}: frame_index {k} but the MP4 has {len(frames)} frames')
    got = img_chw.transpose(1, 2, 0).astype(np.float64) * 255.0
    diffs = np.abs(frames.astype(np.float64) - got[None]).mean(axis=(1, 2, 3))
    if diffs[k] > tol:
        raise _fail(
            where, f'{key}: differs from MP4 frame {k} by {diffs[k]:.3f} levels (mean abs), more than {tol}'
        )
    best = int(np.argmin(diffs))
    if diffs[best] < diffs[k] / 2:  # another frame fits clearly better (not decoder noise on a still scene)
        raise _fail(
            where,
            f'{key}: is MP4 frame {best} ({diffs[best]:.3f} levels off), not frame {k} ({diffs[k]:.3f}): '
            'LeRobot decoded the wrong frame for this timestamp',
        )


def _check_frame(
    where: str,
    item: dict[str, Any],
    features: dict[str, dict[str, Any]],
    videos: _Videos,
    expect: dict[str, Any],
    args: argparse.Namespace,
) -> None:
    for key, ft in features.items():
        if key not in item:
            raise _fail(where, f'{key}: missing from the item LeRobot returned')
        value = item[key]
        dtype = str(getattr(value, 'dtype', type(value).__name__)).replace('torch.', '')
        shape = tuple(getattr(value, 'shape', ()))
        if ft['dtype'] in ('video', 'image'):
            names = ft.get('names') or ['height', 'width', 'channel']
            h, w, c = (
                ft['shape'] if str(names[-1]).startswith('channel') else (*ft['shape'][1:], ft['shape'][0])
            )
            if shape != (c, h, w) or dtype != 'float32':
                raise _fail(
                    where, f'{key}: {dtype} {shape}, expected float32 {(c, h, w)} (info.json {ft["shape"]})'
                )
            img = _array(value)
            if img.min() < 0.0 or img.max() > 1.0:
                raise _fail(where, f'{key}: values in [{img.min()}, {img.max()}], expected [0, 1]')
            if ft['dtype'] == 'video':
                frames = videos.frames(expect['episode_index'], key)
                _check_pixels(where, key, img, frames, expect['frame_index'], args.pixel_tolerance)
            continue
        want_shape = () if list(ft['shape']) == [1] else tuple(ft['shape'])
        if shape != want_shape or dtype != ft['dtype']:
            raise _fail(
                where,
                f'{key}: {dtype} {shape}, expected {ft["dtype"]} {want_shape} (info.json {ft["shape"]})',
            )
        if not np.all(np.isfinite(_array(value))):
            raise _fail(where, f'{key}: not finite: {_array(value).tolist()}')
    for key in ('index', 'episode_index', 'frame_index'):
        got = int(_array(item[key]))
        if got != expect[key]:
            raise _fail(where, f'{key} = {got}, expected {expect[key]}')
    ts, want_ts = float(_array(item['timestamp'])), expect['frame_index'] / expect['fps']
    if abs(ts - want_ts) > args.timestamp_tolerance:
        raise _fail(where, f'timestamp = {ts!r}, expected frame_index / fps = {want_ts!r}')
    task_index = int(_array(item['task_index']))
    task = expect['tasks'].get(task_index)
    if item.get('task') != task or task not in expect['episode_tasks']:
        raise _fail(
            where,
            f'task = {item.get("task")!r} (task_index {task_index} -> {task!r}), episode tasks '
            f'{expect["episode_tasks"]}',
        )


def _import_lerobot() -> Any:
    """``lerobot.datasets.lerobot_dataset`` (PyPI 0.3.x), else ``lerobot.common.datasets.lerobot_dataset``
    (the git revision openpi pins)."""
    try:
        import lerobot.datasets.lerobot_dataset as module
    except ModuleNotFoundError as exc:
        if exc.name not in ('lerobot.datasets', 'lerobot.datasets.lerobot_dataset'):
            raise
        import lerobot.common.datasets.lerobot_dataset as module
    return module


def check_dataset(root: Path, repo_id: str, args: argparse.Namespace) -> str:
    """Every check on one dataset; returns the summary line or raises CheckError."""
    lr = _import_lerobot()

    name = str(root)
    info_path = root / 'meta' / 'info.json'
    try:
        info = json.loads(info_path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise _fail(name, f'cannot read meta/info.json: {exc}') from exc
    features = info['features']
    fps = info['fps']
    stage = 'LeRobotDatasetMetadata'
    try:
        meta = lr.LeRobotDatasetMetadata(repo_id, root=root)
        version = meta.info.get('codebase_version')
        if version != 'v2.1':  # LeRobot only warns about a minor-version mismatch
            raise _fail(name, f'codebase_version {version!r}, expected v2.1')
        if (meta.total_episodes, meta.total_frames, meta.fps) != (
            info['total_episodes'],
            info['total_frames'],
            fps,
        ):
            raise _fail(
                name,
                f'metadata totals {(meta.total_episodes, meta.total_frames, meta.fps)} differ from info.json',
            )
        _check_stats(name, meta, features)
        starts, ep_of = {}, []
        for ep in sorted(meta.episodes):
            starts[ep] = len(ep_of)
            ep_of += [ep] * meta.episodes[ep]['length']
        if len(ep_of) != meta.total_frames:
            raise _fail(name, f'episode lengths add up to {len(ep_of)}, total_frames is {meta.total_frames}')
        videos = _Videos(root, info)
        numeric = [k for k, ft in features.items() if ft['dtype'] not in ('video', 'image', 'string')]
        used = []
        singles: dict[str, list[np.ndarray]] = {}
        for backend in args.backends:
            stage = f'LeRobotDataset(video_backend={backend})'
            kwargs = {} if backend == 'default' else {'video_backend': backend}
            ds = lr.LeRobotDataset(repo_id, root=root, **kwargs)
            used.append(backend if backend != 'default' else f'default={ds.video_backend}')
            if len(ds) != meta.total_frames or ds.num_episodes != meta.total_episodes:
                raise _fail(
                    name,
                    f'{stage}: {len(ds)} frames / {ds.num_episodes} episodes, meta says '
                    f'{meta.total_frames} / {meta.total_episodes}',
                )
            columns: dict[str, list[np.ndarray]] = {k: [] for k in numeric}
            for i in range(len(ds)):
                stage = f'{backend}: ds[{i}]'
                item = ds[i]
                ep = ep_of[i]
                expect = {
                    'index': i,
                    'episode_index': ep,
                    'frame_index': i - starts[ep],
                    'fps': fps,
                    'tasks': meta.tasks,
                    'episode_tasks': meta.episodes[ep]['tasks'],
                }
                _check_frame(f'{name}: {backend}: frame {i}', item, features, videos, expect, args)
                for k in numeric:
                    columns[k].append(_array(item[k]))
            _check_stats_values(f'{name}: {backend}', meta, columns, args.stats_tolerance)
            singles = columns
        key, horizon = args.action_key, args.horizon
        if key not in features:
            raise _fail(
                name, f'no feature {key!r} to read as action chunks (features: {", ".join(features)})'
            )
        stage = (
            f'openpi-style LeRobotDataset({repo_id!r}, '
            f'delta_timestamps={{{key!r}: [t / {fps} for t in range({horizon})]}})'
        )
        meta_home = lr.LeRobotDatasetMetadata(repo_id)  # root from HF_LEROBOT_HOME, as openpi does
        chunked = lr.LeRobotDataset(
            repo_id, delta_timestamps={key: [t / meta_home.fps for t in range(horizon)]}
        )
        size = int(np.prod(features[key]['shape']))
        want_shape = (horizon,) if size == 1 else (horizon, size)
        for i in range(len(chunked)):
            stage = f'openpi-style chunk {i}'
            item = chunked[i]
            where = f'{name}: chunk {i} ({key}, H={horizon})'
            chunk = _array(item[key])
            if tuple(chunk.shape) != want_shape:
                raise _fail(where, f'shape {tuple(chunk.shape)}, expected {want_shape}')
            pad = _array(item[f'{key}_is_pad']).astype(bool)
            ep = ep_of[i]
            last = starts[ep] + meta.episodes[ep]['length'] - 1
            for t in range(horizon):
                j = i + t
                want_pad = j > last
                if bool(pad[t]) != want_pad:
                    raise _fail(
                        where,
                        f'{key}_is_pad[{t}] = {bool(pad[t])}, expected {want_pad} '
                        f'(episode {ep} ends at frame {last})',
                    )
                ref = singles[key][min(j, last)]
                if not np.array_equal(chunk[t], ref):
                    raise _fail(
                        where, f'step {t} = {chunk[t].tolist()}, but frame {min(j, last)} has {ref.tolist()}'
                    )
    except CheckError:
        raise
    except Exception as exc:  # whatever LeRobot raises is the finding: report it, and where
        raise _fail(name, f'LeRobot raised during {stage}: {type(exc).__name__}: {exc}') from exc
    shapes = ', '.join(
        f'{k} {ft["shape"][1]}x{ft["shape"][0]}' for k, ft in features.items() if ft['dtype'] == 'video'
    )
    return (
        f'OK {name}: v2.1, {meta.total_episodes} episode(s), {meta.total_frames} frames @ {fps} fps, '
        f'videos [{shapes}], {len(meta.tasks)} task(s); every frame read with {", ".join(used)}; '
        f'{len(chunked)} {key} chunks H={horizon} via HF_LEROBOT_HOME; {len(meta.stats)} stats keys'
    )


def _err(line: str) -> None:
    sys.stderr.write(line + '\n')


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    roots = [p.resolve() for p in args.datasets]
    for root in roots:
        if not (root / 'meta' / 'info.json').is_file():
            _err(f'FAIL {root}: no meta/info.json (not a LeRobot dataset folder)')
            return 1
    with tempfile.TemporaryDirectory(prefix='lerobot-home-') as home:
        # Both must be set before lerobot is imported (it reads them at import time).
        os.environ['HF_LEROBOT_HOME'] = home
        os.environ['HF_HUB_OFFLINE'] = '1'
        warnings.filterwarnings(
            'ignore', message='.*video decoding and encoding capabilities of torchvision.*'
        )
        repo_ids = []
        for n, root in enumerate(roots):
            repo_id = f'local/{n:02d}_{root.name}'
            (Path(home) / 'local').mkdir(exist_ok=True)
            (Path(home) / repo_id).symlink_to(root, target_is_directory=True)
            repo_ids.append(repo_id)
        try:
            lerobot_dataset = _import_lerobot()
        except ImportError as exc:
            _err(
                f'FAIL: cannot import lerobot.datasets.lerobot_dataset ({exc}); run this with the LeRobot '
                'venv (scripts/lerobot_check.sh makes one)'
            )
            return 1
        from datasets.utils.logging import disable_progress_bar  # LeRobot's dependency

        disable_progress_bar()  # one 'Generating train split' bar per load otherwise
        if lerobot_dataset.CODEBASE_VERSION != 'v2.1':
            _err(
                f'FAIL: this lerobot reads {lerobot_dataset.CODEBASE_VERSION} datasets, not v2.1 '
                '(install requirements/lerobot.txt)'
            )
            return 1
        for root, repo_id in zip(roots, repo_ids, strict=True):
            try:
                sys.stdout.write(check_dataset(root, repo_id, args) + '\n')
                sys.stdout.flush()
            except CheckError as exc:
                _err(f'FAIL {exc}')
                return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
