"""What every renderer receives: per-pad projected geometry and readings, already in pixels.

The engine does the geometry once per frame (FK, sensor-to-camera chain, projection through the
camera model); renderers only turn these pixel positions into :class:`~vt_overlay.canvas.Layer`
primitives, so every variant draws exactly the same registered positions.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from vt_overlay.canvas import Box, box_of
from vt_overlay.rig import BinbarsConfig


@dataclasses.dataclass(frozen=True)
class RenderSettings:
    """The knobs a variant may use (the rest of the overlay settings act on geometry)."""

    alpha: float = 0.8
    #: contact threshold on |s| (normalized units) for the binary variants.
    threshold: float = 0.05
    binbars: BinbarsConfig = dataclasses.field(default_factory=BinbarsConfig)


#: smallest position-marker radius, pixels (see :meth:`FrameView.marker_radii`).
MIN_MARKER_PX = 0.75


@dataclasses.dataclass(eq=False, slots=True)
class FrameView:
    """Every pad of one image, as arrays over pads (P) and taxels (N).

    Every ``*_uv`` is float pixels; the matching ``*_ok`` says whether that point is in front of
    the camera and inside the calibrated view (points outside the image are still "ok": what is
    drawn is clipped to the image).
    """

    names: tuple[str, ...]
    #: RGB 0..255 per pad
    colors: tuple[tuple[int, int, int], ...]
    taxel_uv: np.ndarray  # (P, N, 2): projected sigma * p_i
    taxel_ok: np.ndarray  # (P, N)
    tip_uv: np.ndarray  # (P, N, 2): projected sigma * p_i + lambda * s_i
    tip_ok: np.ndarray  # (P, N)
    centre_uv: np.ndarray  # (P, 2): projected pad centre (mean of sigma * p_i)
    centre_ok: np.ndarray  # (P,)
    centre_tip_uv: np.ndarray  # (P, 2): projected centre + lambda * mean(s)
    centre_tip_ok: np.ndarray  # (P,)
    #: (P, N, 3) readings in the pad frames (chip axes mapped), or None when stale: markers only.
    readings: np.ndarray | None
    #: (P,) False for a pad missing from the taxel frame (its readings are zeros: markers only).
    has_reading: np.ndarray
    #: (P, M, 2) / (P, M) every projected point of each pad (taxels, tips, centre, centre tip), for boxes.
    uv: np.ndarray
    ok: np.ndarray
    #: every point of every pad is valid (the common case: renderers skip masking).
    all_ok: bool = True
    #: taxel index pairs (a, b) that are neighbours on the pad, for the overlap test of markers.
    pairs: tuple[np.ndarray, np.ndarray] | None = None
    #: grid layouts: taxel -> batch (r % 2, c % 2), and the pairs that share a batch.
    batches: tuple[list[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None
    _spacing: np.ndarray | None = None

    @property
    def pads(self) -> int:
        return len(self.names)

    def spacing(self) -> np.ndarray:
        """(P,) smallest on-screen distance between neighbouring taxels of each pad, pixels (computed once)."""
        if self._spacing is None:
            if self.pairs is None or len(self.pairs[0]) == 0:
                self._spacing = np.full(len(self.names), np.inf)
            else:
                d = self.taxel_uv[:, self.pairs[0]] - self.taxel_uv[:, self.pairs[1]]
                self._spacing = np.sqrt((d * d).sum(axis=-1).min(axis=1))
        return self._spacing

    def marker_radii(self, radius: float) -> np.ndarray:
        """(P,) position-marker radius per pad: ``radius``, shrunk so that neighbours keep a 1 px gap.

        Below :data:`MIN_MARKER_PX` the taxels cannot be told apart anyway: the radius stays
        there and :meth:`disc_batches` fills the pad's markers as one blob (their convex hull).
        """
        return np.clip(0.5 * (self.spacing() - 1.0), MIN_MARKER_PX, radius)

    def disc_batches(self, radii: np.ndarray | float) -> list[list[np.ndarray] | bool | str | None]:
        """Per pad, how to fill its taxel discs without the even-odd rule cancelling overlaps.

        ``None``: all in one call (no two overlap); ``'hull'``: neighbours overlap (a pad a few
        pixels wide), so the union is filled as one convex polygon; a list
        of taxel index arrays: one call per batch (on a crowded grid, taxels two rows or columns
        apart may still be apart); ``True``: disc by disc.
        """
        radii = radii if isinstance(radii, np.ndarray) else np.full(len(self.names), float(radii))
        spacing = self.spacing()
        if (spacing >= 2.0 * radii + 1.0).all():
            return [None] * len(self.names)  # the common case: markers apart, one call per pad
        limit = (2.0 * radii + 1.0) ** 2
        out: list[list[np.ndarray] | bool | str | None] = []
        for p in range(len(self.names)):
            if spacing[p] ** 2 >= limit[p]:
                out.append(None)
                continue
            if spacing[p] <= 2.0 * radii[p]:
                out.append('hull')
                continue
            if self.batches is not None and len(self.batches[1][0]):
                a, b = self.batches[1]
                d = self.taxel_uv[p, a] - self.taxel_uv[p, b]
                if (d * d).sum(axis=-1).min() >= limit[p]:
                    out.append(self.batches[0])
                    continue
            out.append(True)
        return out

    def crowded(self, radius: np.ndarray | float) -> np.ndarray:
        """(P,) True where two neighbouring taxel discs of ``radius`` px would overlap (see :meth:`disc_batches`)."""
        return self.spacing() ** 2 < (2.0 * np.asarray(radius, dtype=float) + 1.0) ** 2

    def pad_boxes(self, margin: float) -> list[Box | None]:
        """Per pad, the box (pixels) around all its projected points grown by ``margin``; None if none is valid."""
        lo, hi = self.uv.min(axis=1).tolist(), self.uv.max(axis=1).tolist()
        out: list[Box | None] = []
        for p in range(len(self.names)):
            ok = self.ok[p]
            if self.all_ok or ok.all():
                out.append((lo[p][0] - margin, lo[p][1] - margin, hi[p][0] + margin, hi[p][1] + margin))
            elif ok.any():
                out.append(box_of(self.uv[p][ok], margin))
            else:
                out.append(None)
        return out

    def readings_of(self, pad: int) -> np.ndarray | None:
        """(N, 3) readings of one pad, or None when it has none."""
        if self.readings is None or not self.has_reading[pad]:
            return None
        return self.readings[pad]
