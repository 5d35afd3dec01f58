"""Marker discs and arrows as fixed-point polygons, every taxel of every pad in one matrix product.

Per frame the arrow renderers need, for each pad, N marker polygons (a disc around each
projected taxel) and N arrow polylines (tail -> tip -> left wing -> right wing -> tip). Every
one of those points is a linear function of the taxel's tail, its tip, the arrow head's back
vector and the disc radius, so one ``(P, N, 7) @ (7, K)`` product gives all of them at once in
1/16 px (OpenCV's ``shift=4``); the per-pad slices handed to ``cv2.fillPoly`` and
``cv2.polylines`` are views of that one array. This replaced about fifty small numpy calls per
frame: at these sizes each call costs about a microsecond, more than its arithmetic.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np

from vt_overlay.canvas import ONE, ring_sides, unit_ring

#: the head's wings are the tip minus the back vector rotated by -+26.6 degrees (times 1 -+ 0.5i)
_WING = 0.5
#: a head is at most this fraction of its arrow.
HEAD_FRACTION = 0.4


@functools.lru_cache(maxsize=16)
def _matrix(sides: int) -> np.ndarray:
    """(7, 2 sides + 10): [tail, tip, back, radius] (pixels) -> ``sides`` disc points, 5 arrow points; 1/16 px."""
    a = 2 * sides
    m = np.zeros((7, a + 10))
    m[0, 0:a:2] = m[1, 1:a:2] = ONE  # disc points: the tail ...
    m[6, :a] = unit_ring(sides).reshape(-1) * ONE if sides else 0.0  # ... plus radius times the unit ring
    m[0, a], m[1, a + 1] = ONE, ONE  # arrow point 0: the tail
    for point in (1, 4):  # the tip, twice (the polyline returns to it after the wings)
        m[2, a + 2 * point], m[3, a + 2 * point + 1] = ONE, ONE
    for point, sign in ((2, 1.0), (3, -1.0)):  # the wings: tip - back * (1 -+ 0.5i)
        x, y = a + 2 * point, a + 2 * point + 1
        m[2, x], m[3, y] = ONE, ONE
        m[4, x], m[5, x] = -ONE, -sign * _WING * ONE
        m[4, y], m[5, y] = sign * _WING * ONE, -ONE
    m.setflags(write=False)
    return m


def _inputs(tail_tip: np.ndarray, head: float) -> np.ndarray:
    """(..., 7) rows [tail, tip, back, radius] from (..., 4) rows [tail, tip]: the back vector runs
    from the back of the head to the tip, along the arrow, ``head`` px long (at most 40 % of the
    arrow); the radius is left to fill."""
    x = np.empty((*tail_tip.shape[:-1], 7))
    x[..., 0:4] = tail_tip
    d = tail_tip[..., 2:] - tail_tip[..., :2]
    scale = head / np.maximum(np.hypot(d[..., 0], d[..., 1]), head / HEAD_FRACTION)  # min(0.4, head / |d|)
    np.multiply(d, scale[..., None], out=x[..., 4:6])
    return x


class Glyphs(NamedTuple):
    """Fixed-point (int32, 1/16 px) polygons of every pad: views of ``points``."""

    #: (P, N, sides, 2) a disc around each taxel
    discs: np.ndarray
    #: (P, N, 5, 2) an arrow from each taxel
    arrows: np.ndarray
    #: (P, N, 2 sides + 10) all of them: one pad's ``points[p]`` is every vertex drawn for it (its box)
    points: np.ndarray


def markers_and_arrows(tail_tip: np.ndarray, radii: np.ndarray | float, head: float) -> Glyphs:
    """Disc polygons around each tail and arrows tail -> tip: int32 1/16 px, from one product.

    :param tail_tip: (P, N, 4) pixels, [u, v] of each projected taxel then of its arrow's tip
        (:attr:`~vt_overlay.renderers.base.FrameView.tail_tip`).
    :param radii: disc radius in pixels: one, or one per pad (P,).
    :param head: arrow head length, pixels.
    """
    x = _inputs(tail_tip, head)
    if isinstance(radii, np.ndarray):
        x[..., 6] = radii[:, None]
        sides = ring_sides(max(radii.tolist()))
    else:
        x[..., 6] = radii
        sides = ring_sides(radii)
    fixed = np.matmul(x, _matrix(sides)).astype(np.int32)
    p, n = fixed.shape[:2]
    return Glyphs(fixed[..., : 2 * sides].reshape(p, n, sides, 2), fixed[..., 2 * sides :].reshape(p, n, 5, 2), fixed)


def arrows(tails: np.ndarray, tips: np.ndarray, head: float) -> np.ndarray:
    """Arrows ``tails -> tips`` (any leading shape, (..., 2) pixels): int32 (..., 5, 2) in 1/16 px."""
    x = _inputs(np.concatenate([tails, tips], axis=-1), head)
    x[..., 6] = 0.0
    fixed = np.matmul(x, _matrix(0)).astype(np.int32)
    return fixed.reshape(*fixed.shape[:-1], 5, 2)
