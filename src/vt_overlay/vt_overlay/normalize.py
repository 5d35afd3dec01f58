"""Post-hoc normalization of raw taxel recordings (``/vt/taxels/raw``) for replay and tuning.

The driver publishes ``normalized = clip((raw - baseline) / scale, -1, 1)`` per channel
(docs/serial-protocol.md, "Normalization"); recordings keep the raw topic so that any scale file
can be applied later. The scale file is the one ``vt-sensor stats`` writes (``pads``,
``taxels_per_pad``, ``scale[pad][taxel][axis]`` in microtesla), read by the workspace's one
reader, :func:`vt_msgs_py.scale_file.load_scale`. With ``baseline_samples`` K > 0 the mean of
the first K raw samples is subtracted first (for recordings whose raw topic carries no baseline
subtraction).
"""

from __future__ import annotations

import numpy as np

from vt_msgs_py.convert import TaxelFrame
from vt_msgs_py.errors import ConfigError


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
