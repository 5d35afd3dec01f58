"""Arrow variants: ``multi_arrows`` (one arrow per taxel) and ``avg_arrow`` (one per pad at its centre).

Both draw the position markers (at every projected taxel, also at zero reading) and the arrows
over them, in one layer blended with the overlay's opacity. Arrow tail and tip are the
projections of sigma * p_i and sigma * p_i + lambda * s_i (paper, Appendix A), so the on-screen
length carries the reading's magnitude and the perspective foreshortening at the pad's depth.
"""

from __future__ import annotations

import numpy as np

from vt_overlay.canvas import Canvas, Layer, disc_ops, disc_polygons, fixed
from vt_overlay.renderers.base import FrameView, RenderSettings

#: avg_arrow: arrows shorter than this (pixels) are not drawn (at the pad centre there may be no marker).
MIN_ARROW_PX = 0.5


def arrow_polylines(tails: np.ndarray, tips: np.ndarray, head: float) -> np.ndarray:
    """(..., 5, 2) polylines tail -> tip -> left wing -> right wing -> tip: shaft plus a triangular head.

    Computed on complex numbers (x + iy): the wings are the tip minus the head vector rotated by
    +-26.6 degrees, i.e. multiplied by 1 -+ 0.5i, which is a third of the numpy calls of the
    component-wise form.

    :param tails: (..., 2) pixels.
    :param tips: (..., 2) pixels.
    :param head: head length in pixels (shortened to 40 % of a short arrow).
    """
    shape = tails.shape[:-1]
    tail_c = np.ascontiguousarray(tails).view(np.complex128).reshape(shape)
    tip_c = np.ascontiguousarray(tips).view(np.complex128).reshape(shape)
    d = tip_c - tail_c
    back = d * np.minimum(0.4, head / np.maximum(np.abs(d), 1e-9))  # tip -> back of the head, length h
    out = np.empty((*shape, 5), np.complex128)
    out[..., 0] = tail_c
    out[..., 1] = tip_c
    out[..., 2] = tip_c - back * _LEFT
    out[..., 3] = tip_c - back * _RIGHT
    out[..., 4] = tip_c
    return out.view(np.float64).reshape(*shape, 5, 2)


_LEFT, _RIGHT = 1 - 0.5j, 1 + 0.5j


def draw_arrows(canvas: Canvas, view: FrameView, settings: RenderSettings, tails: np.ndarray, tips: np.ndarray,
                ok: np.ndarray, thickness: int) -> list[Layer]:
    """Markers at every taxel plus the arrows (P, K) tails -> tips where ``ok``: one group per pad.

    A zero-length arrow degenerates to a dot no larger than the marker under it, so arrows are
    not filtered by length (that would cost more than drawing them).
    """
    style = canvas.style
    radius = style.marker_radius
    radii = view.marker_radii(radius)
    markers = fixed(disc_polygons(view.taxel_uv, radii))
    arrows = fixed(arrow_polylines(tails, tips, style.head))
    layer = Layer(settings.alpha)
    all_ok = view.all_ok and ok.all()
    batches = view.disc_batches(radii)
    for p, box in enumerate(view.pad_boxes(max(radius, 0.5 * style.head) + thickness + 2.0)):
        if box is None:
            continue
        colour = canvas.color(view.colors[p])
        if all_ok:
            ops = disc_ops(markers[p], colour, batches[p])
            if view.has_reading[p]:
                ops.append(('lines', arrows[p], colour, thickness))
        else:
            seen, mask = view.taxel_ok[p], ok[p]
            ops = disc_ops(markers[p][seen], colour, batches[p] is not None)
            if view.has_reading[p] and mask.any():
                ops.append(('lines', arrows[p][mask], colour, thickness))
        layer.add(box, ops)
    return [layer]


def multi_arrows(canvas: Canvas, view: FrameView, settings: RenderSettings) -> list[Layer]:
    """Markers at every taxel and one arrow per taxel with a reading."""
    return draw_arrows(canvas, view, settings, view.taxel_uv, view.tip_uv, view.taxel_ok & view.tip_ok,
                       canvas.style.thickness)


def avg_arrow(canvas: Canvas, view: FrameView, settings: RenderSettings) -> list[Layer]:
    """Markers at every taxel and one thicker arrow per pad: the mean reading at the pad centre."""
    d = view.centre_tip_uv - view.centre_uv
    ok = (view.centre_ok & view.centre_tip_ok & ((d * d).sum(axis=-1) >= MIN_ARROW_PX * MIN_ARROW_PX))[:, None]
    return draw_arrows(canvas, view, settings, view.centre_uv[:, None], view.centre_tip_uv[:, None], ok,
                       canvas.style.thickness + 1)
