"""Line plots with error bands, drawn with OpenCV (no matplotlib on the robot PC or here).

Enough for the characterization figure of Appendix B.3: one curve per sensor, mean ± std as a
translucent band, axes with round-number ticks, labels and a legend, written as PNG.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from vt_dataset.errors import DatasetError

#: BGR colours for successive series (colour-blind-safe Okabe-Ito palette).
PALETTE = ((178, 114, 0), (0, 159, 230), (115, 158, 0), (167, 121, 204), (0, 94, 213), (66, 228, 240))
_FONT = cv2.FONT_HERSHEY_SIMPLEX


@dataclasses.dataclass(frozen=True)
class Series:
    """One curve: x and y (same length), optional symmetric band ``y ± band``."""

    label: str
    x: np.ndarray
    y: np.ndarray
    band: np.ndarray | None = None


def nice_ticks(lo: float, hi: float, count: int = 6) -> np.ndarray:
    """Round-number ticks covering [lo, hi] (1, 2 or 5 times a power of ten apart)."""
    if not math.isfinite(lo) or not math.isfinite(hi):
        raise DatasetError(f'cannot plot a non-finite range [{lo}, {hi}]')
    if hi <= lo:
        hi = lo + 1.0
    raw = (hi - lo) / max(count - 1, 1)
    power = 10 ** math.floor(math.log10(raw))
    step = next(m * power for m in (1, 2, 5, 10) if m * power >= raw)
    return np.arange(math.floor(lo / step) * step, hi + step * 0.5, step)


def _label(value: float) -> str:
    return f'{value:g}' if abs(value) < 1e5 else f'{value:.1e}'


def line_plot(series: Sequence[Series], path: str | Path, title: str, x_label: str, y_label: str,
              size: tuple[int, int] = (900, 600)) -> np.ndarray:
    """Draw ``series`` and write a PNG; returns the BGR image."""
    if not series:
        raise DatasetError('nothing to plot')
    width, height = size
    left, right, top, bottom = 90, 30, 50, 70
    xs = np.concatenate([np.asarray(s.x, float) for s in series])
    lows = np.concatenate([np.asarray(s.y, float) - (0 if s.band is None else np.asarray(s.band, float)) for s in series])
    highs = np.concatenate([np.asarray(s.y, float) + (0 if s.band is None else np.asarray(s.band, float)) for s in series])
    xt, yt = nice_ticks(float(xs.min()), float(xs.max())), nice_ticks(min(0.0, float(lows.min())), float(highs.max()))
    x0, x1, y0, y1 = xt[0], xt[-1], yt[0], yt[-1]

    def px(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        u = left + (np.asarray(x, float) - x0) / (x1 - x0) * (width - left - right)
        v = height - bottom - (np.asarray(y, float) - y0) / (y1 - y0) * (height - top - bottom)
        return np.stack([u, v], axis=-1).round().astype(np.int32)

    img = np.full((height, width, 3), 255, dtype=np.uint8)
    for t in xt:
        (u, _), = px(np.array([t]), np.array([y0]))
        cv2.line(img, (int(u), top), (int(u), height - bottom), (235, 235, 235), 1)
        cv2.putText(img, _label(t), (int(u) - 12, height - bottom + 22), _FONT, 0.45, (60, 60, 60), 1, cv2.LINE_AA)
    for t in yt:
        (_, v), = px(np.array([x0]), np.array([t]))
        cv2.line(img, (left, int(v)), (width - right, int(v)), (235, 235, 235), 1)
        cv2.putText(img, _label(t), (36, int(v) + 5), _FONT, 0.45, (60, 60, 60), 1, cv2.LINE_AA)
    cv2.rectangle(img, (left, top), (width - right, height - bottom), (80, 80, 80), 1)
    for k, s in enumerate(series):
        colour = PALETTE[k % len(PALETTE)]
        x, y = np.asarray(s.x, float), np.asarray(s.y, float)
        order = np.argsort(x)
        x, y = x[order], y[order]
        if s.band is not None:
            band = np.asarray(s.band, float)[order]
            poly = np.concatenate([px(x, y + band), px(x[::-1], (y - band)[::-1])])
            layer = img.copy()
            cv2.fillPoly(layer, [poly], colour, cv2.LINE_AA)
            img = cv2.addWeighted(layer, 0.25, img, 0.75, 0)
        pts = px(x, y)
        cv2.polylines(img, [pts], False, colour, 2, cv2.LINE_AA)
        for p in pts:
            cv2.circle(img, (int(p[0]), int(p[1])), 3, colour, -1, cv2.LINE_AA)
        ly = top + 20 + 22 * k
        cv2.line(img, (left + 15, ly - 5), (left + 45, ly - 5), colour, 3, cv2.LINE_AA)
        cv2.putText(img, s.label, (left + 52, ly), _FONT, 0.5, (30, 30, 30), 1, cv2.LINE_AA)
    cv2.putText(img, title, (left, 32), _FONT, 0.65, (20, 20, 20), 1, cv2.LINE_AA)
    cv2.putText(img, x_label, (width // 2 - 60, height - 20), _FONT, 0.55, (20, 20, 20), 1, cv2.LINE_AA)
    label = np.full((30, 300, 3), 255, np.uint8)
    cv2.putText(label, y_label, (5, 21), _FONT, 0.55, (20, 20, 20), 1, cv2.LINE_AA)
    rotated = cv2.rotate(label, cv2.ROTATE_90_COUNTERCLOCKWISE)
    h = min(rotated.shape[0], height)
    img[(height - h) // 2:(height - h) // 2 + h, 0:30] = np.minimum(img[(height - h) // 2:(height - h) // 2 + h, 0:30],
                                                                 rotated[:h])
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), img):
        raise DatasetError(f'{path}: cannot write the PNG')
    return img
