"""Post-hoc normalization of raw taxel recordings (``/vt/taxels/raw``) for replay and tuning.

The driver publishes ``normalized = clip((raw - baseline) / scale, -1, 1)`` per channel
(docs/serial-protocol.md, "Normalization"); recordings keep the raw topic so that any scale file
can be applied later. The scale file is the one ``vt-sensor stats`` writes (``pads``,
``taxels_per_pad``, ``scale[pad][taxel][axis]`` in microtesla); it is read here without
importing the driver package, which the overlay does not depend on. With ``baseline_samples``
K > 0 the mean of the first K raw samples is subtracted first (for recordings whose raw topic
carries no baseline subtraction).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from vt_msgs_py.convert import TaxelFrame
from vt_msgs_py.errors import ConfigError


def load_scale(path: str | Path, pads: list[str], taxels_per_pad: int) -> np.ndarray:
    """(P, N, 3) scale in ``pads`` order (microtesla per unit).

    :raises ConfigError: naming the file and field: unreadable, missing key, wrong shape, a pad
        the rig has but the file lacks, or a non-positive entry.
    """
    source = str(path)
    try:
        data = yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        raise ConfigError(source, '', f'cannot read the scale file: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        raise ConfigError(source, '', f'not valid YAML: {exc}') from None
    if not isinstance(data, dict):
        raise ConfigError(source, '', 'expected a mapping with pads, taxels_per_pad and scale')
    for key in ('pads', 'taxels_per_pad', 'scale'):
        if key not in data:
            raise ConfigError(source, key, 'missing')
    file_pads = data['pads']
    if not isinstance(file_pads, list) or not all(isinstance(p, str) for p in file_pads):
        raise ConfigError(source, 'pads', f'expected a list of pad names, got {file_pads!r}')
    if data['taxels_per_pad'] != taxels_per_pad:
        raise ConfigError(source, 'taxels_per_pad', f'{data["taxels_per_pad"]!r} in the file, the rig layout has {taxels_per_pad}')
    try:
        scale = np.array(data['scale'], dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError(source, 'scale', 'expected [pad][taxel][x, y, z] numbers') from None
    if scale.shape != (len(file_pads), taxels_per_pad, 3):
        raise ConfigError(source, 'scale', f'shape {scale.shape}, expected ({len(file_pads)}, {taxels_per_pad}, 3)')
    if not (np.isfinite(scale).all() and (scale > 0).all()):
        bad = tuple(int(i) for i in np.argwhere(~(np.isfinite(scale) & (scale > 0)))[0])
        raise ConfigError(source, f'scale[{bad[0]}][{bad[1]}][{bad[2]}]', f'{scale[bad]!r} is not a positive finite number')
    missing = [p for p in pads if p not in file_pads]
    if missing:
        raise ConfigError(source, 'pads', f'{file_pads} lacks the rig pad(s) {missing}')
    return scale[[file_pads.index(p) for p in pads]]


class Normalizer:
    """Raw TaxelFrames -> normalized ones, as the driver would have published them.

    :param scale: (P, N, 3) microtesla per unit, in ``pads`` order.
    :param pads: the pad names of ``scale``.
    :param baseline_samples: subtract the mean of the first K raw samples (0: none).
    """

    def __init__(self, scale: np.ndarray, pads: list[str], baseline_samples: int = 0) -> None:
        self.scale = scale
        self.pads = tuple(pads)
        self.baseline_samples = baseline_samples
        self._sum: np.ndarray | None = None
        self._count = 0
        self.baseline: np.ndarray | None = None if baseline_samples > 0 else np.zeros_like(scale)

    def __call__(self, frame: TaxelFrame) -> TaxelFrame | None:
        """The normalized frame, or ``None`` while the baseline is still being taken (not published)."""
        readings = self._reorder(frame)
        if self.baseline is None:
            self._sum = readings.copy() if self._sum is None else self._sum + readings
            self._count += 1
            if self._count >= self.baseline_samples:
                self.baseline = self._sum / self._count
            return None
        normalized = np.clip((readings - self.baseline) / self.scale, -1.0, 1.0)
        return TaxelFrame(frame.stamp_ns, self.pads, normalized, True, self._frame_ids(frame))

    def _reorder(self, frame: TaxelFrame) -> np.ndarray:
        if frame.pads == self.pads:
            return np.asarray(frame.readings, dtype=np.float64)
        try:
            return np.stack([frame.readings[frame.pads.index(p)] for p in self.pads])
        except ValueError:
            raise ConfigError('taxel recording', 'pads', f'{list(frame.pads)} lacks a pad of {list(self.pads)}') from None

    def _frame_ids(self, frame: TaxelFrame) -> tuple[str, ...]:
        if frame.pads == self.pads:
            return frame.frame_ids
        return tuple(frame.frame_ids[frame.pads.index(p)] for p in self.pads)
