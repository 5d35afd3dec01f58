"""Sensor characterization (Appendix B.3): response r = ||s||_2 against a reference normal force.

``s`` stacks every channel of one sensor (a pad: 9 taxels x 3 axes = 27 values), baseline-
subtracted microtesla as ``/vt/taxels/raw`` carries them; a per-trial resting offset, when the
trial names a baseline window, is subtracted first (the paper's s_i = s~_i - s_i^0). Two inputs:

* a trials CSV, one row per trial: ``force_n, bag, start_s, end_s`` and optionally ``sensor``
  (a label), ``pad`` (default: every pad, each its own sensor), ``baseline_start_s``,
  ``baseline_end_s``; times in seconds from the recording's first message, ``bag`` relative to
  the CSV. A trial's response is the mean r over its window; a force level's mean and std are
  over its trials (the paper: 20 trials per depth);
* recordings with a force topic (geometry_msgs/WrenchStamped, e.g. the FT sensor): every taxel
  sample is paired with the nearest force sample (|force.z|) and binned to ``bin_n`` newtons.

Monotonicity: a sensor passes when its mean response increases strictly with force, allowing a
dip of at most ``tolerance`` µT between neighbouring levels.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from vt_dataset.errors import DatasetError, TableError
from vt_dataset.plot import Series, line_plot
from vt_msgs_py.bag import bag_info, open_bag
from vt_msgs_py.convert import taxels_to_numpy
from vt_msgs_py.errors import BagError, ConversionError


@dataclasses.dataclass(frozen=True)
class Level:
    """One force level of one sensor: its trials' mean and (sample) std response, µT."""

    sensor: str
    force_n: float
    n: int
    mean: float
    std: float


@dataclasses.dataclass(frozen=True)
class Monotonicity:
    sensor: str
    monotonic: bool
    violations: tuple[tuple[float, float], ...]  # (force before, force after) where the mean fell


def _pad_series(bag: str, topic: str) -> tuple[np.ndarray, tuple[str, ...], np.ndarray, int]:
    """All taxel samples of a recording: log times (ns), pad names, (T, P, N*3) readings, and the log
    time of the recording's first message on any topic (trial windows count from it: cameras and
    the arm often start before the tactile driver)."""
    stamps, readings, pads = [], [], ()
    try:
        first = bag_info(bag).start_ns
        for msg in open_bag(bag, topics=[topic]):
            frame = taxels_to_numpy(msg.decode())
            pads = frame.pads
            stamps.append(msg.log_time_ns)
            readings.append(np.asarray(frame.readings).reshape(len(frame.pads), -1))
    except (BagError, ConversionError) as exc:
        raise DatasetError(f'{bag}: {exc}') from None
    if not readings:
        raise DatasetError(f'{bag}: no TaxelArray on {topic}')
    return np.asarray(stamps, dtype=np.int64), tuple(pads), np.stack(readings), int(first)


def responses(readings: np.ndarray, offset: np.ndarray | None = None) -> np.ndarray:
    """r = ||s - s0||_2 over the last axis (all channels of one sensor)."""
    s = readings if offset is None else readings - offset
    return np.linalg.norm(s, axis=-1)


def _levels(groups: dict[tuple[str, float], list[float]]) -> list[Level]:
    out = []
    for (sensor, force), values in sorted(groups.items()):
        arr = np.asarray(values, dtype=np.float64)
        out.append(Level(sensor, force, arr.size, float(arr.mean()),
                         float(arr.std(ddof=1)) if arr.size > 1 else 0.0))
    return out


def _float(row: dict[str, str], key: str, source: str, line: int, default: float | None = None) -> float:
    cell = (row.get(key) or '').strip()
    if not cell:
        if default is None:
            raise TableError(source, line, f'{key}: missing')
        return default
    try:
        return float(cell)
    except ValueError:
        raise TableError(source, line, f'{key}: {cell!r} is not a number') from None


