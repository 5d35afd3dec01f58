"""Tac-View (the paper's ablation): a separate image of both taxel grids, not an overlay.

One square panel per pad, side by side: each taxel sits at its pad-frame (x, y) position (x to
the right, y down), with an arrow along its in-plane reading (s_x, s_y) coloured by the
normalized z reading from green (|s_z| = 0) to red (|s_z| >= 1), as in Appendix A. The pad's
name is written in its colour. Stale or missing taxels give grey markers only.
"""

from __future__ import annotations

import numpy as np

from vt_overlay.canvas import Canvas, Layer, box_of
from vt_overlay.renderers.glyphs import arrows

GREY = (110, 110, 110)


def z_color(z: float) -> tuple[int, int, int]:
    """RGB from green (0) to red (1) for a normalized z reading (magnitude, clipped to [0, 1])."""
    t = min(1.0, max(0.0, abs(float(z))))
    return (round(255 * t), round(255 * (1 - t)), 0)


class TacView:
    """Renders the Tac-View image (rgb8) for a fixed pad layout.

    :param positions: (N, 3) taxel positions in the pad frame, metres.
    :param pad_names: the pads, left to right.
    :param pad_colors: RGB per pad, for the titles.
    :param panel: side of each pad's square panel, pixels.
    """

    def __init__(self, positions: np.ndarray, pad_names: list[str], pad_colors: list[tuple[int, int, int]],
                 panel: int = 240) -> None:
        self.panel = panel
        self.pad_names, self.pad_colors = pad_names, pad_colors
        xy = np.asarray(positions, dtype=float)[:, :2]
        span = float(np.ptp(xy, axis=0).max()) if len(xy) > 1 else 0.01
        span = span if span > 0 else 0.01
        # cell size: the smallest nonzero taxel spacing (one taxel: a quarter panel)
        diffs = np.sqrt(((xy[:, None, :] - xy[None, :, :]) ** 2).sum(axis=2))
        nonzero = diffs[diffs > 1e-9]
        pitch = float(nonzero.min()) if nonzero.size else span
        scale = 0.7 * panel / (span + pitch)
        self.cell = pitch * scale
        self.centres = (xy - xy.mean(axis=0)) * scale + panel / 2.0 + np.array([0.0, 0.06 * panel])
        self.image = np.zeros((panel, panel * len(pad_names), 3), np.uint8)
        self._canvas = Canvas(self.image, 'rgb8')

    def render(self, readings: np.ndarray | None) -> np.ndarray:
        """The Tac-View image for (P, N, 3) normalized readings (pad order of ``pad_names``), or None."""
        self.image[:] = 0
        canvas = self._canvas
        radius = max(2.0, 0.12 * self.cell)
        layer = Layer(1.0)
        for p, name in enumerate(self.pad_names):
            offset = np.array([p * self.panel, 0.0])
            centres = self.centres + offset
            layer.text(offset[0] + 8, 0.1 * self.panel, name, canvas.color(self.pad_colors[p]), 0.5 * self.panel / 240)
            if readings is None:
                layer.discs(centres, radius, canvas.color(GREY))
                continue
            pad = readings[p]
            for i, centre in enumerate(centres):
                colour = canvas.color(z_color(pad[i, 2]))
                layer.discs(centre[None], radius, colour)
                tip = centre + np.clip(pad[i, :2], -1.0, 1.0) * 0.5 * self.cell
                if np.hypot(*(tip - centre)) >= 0.5:
                    layer.add(box_of(np.stack([centre, tip]), 0.15 * self.cell + 4.0),
                              [('lines', arrows(centre[None], tip[None], 0.15 * self.cell), colour, 2)])
        canvas.blend(layer)
        return self.image
