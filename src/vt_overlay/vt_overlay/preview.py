"""Sample frames for the replay contact sheet (``--preview``): where contact is, and a zoom onto the pads.

A recording's first camera is cut into ``k`` equal slots of frames; each slot shows its frame of
strongest contact (the largest norm of a pad's mean reading; on a tie the one nearest the
slot's middle), so a sheet of a grasp shows arrows, not four frames of an empty gripper. Every
sample is kept as a small full view plus a zoom onto the pads (the box around every projected
taxel and arrow tip, the same box for every variant of that frame): on a 640x480 external view
the pads span a few dozen pixels, too few to judge arrows and markers in a thumbnail. The
picker keeps at most ``k`` frames per variant (streaming replay, bounded memory).
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np

#: width of the full view of a sample, pixels.
THUMB_WIDTH = 320
#: side of the (square) zoom of a sample, pixels.
ZOOM_SIDE = 240
#: the zoom box is at least this wide and tall in the camera image, pixels.
MIN_CROP = 48
#: pixels around the projected points inside the zoom box.
CROP_MARGIN = 10


@dataclasses.dataclass(frozen=True)
class Preview:
    """One sample frame of one variant: ``thumb`` and ``zoom`` are RGB uint8."""

    stamp_ns: int
    thumb: np.ndarray
    #: the pads region, magnified; None when the frame has no kinematics (nothing to zoom onto).
    zoom: np.ndarray | None
    #: magnification of ``zoom``.
    zoom_factor: float


def to_rgb(pixels: np.ndarray, encoding: str) -> np.ndarray:
    """An 8-bit RGB copy of a frame of any drawable encoding."""
    img = pixels
    if img.dtype == np.uint16:
        img = (img >> 8).astype(np.uint8)
    if img.ndim == 2:
        return cv2.cvtColor(np.ascontiguousarray(img), cv2.COLOR_GRAY2RGB)
    if encoding.startswith('bgr'):
        return cv2.cvtColor(np.ascontiguousarray(img[:, :, :3]), cv2.COLOR_BGR2RGB)
    return np.ascontiguousarray(img[:, :, :3])


def crop_box(uv: np.ndarray, ok: np.ndarray, width: int, height: int) -> tuple[int, int, int, int] | None:
    """A box (x0, y0, x1, y1) around the valid projected points, inside the image; None if none is.

    At least :data:`MIN_CROP` pixels wide and tall, :data:`CROP_MARGIN` around the points.

    :param uv: (..., 2) pixels.
    :param ok: (...) which points are valid.
    """
    pts = uv.reshape(-1, 2)[ok.reshape(-1)]
    pts = pts[(pts[:, 0] > -CROP_MARGIN) & (pts[:, 0] < width + CROP_MARGIN)
              & (pts[:, 1] > -CROP_MARGIN) & (pts[:, 1] < height + CROP_MARGIN)]
    if not len(pts):
        return None
    lo, hi = pts.min(axis=0) - CROP_MARGIN, pts.max(axis=0) + CROP_MARGIN
    box = []
    for axis, size in ((0, width), (1, height)):
        side = int(np.ceil(min(max(MIN_CROP, float(hi[axis] - lo[axis])), size)))
        start = int(np.clip(round((lo[axis] + hi[axis] - side) / 2), 0, size - side))
        box.append((start, start + side))
    (x0, x1), (y0, y1) = box
    return x0, y0, x1, y1


def make_preview(rgb: np.ndarray, stamp_ns: int, box: tuple[int, int, int, int] | None) -> Preview:
    """The full view and the zoom (``box`` of :func:`crop_box`, fitted into a square) of one RGB frame."""
    height = max(1, round(rgb.shape[0] * THUMB_WIDTH / rgb.shape[1]))
    thumb = cv2.resize(rgb, (THUMB_WIDTH, height), interpolation=cv2.INTER_AREA)
    if box is None:
        return Preview(stamp_ns, thumb, None, 0.0)
    x0, y0, x1, y1 = box
    scale = ZOOM_SIDE / max(x1 - x0, y1 - y0)
    w, h = max(1, round((x1 - x0) * scale)), max(1, round((y1 - y0) * scale))
    zoom = np.full((ZOOM_SIDE, ZOOM_SIDE, 3), 16, np.uint8)
    left, top = (ZOOM_SIDE - w) // 2, (ZOOM_SIDE - h) // 2
    zoom[top : top + h, left : left + w] = cv2.resize(rgb[y0:y1, x0:x1], (w, h), interpolation=cv2.INTER_CUBIC)
    return Preview(stamp_ns, thumb, zoom, scale)


class PreviewPicker:
    """Which frames of the first camera become samples: per slot, the one of strongest contact.

    :param samples: slots (sample frames per variant).
    :param count: frames of the first camera in the recording.
    """

    def __init__(self, samples: int, count: int) -> None:
        self.slots = min(samples, count)
        self.count = count
        self._best: list[tuple[float, dict[str, Preview]] | None] = [None] * self.slots

    def offer(self, index: int, contact: float) -> int | None:
        """The slot frame ``index`` (0-based) should fill, or None when its slot has a better frame.

        :param contact: the frame's contact strength (0 without contact or taxels).
        """
        if not self.slots:
            return None
        slot = min(self.slots - 1, index * self.slots // self.count)
        start, end = slot * self.count / self.slots, (slot + 1) * self.count / self.slots
        middle, half = (start + end - 1) / 2, max(1.0, (end - start) / 2)
        score = round(float(contact), 3) + 1e-6 * (1.0 - abs(index - middle) / half)  # ties: nearest the middle
        best = self._best[slot]
        if best is not None and best[0] >= score:
            return None
        self._best[slot] = (score, {})
        return slot

    def keep(self, slot: int, variant: str, preview: Preview) -> None:
        """Store ``variant``'s sample for ``slot`` (after :meth:`offer` gave it)."""
        best = self._best[slot]
        assert best is not None
        best[1][variant] = preview

    def previews(self) -> dict[str, list[Preview]]:
        """Variant -> its samples in time order."""
        out: dict[str, list[Preview]] = {}
        for best in self._best:
            if best is not None:
                for variant, preview in best[1].items():
                    out.setdefault(variant, []).append(preview)
        return out
