"""Arrow variants: ``multi_arrows`` (one arrow per taxel) and ``avg_arrow`` (one per pad at its centre).

Both draw the position markers (at every projected taxel, also at zero reading) and the arrows
over them, in one layer blended with the overlay's opacity. Arrow tail and tip are the
projections of sigma * p_i and sigma * p_i + lambda * s_i (paper, Appendix A), so the on-screen
length carries the reading's magnitude and the perspective foreshortening at the pad's depth.
"""

from __future__ import annotations

import numpy as np

from vt_overlay.canvas import Canvas, Layer, disc_ops, disc_polygons, fixed, fixed_box
from vt_overlay.renderers.base import FrameView, RenderSettings
from vt_overlay.renderers.glyphs import arrows, markers_and_arrows

#: avg_arrow: arrows shorter than this (pixels) are not drawn (at the pad centre there may be no marker).
MIN_ARROW_PX = 0.5
#: avg_arrow: the dark rim around its arrow (RGB).
OUTLINE_RGB = (20, 20, 20)


def draw_arrows(canvas: Canvas, view: FrameView, settings: RenderSettings, markers: np.ndarray, arrow_pts: np.ndarray,
                ok: np.ndarray | None, thickness: int, outline: bool = False,
                extent: np.ndarray | None = None) -> list[Layer]:
    """Markers (P, N, sides, 2) at every taxel plus the arrows (P, K, 5, 2) where ``ok``: one group per pad.

    Both are fixed-point polygons (:mod:`~vt_overlay.renderers.glyphs`); ``ok`` None means every
    arrow is drawable. A zero-length arrow degenerates to a dot no larger than the marker under
    it, so arrows are not filtered by length (that would cost more than drawing them).
    ``outline`` draws each arrow over a dark one two pixels wider, so that an arrow lying on its
    own pad's markers (same colour) still stands out. Each pad's group box is the bounding box of
    what it draws (``extent[p]``, every vertex of that pad, when given), grown by the stroke width.
    """
    style = canvas.style
    layer = Layer(settings.alpha)
    batches = view.disc_batches(view.marker_radii(style.marker_radius))  # the radii are computed once per view
    all_ok = view.all_ok and (ok is None or bool(ok.all()))
    dark = canvas.color(OUTLINE_RGB)
    has = view.has_reading.tolist()
    margin = 0.5 * thickness + (3.0 if outline else 2.0)  # half a stroke (+ the outline), and the antialiased rim
    for p in range(view.pads):
        colour = canvas.color(view.colors[p])
        if all_ok:
            discs, pts = markers[p], (arrow_pts[p] if has[p] else None)
            ops = disc_ops(discs, colour, batches[p])
        else:
            mask = ok[p] if ok is not None else view.taxel_ok[p]
            discs = markers[p][view.taxel_ok[p]]
            pts = arrow_pts[p][mask] if has[p] and mask.any() else None
            ops = disc_ops(discs, colour, batches[p] is not None)
            extent = None
        if not len(discs) and pts is None:
            continue
        if extent is not None and pts is not None:
            box = fixed_box(extent[p], margin)
        else:
            boxes = ([fixed_box(discs, margin)] if len(discs) else []) + ([fixed_box(pts, margin)] if pts is not None else [])
            box = (min(b[0] for b in boxes), min(b[1] for b in boxes), max(b[2] for b in boxes), max(b[3] for b in boxes))
        if pts is not None:
            if outline:
                ops.append(('lines', pts, dark, thickness + 2))
            ops.append(('lines', pts, colour, thickness))
        layer.add(box, ops)
    return [layer]


def multi_arrows(canvas: Canvas, view: FrameView, settings: RenderSettings) -> list[Layer]:
    """Markers at every taxel and one arrow per taxel with a reading."""
    style = canvas.style
    glyphs = markers_and_arrows(view.tail_tip, view.marker_radii(style.marker_radius), style.head)
    ok = None if view.all_ok else view.taxel_ok & view.tip_ok
    return draw_arrows(canvas, view, settings, glyphs.discs, glyphs.arrows, ok, style.thickness, extent=glyphs.points)


def avg_arrow(canvas: Canvas, view: FrameView, settings: RenderSettings) -> list[Layer]:
    """Markers at every taxel and one thicker arrow per pad: the mean reading at the pad centre."""
    style = canvas.style
    d = view.centre_tip_uv - view.centre_uv
    ok = (view.centre_ok & view.centre_tip_ok & ((d * d).sum(axis=-1) >= MIN_ARROW_PX * MIN_ARROW_PX))[:, None]
    markers = fixed(disc_polygons(view.taxel_uv, view.marker_radii(style.marker_radius)))
    arrow = arrows(view.centre_uv[:, None], view.centre_tip_uv[:, None], style.head)
    return draw_arrows(canvas, view, settings, markers, arrow, ok, style.thickness + 1, outline=True)
