"""Contact sheets: sample frames of every variant in one PNG (replay ``--preview``, the README picture)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from vt_msgs_py.errors import VtError

LABEL_HEIGHT = 22


def contact_sheet(rows: dict[str, list[np.ndarray]]) -> np.ndarray:
    """An RGB image: one row per variant (its name above it), its sample frames side by side."""
    if not rows or not any(rows.values()):
        raise VtError('contact sheet: no sample frames to show')
    width = max(sum(img.shape[1] for img in imgs) for imgs in rows.values() if imgs)
    parts = []
    for name, imgs in rows.items():
        label = np.full((LABEL_HEIGHT, width, 3), 30, np.uint8)
        cv2.putText(label, name, (6, LABEL_HEIGHT - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
        height = max((img.shape[0] for img in imgs), default=1)
        row = np.zeros((height, width, 3), np.uint8)
        x = 0
        for img in imgs:
            row[: img.shape[0], x : x + img.shape[1]] = img
            x += img.shape[1]
        parts += [label, row]
    return np.concatenate(parts, axis=0)


def write_png(path: str | Path, rgb: np.ndarray) -> None:
    """Write an RGB image as PNG.

    :raises VtError: when the file cannot be written.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(target), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)):
        raise VtError(f'{target}: cannot write the PNG')
