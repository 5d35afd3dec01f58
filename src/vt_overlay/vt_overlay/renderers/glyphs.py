"""Marker discs and arrows as fixed-point polygons, every taxel of every pad in one compiled call.

Per frame the arrow renderers need, for each pad, N marker polygons (a disc around each
projected taxel) and N arrow polylines (tail -> tip -> left wing -> right wing -> tip), in
1/16 px (OpenCV's ``shift=4``). :func:`vt_overlay.kernels.glyph_vertices` writes all of them
into one int32 array; the per-pad slices handed to ``cv2.fillPoly`` and ``cv2.polylines`` are
views of it. (In numpy this took about fifty small calls per frame, each costing more than its
arithmetic.)
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from vt_overlay.canvas import ring_sides, unit_ring
from vt_overlay.kernels import HEAD_FRACTION, glyph_vertices

__all__ = ['HEAD_FRACTION', 'Glyphs', 'arrows', 'markers_and_arrows']

_NO_RING = np.zeros((0, 2))


class Glyphs(NamedTuple):
    """Fixed-point (int32, 1/16 px) polygons of every pad: views of ``points``."""

    #: (P, N, sides, 2) a disc around each taxel
    discs: np.ndarray
    #: (P, N, 5, 2) an arrow from each taxel
    arrows: np.ndarray
    #: (P, N, 2 sides + 10) all of them: one pad's ``points[p]`` is every vertex drawn for it (its box)
    points: np.ndarray


def markers_and_arrows(tail_tip: np.ndarray, radii: np.ndarray | float, head: float) -> Glyphs:
    """Disc polygons around each tail and arrows tail -> tip: int32 1/16 px.

    :param tail_tip: (P, N, 4) pixels, [u, v] of each projected taxel then of its arrow's tip
        (:attr:`~vt_overlay.renderers.base.FrameView.tail_tip`).
    :param radii: disc radius in pixels: one, or one per pad (P,).
    :param head: arrow head length, pixels.
    """
    p, n = tail_tip.shape[:2]
    if isinstance(radii, np.ndarray):
        per_pad, sides = np.ascontiguousarray(radii, dtype=float), ring_sides(max(radii.tolist()))
    else:
        per_pad, sides = np.full(p, float(radii)), ring_sides(radii)
    fixed = glyph_vertices(tail_tip, per_pad, float(head), unit_ring(sides))
    return Glyphs(fixed[..., : 2 * sides].reshape(p, n, sides, 2), fixed[..., 2 * sides :].reshape(p, n, 5, 2), fixed)


def arrows(tails: np.ndarray, tips: np.ndarray, head: float) -> np.ndarray:
    """Arrows ``tails -> tips`` (any leading shape, (..., 2) pixels): int32 (..., 5, 2) in 1/16 px."""
    tail_tip = np.concatenate([tails, tips], axis=-1)
    lead = tail_tip.shape[:-1]
    fixed = glyph_vertices(tail_tip.reshape(1, -1, 4).astype(float), np.zeros(1), float(head), _NO_RING)
    return fixed.reshape(*lead, 5, 2)
