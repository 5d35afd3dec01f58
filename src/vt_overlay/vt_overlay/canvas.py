"""Drawing on a camera frame in place: antialiased primitives, blended per layer in their bounding boxes.

The naive overlay draws on a full-frame copy and ``cv2.addWeighted``-s the whole frame, which
costs more than everything else in the pipeline put together (about 250 us at 640x480). Here a
:class:`Layer` collects groups of primitives, each with its pixel bounding box;
:meth:`Canvas.blend` merges overlapping boxes, refreshes only those regions of a reused
full-size scratch buffer from the frame, draws there (in full-image coordinates, so no point is
shifted), and blends each region back into the frame with the layer's opacity. Pixels outside
every box are never read or written. Coordinates are float pixels, drawn with 4 fractional bits
(``shift=4``), so arrow ends land within 1/32 px of the projected points.

Colours are given as RGB (the rig file's convention) and converted once per encoding: BGR order
for ``bgr8``/``bgra8``, an opaque alpha channel for ``rgba8``/``bgra8``, luma for mono, x257 for
16-bit images (OpenCV antialiases 8-bit images only; 16-bit ones get plain edges).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import cv2
import numpy as np

SHIFT = 4
ONE = 1 << SHIFT
#: encodings drawn on: (channels, BGR order, 16-bit)
DRAWABLE: dict[str, tuple[int, bool, bool]] = {
    'rgb8': (3, False, False),
    'bgr8': (3, True, False),
    'rgba8': (4, False, False),
    'bgra8': (4, True, False),
    'mono8': (1, False, False),
    'mono16': (1, False, True),
}
#: pixel coordinates are clamped to this range before drawing, so the 1/16 px int32 cannot overflow.
COORD_LIMIT = 1e5

#: nearby regions merge when their union adds fewer pixels than this (see :meth:`Canvas.regions`).
MERGE_PIXELS = 3000.0

#: OpenCV calls: ('fill', pts, colour) | ('fill_each', pts, colour) | ('lines', pts, colour, thickness)
#: | ('rect', pts, colour, thickness)
#: | ('text', pts, colour, thickness, text, scale); pts are int32 (K, n, 2) in 1/16 px.
Op = tuple[Any, ...]
Box = tuple[float, float, float, float]


@dataclasses.dataclass(frozen=True)
class Style:
    """Sizes that scale with the image (so a 224x224 policy input and a 1080p frame look alike), pixels."""

    thickness: int
    marker_radius: float
    head: float
    font_scale: float

    @classmethod
    def for_size(cls, width: int, height: int) -> Style:
        short = min(width, height)
        return cls(
            thickness=max(1, round(short / 480)),
            marker_radius=max(1.5, short / 160),
            head=max(3.0, short / 80),
            font_scale=max(0.3, short / 1200),
        )


def encode_color(rgb: Sequence[int], encoding: str) -> tuple[float, ...]:
    """The cv2 colour tuple for an RGB colour (0..255) on an image of ``encoding``."""
    channels, bgr, wide = DRAWABLE[encoding]
    r, g, b = (float(v) for v in rgb)
    gain = 257.0 if wide else 1.0
    if channels == 1:
        return (round(0.299 * r + 0.587 * g + 0.114 * b) * gain,)
    colour = (b, g, r) if bgr else (r, g, b)
    if channels == 4:
        colour = (*colour, 255.0)
    return tuple(c * gain for c in colour)


def fixed(pts: np.ndarray) -> np.ndarray:
    """Float pixels -> int32 1/16 px, truncated (error < 1/16 px; coordinates within +-:data:`COORD_LIMIT`)."""
    return (pts * ONE).astype(np.int32)


def clamp(uv: np.ndarray) -> np.ndarray:
    """Clamp pixel coordinates in place to +-:data:`COORD_LIMIT` (a point almost on the camera plane)."""
    np.minimum(uv, COORD_LIMIT, out=uv)
    np.maximum(uv, -COORD_LIMIT, out=uv)
    return uv


def _unit_ring(sides: int) -> np.ndarray:
    angle = np.linspace(0.0, 2 * np.pi, sides, endpoint=False)
    return np.stack([np.cos(angle), np.sin(angle)], axis=1)


_RINGS = {sides: _unit_ring(sides) for sides in (6, 8, 12, 16)}


def ring_sides(radius: float) -> int:
    """Polygon sides approximating a disc of ``radius`` pixels: 6 below 3 px, 8 below 5 px, else 12.

    Antialiased, a hexagon of radius 3 px cannot be told from a disc (nor from ``cv2.circle``);
    every side costs time.
    """
    return 6 if radius < 3 else 8 if radius < 5 else 12


def unit_ring(sides: int) -> np.ndarray:
    """(sides, 2) points on the unit circle (6, 8, 12 or 16 sides; shared, do not modify)."""
    return _RINGS[sides]


def disc_polygons(centres: np.ndarray, radius: float | np.ndarray) -> np.ndarray:
    """(..., n, 2) polygons approximating discs at (..., 2) centres (:func:`ring_sides` corners).

    :param radius: pixels; a scalar, or one per pad for (P, K, 2) centres.
    """
    if np.ndim(radius) == 0:
        ring = _RINGS[ring_sides(float(radius))] * float(radius)
        return centres[..., None, :] + ring
    radii = np.asarray(radius, dtype=float)
    ring = _RINGS[ring_sides(float(radii.max()))][None, None] * radii[:, None, None, None]
    return centres[..., None, :] + ring


def disc_ops(polygons: np.ndarray, color: tuple[float, ...], batches: list[np.ndarray] | bool | str | None) -> list[Op]:
    """Fill ops for (K, n, 2) fixed-point disc polygons.

    ``fillPoly`` fills several polygons with the even-odd rule, so the overlap of two discs in
    one call would stay empty: ``batches`` None/False draws all in one call, True one call per
    disc, ``'hull'`` the convex hull of all of them (for discs that overlap so much that their
    union is that hull up to a sub-pixel dent), a list of index arrays one call per batch of
    discs that do not overlap each other.
    """
    if not len(polygons):
        return []
    if batches is None or batches is False:
        return [('fill', polygons, color)]
    if isinstance(batches, str):
        return [('fill_each', cv2.convexHull(polygons.reshape(-1, 2)).reshape(1, -1, 2), color)]
    if batches is True or len(batches) >= len(polygons):
        return [('fill_each', polygons, color)]
    return [('fill', polygons[index], color) for index in batches if len(index)]


def fixed_box(pts: np.ndarray, margin: float) -> Box:
    """Bounding box (x0, y0, x1, y1), pixels, of int32 1/16-px points of any shape (..., 2), grown by ``margin``.

    One ``cv2.boundingRect`` call: a third of the cost of two numpy reductions at these sizes.
    """
    x, y, w, h = cv2.boundingRect(np.ascontiguousarray(pts).reshape(-1, 2))
    return (x / ONE - margin, y / ONE - margin, (x + w) / ONE + margin, (y + h) / ONE + margin)


def box_of(pts: np.ndarray, margin: float) -> Box:
    """Bounding box (x0, y0, x1, y1) of float pixel points, grown by ``margin`` pixels."""
    flat = pts.reshape(-1, 2)
    lo, hi = flat.min(axis=0), flat.max(axis=0)
    return (float(lo[0]) - margin, float(lo[1]) - margin, float(hi[0]) + margin, float(hi[1]) + margin)


class Layer:
    """Groups of primitives drawn with one opacity; built by a renderer, consumed by :meth:`Canvas.blend`.

    :param alpha: opacity in (0, 1]; 1 draws straight onto the frame.
    """

    def __init__(self, alpha: float) -> None:
        self.alpha = float(alpha)
        self.groups: list[tuple[Box, list[Op]]] = []

    def __bool__(self) -> bool:
        return bool(self.groups)

    def add(self, box: Box, ops: list[Op]) -> None:
        """A group: ops whose strokes all lie inside ``box`` (pixels)."""
        if ops:
            self.groups.append((box, ops))

    # convenience: one group per call, box computed from the points
    def polylines(self, pts: np.ndarray, color: tuple[float, ...], thickness: int = 1) -> None:
        """Open antialiased polylines, ``pts`` float (K, n, 2) pixels, all of one colour."""
        if pts.size:
            self.add(box_of(pts, thickness + 2.0), [('lines', fixed(pts), color, thickness)])

    def discs(self, centres: np.ndarray, radius: float, color: tuple[float, ...]) -> None:
        """Filled antialiased discs at (K, 2) pixel centres (drawn one by one: they may overlap)."""
        if centres.size:
            self.add(box_of(centres, radius + 2.0), disc_ops(fixed(disc_polygons(centres, radius)), color, len(centres) > 1))

    def rectangle(self, x0: float, y0: float, x1: float, y1: float, color: tuple[float, ...], thickness: int = -1) -> None:
        """Axis-aligned rectangle in pixels; ``thickness=-1`` fills it."""
        pts = np.array([[[x0, y0], [x1, y1]]])
        self.add(box_of(pts, max(thickness, 0) + 2.0), [('rect', fixed(pts), color, thickness)])

    def text(self, x: float, y: float, text: str, color: tuple[float, ...], scale: float, thickness: int = 1) -> None:
        """``cv2.putText`` (Hershey simplex) with its baseline-left corner at (x, y) pixels."""
        (w, h), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, thickness)
        box = (x - 2, y - h - 2, x + w + 2, y + base + 2)
        self.add(box, [('text', np.array([[[round(x), round(y)]]], np.int32), color, thickness, text, scale)])


class Canvas:
    """One output frame being drawn on (shape, dtype and encoding of the input).

    :param image: the output buffer, drawn on in place.
    :param encoding: one of :data:`DRAWABLE`.
    """

    def __init__(self, image: np.ndarray, encoding: str) -> None:
        if encoding not in DRAWABLE:
            raise ValueError(f'encoding {encoding!r} is not drawn on (drawable: {", ".join(DRAWABLE)})')
        self.encoding = encoding
        self.scratch = np.empty_like(image)
        self._colors: dict[tuple[int, ...], tuple[float, ...]] = {}
        self.height: int | None = None
        self.image = image

    @property
    def image(self) -> np.ndarray:
        return self._image

    @image.setter
    def image(self, image: np.ndarray) -> None:
        """Point at the next frame's buffer (same shape and dtype: the scratch buffer is reused)."""
        if image.shape != self.scratch.shape or image.dtype != self.scratch.dtype:
            raise ValueError(f'canvas for {self.scratch.shape} {self.scratch.dtype}, got {image.shape} {image.dtype}')
        self._image = image
        if getattr(self, 'height', None) is None:
            self.height, self.width = int(image.shape[0]), int(image.shape[1])
            self.style = Style.for_size(self.width, self.height)

    def detach(self) -> None:
        """Let go of the frame drawn on: it is the caller's buffer, and the next frame brings its own
        (replay's lies in a bag chunk, which nothing may hold once the overlay is drawn)."""
        self._image = None  # type: ignore[assignment]

    def color(self, rgb: tuple[int, int, int]) -> tuple[float, ...]:
        """cv2 colour of an RGB tuple in this canvas's encoding (cached)."""
        found = self._colors.get(rgb)
        if found is None:
            found = self._colors[rgb] = encode_color(rgb, self.encoding)
        return found

    def regions(self, layer: Layer) -> list[tuple[tuple[int, int, int, int], list[Op]]]:
        """Merged, image-clipped integer boxes (x0, y0, x1, y1 exclusive) with the ops inside each.

        Overlapping boxes must merge (a layer blends once per pixel); nearby ones merge too when
        the union adds fewer than :data:`MERGE_PIXELS` pixels, because one more region costs more
        (a copy and an addWeighted call) than blending that many extra pixels.
        """
        w, h = self.width, self.height
        right, bottom = w - 1.0, h - 1.0
        merged: list[tuple[float, float, float, float, list[Op]]] = []
        for (x0, y0, x1, y1), ops in layer.groups:
            if x1 < 0 or y1 < 0 or x0 >= w or y0 >= h:
                continue  # entirely outside the image: nothing to draw
            x0, y0 = (x0 if x0 > 0.0 else 0.0), (y0 if y0 > 0.0 else 0.0)
            x1, y1 = (x1 if x1 < right else right), (y1 if y1 < bottom else bottom)
            i = 0
            while i < len(merged):  # absorb every region this box touches (or nearly), until stable
                a0, b0, a1, b1, other_ops = merged[i]
                u0, v0 = (x0 if x0 < a0 else a0), (y0 if y0 < b0 else b0)
                u1, v1 = (x1 if x1 > a1 else a1), (y1 if y1 > b1 else b1)
                overlap = x0 <= a1 and a0 <= x1 and y0 <= b1 and b0 <= y1
                if overlap or (u1 - u0) * (v1 - v0) - (x1 - x0) * (y1 - y0) - (a1 - a0) * (b1 - b0) < MERGE_PIXELS:
                    x0, y0, x1, y1, ops = u0, v0, u1, v1, other_ops + ops
                    del merged[i]
                    i = 0
                else:
                    i += 1
            merged.append((x0, y0, x1, y1, ops))
        out = []
        for x0, y0, x1, y1, ops in merged:
            ix0, iy0 = int(x0), int(y0)
            ix1, iy1 = min(w, int(x1) + 2), min(h, int(y1) + 2)
            if ix1 > ix0 and iy1 > iy0:
                out.append(((ix0, iy0, ix1, iy1), ops))
        return out

    def blend(self, layer: Layer) -> None:
        """Draw ``layer`` and blend it into the frame, touching only its regions."""
        alpha = layer.alpha
        if not layer.groups or alpha <= 0.0:
            return
        image, scratch = self._image, self.scratch
        for (x0, y0, x1, y1), ops in self.regions(layer):
            roi = image[y0:y1, x0:x1]
            if alpha >= 1.0:
                target = image
            else:
                target = scratch
                np.copyto(scratch[y0:y1, x0:x1], roi)
            for op in ops:
                draw_op(target, op)
            if alpha < 1.0:
                cv2.addWeighted(scratch[y0:y1, x0:x1], alpha, roi, 1.0 - alpha, 0.0, dst=roi)


def draw_op(target: np.ndarray, op: Op) -> None:
    """One OpenCV call in full-image coordinates (only pixels inside the op's box change)."""
    kind = op[0]
    if kind == 'fill':
        cv2.fillPoly(target, op[1], op[2], cv2.LINE_AA, SHIFT)
    elif kind == 'fill_each':  # overlapping convex polygons: one call each (see disc_ops)
        for polygon in op[1]:
            cv2.fillConvexPoly(target, polygon, op[2], cv2.LINE_AA, SHIFT)
    elif kind == 'lines':
        cv2.polylines(target, op[1], False, op[2], op[3], cv2.LINE_AA, SHIFT)
    elif kind == 'rect':
        (ax, ay), (bx, by) = op[1][0].tolist()
        cv2.rectangle(target, (ax, ay), (bx, by), op[2], op[3], cv2.LINE_AA, SHIFT)
    else:  # text: putText has no sub-pixel shift; its point is in whole pixels
        x, y = op[1][0, 0].tolist()
        cv2.putText(target, op[4], (x, y), cv2.FONT_HERSHEY_SIMPLEX, op[5], op[2], op[3], cv2.LINE_AA)
