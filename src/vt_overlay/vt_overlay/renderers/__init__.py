"""One renderer per overlay variant, looked up by name (the rig file's and the node's ``variant``).

A renderer is ``(canvas, view, settings) -> layers``: it only turns projected pad geometry into
primitives; :meth:`vt_overlay.canvas.Canvas.blend` draws and blends each layer in its regions.
"""

from __future__ import annotations

from collections.abc import Callable

from vt_overlay.canvas import Canvas, Layer
from vt_overlay.renderers.arrows import avg_arrow, multi_arrows
from vt_overlay.renderers.base import FrameView, RenderSettings
from vt_overlay.renderers.binbars import binbars
from vt_overlay.renderers.markers import binary_1x, binary_9x, draw_markers, position_only

Renderer = Callable[[Canvas, FrameView, RenderSettings], list[Layer]]


def _none(canvas: Canvas, view: FrameView, settings: RenderSettings) -> list[Layer]:
    return []


RENDERERS: dict[str, Renderer] = {
    'multi_arrows': multi_arrows,
    'avg_arrow': avg_arrow,
    'binbars': binbars,
    'position_only': position_only,
    'binary_1x': binary_1x,
    'binary_9x': binary_9x,
    'none': _none,
}


def render(variant: str, canvas: Canvas, view: FrameView, settings: RenderSettings) -> None:
    """Draw ``variant`` onto ``canvas`` in place; stale pads (``readings is None``) get markers only."""
    if variant == 'none':
        return
    layers = RENDERERS[variant](canvas, view, settings)
    for layer in layers:
        canvas.blend(layer)


__all__ = ['RENDERERS', 'FrameView', 'RenderSettings', 'draw_markers', 'render']
