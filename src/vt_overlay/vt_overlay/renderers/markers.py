"""Marker variants: ``position_only``, ``binary_1x`` (per-pad contact) and ``binary_9x`` (per-taxel contact).

Position markers are small discs at every projected taxel, drawn whatever the reading (also the
fallback of every variant when the taxels are stale); on a pad seen small or at a grazing angle
they shrink (down to 1 px) so that neighbouring markers stay apart. The binary variants add larger discs where
|s| (per taxel, or the pad mean) exceeds the threshold: contact as an on/off event, without
direction or magnitude. Markers and contact discs share one layer (the overlay's opacity).
"""

from __future__ import annotations

import numpy as np

from vt_overlay.canvas import Canvas, Layer, disc_ops, disc_polygons, fixed
from vt_overlay.renderers.base import FrameView, RenderSettings

#: contact markers are this many times the position marker's radius.
CONTACT_SCALE_9X = 2.0
CONTACT_SCALE_1X = 3.0


def draw_markers(canvas: Canvas, view: FrameView, alpha: float, contact_uv: np.ndarray | None = None,
                 contact_on: np.ndarray | None = None, contact_radius: float = 0.0) -> list[Layer]:
    """Position markers at every projected taxel, plus contact discs (P, K) where ``contact_on``."""
    radius = canvas.style.marker_radius
    radii = view.marker_radii(radius)
    markers = fixed(disc_polygons(view.taxel_uv, radii))
    contacts = None
    if contact_uv is not None and contact_on is not None and contact_on.any():
        contacts = fixed(disc_polygons(contact_uv, contact_radius))
    layer = Layer(alpha)
    batches = view.disc_batches(radii)
    crowded_contacts = view.crowded(contact_radius) if contacts is not None else view.crowded(radius)
    for p, box in enumerate(view.pad_boxes(max(radius, contact_radius) + 2.0)):
        if box is None:
            continue
        colour = canvas.color(view.colors[p])
        if view.all_ok:
            ops = disc_ops(markers[p], colour, batches[p])
        else:
            ops = disc_ops(markers[p][view.taxel_ok[p]], colour, batches[p] is not None)
        if contacts is not None and contact_on is not None and contact_on[p].any():
            ops += disc_ops(contacts[p][contact_on[p]], colour, bool(crowded_contacts[p]))
        layer.add(box, ops)
    return [layer]


def position_only(canvas: Canvas, view: FrameView, settings: RenderSettings) -> list[Layer]:
    return draw_markers(canvas, view, settings.alpha)


def binary_9x(canvas: Canvas, view: FrameView, settings: RenderSettings) -> list[Layer]:
    """Markers everywhere, plus a contact disc on each taxel whose |s_i| exceeds the threshold."""
    if view.readings is None:
        return draw_markers(canvas, view, settings.alpha)
    on = view.taxel_ok & (np.linalg.norm(view.readings, axis=-1) > settings.threshold) & view.has_reading[:, None]
    return draw_markers(canvas, view, settings.alpha, view.taxel_uv, on, canvas.style.marker_radius * CONTACT_SCALE_9X)


def binary_1x(canvas: Canvas, view: FrameView, settings: RenderSettings) -> list[Layer]:
    """Markers everywhere, plus one contact disc at the pad centre when |mean s| exceeds the threshold."""
    if view.readings is None:
        return draw_markers(canvas, view, settings.alpha)
    on = view.centre_ok & (np.linalg.norm(view.readings.mean(axis=1), axis=-1) > settings.threshold) & view.has_reading
    return draw_markers(canvas, view, settings.alpha, view.centre_uv[:, None], on[:, None],
                        canvas.style.marker_radius * CONTACT_SCALE_1X)
