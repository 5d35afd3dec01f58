"""Per-episode statistics with the semantics of LeRobot's ``compute_episode_stats``.

Numeric columns: min, max, mean, std (population) over the episode's frames, shape (d,) for a
vector and (1,) for a scalar column; ``count`` is ``[frames]``. Video features: a subset of frames
(``sample_indices``: between 100 and 10,000, growing as length ** 0.75, evenly spaced), images
larger than 300 px on the long side stride-downsampled towards 150 px, pixel values / 255, reduced
per channel to shape (3, 1, 1); ``count`` is the number of sampled frames. Video stats are
accumulated while frames stream past, so no episode is ever held in memory.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def estimate_num_samples(dataset_len: int, min_num_samples: int = 100, max_num_samples: int = 10_000,
                         power: float = 0.75) -> int:
    """How many frames LeRobot samples from an episode of ``dataset_len`` frames."""
    if dataset_len < min_num_samples:
        min_num_samples = dataset_len
    return max(min_num_samples, min(int(dataset_len**power), max_num_samples))


def sample_indices(data_len: int) -> list[int]:
    """The frame indices LeRobot samples for image statistics."""
    num_samples = estimate_num_samples(data_len)
    return np.round(np.linspace(0, data_len - 1, num_samples)).astype(int).tolist()


def auto_downsample_height_width(img_chw: np.ndarray, target_size: int = 150,
                                 max_size_threshold: int = 300) -> np.ndarray:
    _, height, width = img_chw.shape
    if max(width, height) < max_size_threshold:
        return img_chw
    factor = int(width / target_size) if width > height else int(height / target_size)
    return img_chw[:, ::factor, ::factor]


def numeric_stats(values: np.ndarray) -> dict[str, np.ndarray]:
    """Stats of an (N,) or (N, d) column: (1,)-shaped for scalars, (d,) for vectors."""
    values = np.asarray(values)
    keepdims = values.ndim == 1
    return {
        'min': np.min(values, axis=0, keepdims=keepdims),
        'max': np.max(values, axis=0, keepdims=keepdims),
        'mean': np.mean(values, axis=0, keepdims=keepdims),
        'std': np.std(values, axis=0, keepdims=keepdims),
        'count': np.array([len(values)]),
    }


_LEVELS = np.arange(256, dtype=np.float64)
_LEVELS_SQ = _LEVELS**2


class ImageStats:
    """Accumulates LeRobot's per-channel image statistics over the sampled frames of one episode.

    :param length: frames in the episode (decides which are sampled).
    """

    def __init__(self, length: int) -> None:
        self.wanted = set(sample_indices(length)) if length > 0 else set()
        self.count = 0
        self._min = np.full(3, np.inf)
        self._max = np.full(3, -np.inf)
        self._sum = np.zeros(3)
        self._sumsq = np.zeros(3)
        self._pixels = 0

    def add(self, frame_index: int, rgb_hwc: np.ndarray) -> None:
        """Offer frame ``frame_index`` (uint8 HWC); only sampled frames are counted.

        Sums come from a 256-bin histogram per channel (exact for uint8, and a few times faster
        than float reductions over every pixel).
        """
        if frame_index not in self.wanted:
            return
        img = np.asarray(rgb_hwc)
        height, width = img.shape[:2]
        if max(width, height) >= 300:  # auto_downsample_height_width, on HWC
            factor = int(width / 150) if width > height else int(height / 150)
            img = img[::factor, ::factor]
        for c in range(3):
            hist = np.bincount(np.ascontiguousarray(img[:, :, c]).ravel(), minlength=256).astype(np.float64)
            present = np.flatnonzero(hist)
            self._min[c] = min(self._min[c], float(present[0]))
            self._max[c] = max(self._max[c], float(present[-1]))
            self._sum[c] += float(hist @ _LEVELS)
            self._sumsq[c] += float(hist @ _LEVELS_SQ)
        self._pixels += img.shape[0] * img.shape[1]
        self.count += 1

    def result(self) -> dict[str, np.ndarray]:
        """min/max/mean/std of shape (3, 1, 1) in [0, 1], count (1,)."""
        if self.count == 0:
            zeros = np.zeros((3, 1, 1))
            return {'min': zeros, 'max': zeros, 'mean': zeros, 'std': zeros, 'count': np.array([0])}
        mean = self._sum / self._pixels
        var = np.maximum(self._sumsq / self._pixels - mean**2, 0.0)
        shape = (3, 1, 1)
        return {
            'min': (self._min / 255.0).reshape(shape),
            'max': (self._max / 255.0).reshape(shape),
            'mean': (mean / 255.0).reshape(shape),
            'std': (np.sqrt(var) / 255.0).reshape(shape),
            'count': np.array([self.count]),
        }


def serialize_stats(stats: dict[str, dict[str, np.ndarray]]) -> dict[str, dict[str, Any]]:
    """Lists for JSON, as LeRobot's ``serialize_dict`` writes them."""
    return {key: {name: np.asarray(value).tolist() for name, value in ft.items()} for key, ft in stats.items()}


def aggregate_stats(stats_list: list[dict[str, dict[str, np.ndarray]]]) -> dict[str, dict[str, np.ndarray]]:
    """LeRobot's ``aggregate_stats``: count-weighted means and the parallel variance formula."""
    keys = {k for stats in stats_list for k in stats}
    out: dict[str, dict[str, np.ndarray]] = {}
    for key in keys:
        group = [s[key] for s in stats_list if key in s]
        means = np.stack([np.asarray(s['mean'], dtype=np.float64) for s in group])
        variances = np.stack([np.asarray(s['std'], dtype=np.float64) ** 2 for s in group])
        counts = np.stack([np.asarray(s['count']) for s in group])
        total = counts.sum(axis=0)
        while counts.ndim < means.ndim:
            counts = np.expand_dims(counts, axis=-1)
        mean = (means * counts).sum(axis=0) / total
        var = ((variances + (means - mean) ** 2) * counts).sum(axis=0) / total
        out[key] = {
            'min': np.min(np.stack([np.asarray(s['min']) for s in group]), axis=0),
            'max': np.max(np.stack([np.asarray(s['max']) for s in group]), axis=0),
            'mean': mean,
            'std': np.sqrt(var),
            'count': total,
        }
    return out
