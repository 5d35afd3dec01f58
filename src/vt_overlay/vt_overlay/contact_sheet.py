"""Contact sheets: sample frames of every variant in one PNG (replay ``--preview``, the README picture).

One row per variant, its name in a label strip above it; each sample is its full view and, to
its right, the zoom onto the pads (:mod:`vt_overlay.preview`), with the sample's time since
the start of the recording and the zoom's magnification written above them.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from vt_msgs_py.errors import VtError
from vt_overlay.preview import ZOOM_SIDE, Preview

LABEL_HEIGHT = 34
GAP = 6
FONT = cv2.FONT_HERSHEY_SIMPLEX
LABEL_RGB = (245, 245, 245)
NOTE_RGB = (190, 190, 190)
STRIP_RGB = 32


def _text(img: np.ndarray, text: str, x: int, y: int, scale: float, colour: tuple[int, int, int], thickness: int) -> None:
    cv2.putText(img, text, (x, y), FONT, scale, colour, thickness, cv2.LINE_AA)


def contact_sheet(rows: dict[str, list[Preview]], start_ns: int = 0) -> np.ndarray:
    """An RGB image: one row per variant (its name above it), its samples side by side.

    :param rows: variant -> samples (the same frames, in the same order, for every variant).
    :param start_ns: the recording's start, for the times written above the samples.
    :raises VtError: when there is no sample at all.
    """
    if not rows or not any(rows.values()):
        raise VtError('contact sheet: no sample frames to show')
    samples = max(len(p) for p in rows.values())
    thumb_h = max(p.thumb.shape[0] for previews in rows.values() for p in previews)
    thumb_w = max(p.thumb.shape[1] for previews in rows.values() for p in previews)
    zoom = any(p.zoom is not None for previews in rows.values() for p in previews)
    cell_w = thumb_w + (GAP + ZOOM_SIDE if zoom else 0)
    row_h = max(thumb_h, ZOOM_SIDE if zoom else 0)
    width = samples * cell_w + (samples - 1) * GAP
    parts = []
    for name, previews in rows.items():
        label = np.full((LABEL_HEIGHT, width, 3), STRIP_RGB, np.uint8)
        row = np.zeros((row_h, width, 3), np.uint8)
        name_w = cv2.getTextSize(name, FONT, 0.75, 2)[0][0]
        for k, preview in enumerate(previews):
            x = k * (cell_w + GAP)
            note = f't = {(preview.stamp_ns - start_ns) / 1e9:.2f} s'
            if preview.zoom is not None:
                note += f'  |  right: zoom x{preview.zoom_factor:.1f} onto the pads'
            _text(label, note, max(x + 6, name_w + 24) if k == 0 else x + 6, LABEL_HEIGHT - 11, 0.5, NOTE_RGB, 1)
            th, tw = preview.thumb.shape[:2]
            row[:th, x : x + tw] = preview.thumb
            if preview.zoom is not None:
                zx = x + thumb_w + GAP
                row[: preview.zoom.shape[0], zx : zx + preview.zoom.shape[1]] = preview.zoom
        _text(label, name, 6, LABEL_HEIGHT - 9, 0.75, LABEL_RGB, 2)
        parts += [label, row]
    return np.concatenate(parts, axis=0)


def write_png(path: str | Path, rgb: np.ndarray) -> None:
    """Write an RGB image as PNG.

    :raises VtError: when the file cannot be written.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(target), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, 6]):
        raise VtError(f'{target}: cannot write the PNG')
