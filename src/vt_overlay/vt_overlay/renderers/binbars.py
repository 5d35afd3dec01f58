"""``binbars``: one vertical bar per pad at a fixed image location, height proportional to |mean s|.

This variant discards both where the contact is and its direction (paper, Section 3.1), so a
policy trained on it can only use contact as an event/intensity signal. The rig's ``binbars``
entry places the first pad's bar (base at image fractions x, y; width a fraction of the image
width; height at |s| = 1 a fraction of the image height); each further pad's bar sits beside
it, half a bar width apart. A thin outline shows the full-scale box even at zero reading.
"""

from __future__ import annotations

import numpy as np

from vt_overlay.canvas import Canvas, Layer
from vt_overlay.renderers.base import FrameView, RenderSettings
from vt_overlay.renderers.markers import draw_markers

#: gap between neighbouring bars, in bar widths.
GAP = 0.5


def bar_boxes(width: int, height: int, count: int, settings: RenderSettings) -> list[tuple[float, float, float, float]]:
    """Full-scale box (x0, y_top, x1, y_base) of each pad's bar, pixels."""
    cfg = settings.binbars
    w = cfg.width * width
    base = cfg.y * height
    top = base - cfg.height * height
    return [(cfg.x * width + k * (1 + GAP) * w, top, cfg.x * width + k * (1 + GAP) * w + w, base) for k in range(count)]


def binbars(canvas: Canvas, view: FrameView, settings: RenderSettings) -> list[Layer]:
    if view.readings is None:
        return draw_markers(canvas, view, settings.alpha)  # stale: the common fallback
    layer = Layer(settings.alpha)
    boxes = bar_boxes(canvas.width, canvas.height, view.pads, settings)
    levels = np.minimum(1.0, np.linalg.norm(view.readings.mean(axis=1), axis=-1))
    for p, (x0, top, x1, base) in enumerate(boxes):
        colour = canvas.color(view.colors[p])
        layer.rectangle(x0, top, x1, base, colour, 1)
        if view.has_reading[p] and levels[p] > 0.0:
            layer.rectangle(x0, base - float(levels[p]) * (base - top), x1, base, colour, -1)
    return [layer]