def from_trials(csv_path: str | Path, topic: str = '/vt/taxels/raw') -> list[Level]:
    """Levels from a trials CSV (see the module docstring)."""
    csv_path = Path(csv_path)
    try:
        rows = list(csv.DictReader(csv_path.read_text().splitlines()))
    except OSError as exc:
        raise TableError(str(csv_path), 0, f'cannot read: {exc.strerror}') from None
    cache: dict[str, tuple[np.ndarray, tuple[str, ...], np.ndarray, int]] = {}
    groups: dict[tuple[str, float], list[float]] = {}
    for line, row in enumerate(rows, start=2):
        force = _float(row, 'force_n', str(csv_path), line)
        bag = (row.get('bag') or '').strip()
        if not bag:
            raise TableError(str(csv_path), line, 'bag: missing')
        path = str((csv_path.parent / bag) if not Path(bag).is_absolute() else Path(bag))
        if path not in cache:
            cache[path] = _pad_series(path, topic)
        stamps, pads, readings, first = cache[path]
        t = (stamps - first) / 1e9
        lo, hi = _float(row, 'start_s', str(csv_path), line), _float(row, 'end_s', str(csv_path), line)
        window = (t >= lo) & (t <= hi)
        if not window.any():
            raise TableError(str(csv_path), line, f'no taxel sample of {bag} between {lo} and {hi} s')
        offset = None
        if (row.get('baseline_start_s') or '').strip():
            b0 = _float(row, 'baseline_start_s', str(csv_path), line)
            b1 = _float(row, 'baseline_end_s', str(csv_path), line)
            base = (t >= b0) & (t <= b1)
            if not base.any():
                raise TableError(str(csv_path), line, f'no taxel sample of {bag} in the baseline window')
            offset = readings[base].mean(axis=0)
        wanted = (row.get('pad') or '').strip()
        if wanted and wanted not in pads:
            raise TableError(str(csv_path), line, f'pad {wanted!r} not in {bag} (pads: {", ".join(pads)})')
        label = (row.get('sensor') or '').strip()
        for p, pad in enumerate(pads):
            if wanted and pad != wanted:
                continue
            r = responses(readings[window, p], None if offset is None else offset[p])
            sensor = label or f'{Path(bag).name}/{pad}'
            groups.setdefault((sensor, force), []).append(float(r.mean()))
    return _levels(groups)


def from_force_topic(bags: Sequence[str | Path], force_topic: str, bin_n: float,
                     topic: str = '/vt/taxels/raw', max_gap_s: float = 0.05) -> list[Level]:
    """Levels from recordings that carry the reference force (WrenchStamped |force.z|, newtons)."""
    if bin_n <= 0:
        raise DatasetError(f'force bin must be positive, got {bin_n}')
    groups: dict[tuple[str, float], list[float]] = {}
    for bag in bags:
        stamps, pads, readings, _ = _pad_series(str(bag), topic)
        f_stamps, forces = [], []
        for msg in open_bag(bag, topics=[force_topic]):
            f_stamps.append(msg.log_time_ns)
            forces.append(abs(float(msg.decode().wrench.force.z)))
        if not forces:
            raise DatasetError(f'{bag}: no WrenchStamped on {force_topic}')
        fs, fv = np.asarray(f_stamps, dtype=np.int64), np.asarray(forces)
        idx = np.clip(np.searchsorted(fs, stamps), 0, len(fs) - 1)
        prev = np.clip(idx - 1, 0, len(fs) - 1)
        near = np.where(np.abs(fs[prev] - stamps) < np.abs(fs[idx] - stamps), prev, idx)
        ok = np.abs(fs[near] - stamps) <= max_gap_s * 1e9
        level = np.round(fv[near] / bin_n) * bin_n
        for p, pad in enumerate(pads):
            r = responses(readings[:, p])
            for value, force in zip(r[ok], level[ok], strict=True):
                groups.setdefault((f'{Path(bag).name}/{pad}', float(force)), []).append(float(value))
    return _levels(groups)


def monotonicity(levels: Sequence[Level], tolerance: float = 0.0) -> list[Monotonicity]:
    """Per sensor: does the mean response rise with force (dips up to ``tolerance`` µT allowed)?"""
    out = []
    for sensor in dict.fromkeys(level.sensor for level in levels):
        curve = sorted((lv for lv in levels if lv.sensor == sensor), key=lambda lv: lv.force_n)
        bad = tuple((a.force_n, b.force_n) for a, b in zip(curve, curve[1:], strict=False)
                    if b.mean <= a.mean - tolerance or (tolerance == 0.0 and b.mean <= a.mean))
        out.append(Monotonicity(sensor, not bad, bad))
    return out


LEVEL_HEADER = ('sensor', 'force_n', 'n', 'mean_ut', 'std_ut')


def level_rows(levels: Sequence[Level]) -> list[list[object]]:
    return [[lv.sensor, lv.force_n, lv.n, lv.mean, lv.std] for lv in levels]


def plot_levels(levels: Sequence[Level], path: str | Path) -> None:
    """Mean response vs force per sensor, std as a band (the paper's Fig. 2e)."""
    series = []
    for sensor in dict.fromkeys(level.sensor for level in levels):
        curve = [lv for lv in levels if lv.sensor == sensor]
        series.append(Series(sensor, np.array([lv.force_n for lv in curve]), np.array([lv.mean for lv in curve]),
                             np.array([0.0 if math.isnan(lv.std) else lv.std for lv in curve])))
    line_plot(series, path, 'Sensor response vs normal force', 'normal force (N)', 'response ||s|| (uT)')
