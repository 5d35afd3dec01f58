"""What every renderer receives: per-pad projected geometry and readings, already in pixels.

The engine does the geometry once per frame (FK, sensor-to-camera chain, projection through the
camera model); renderers only turn these pixel positions into :class:`~vt_overlay.canvas.Layer`
primitives, so every variant draws exactly the same registered positions.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from vt_overlay.canvas import Box, box_of
from vt_overlay.kernels import min_pair_distance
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
#: discs whose centres are 2 r + this apart (pixels) do not overlap even after the 1/16 px rounding.
DISC_CLEARANCE = 0.25


@dataclasses.dataclass(eq=False, slots=True)
class FrameView:
    """Every pad of one image, as arrays over pads (P) and taxels (N).

    Every ``*_uv`` is float pixels (views of :attr:`uv`); the matching ``*_ok`` says whether that
    point is in front of the camera and inside the calibrated view (points outside the image are
    still "ok": what is drawn is clipped to the image).
    """

    names: tuple[str, ...]
    #: RGB 0..255 per pad
    colors: tuple[tuple[int, int, int], ...]
    #: (P, 2N + 2, 2) / (P, 2N + 2) every projected point of each pad: each taxel's tail (sigma p_i)
    #: and tip (sigma p_i + lambda s_i), interleaved, then the pad centre (mean of sigma p_i) and the
    #: centre tip (+ lambda mean s).
    uv: np.ndarray
    ok: np.ndarray
    #: (P, N, 3) readings in the pad frames (chip axes mapped), or None when stale: markers only.
    readings: np.ndarray | None
    #: (P,) False for a pad missing from the taxel frame (its readings are zeros: markers only).
    has_reading: np.ndarray
    #: every point of every pad is valid (the common case: renderers skip masking).
    all_ok: bool = True
    #: rows of :attr:`uv` (taxel tails) of the neighbouring taxels whose markers can come closest on
    #: screen, as two (K,) int64 arrays, for the overlap test of markers.
    pairs: tuple[np.ndarray, np.ndarray] | None = None
    #: grid layouts: taxel -> batch (r % 2, c % 2), and the pairs that share a batch.
    batches: tuple[list[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None
    taxel_uv: np.ndarray = dataclasses.field(init=False)  # (P, N, 2)
    tip_uv: np.ndarray = dataclasses.field(init=False)  # (P, N, 2)
    #: (P, N, 4): each taxel's tail and tip, [u_tail, v_tail, u_tip, v_tip] (a view of uv)
    tail_tip: np.ndarray = dataclasses.field(init=False)
    centre_uv: np.ndarray = dataclasses.field(init=False)  # (P, 2)
    centre_tip_uv: np.ndarray = dataclasses.field(init=False)  # (P, 2)
    _n: int = dataclasses.field(init=False)
    _spacing: np.ndarray | None = dataclasses.field(init=False, default=None)
    _spacing_list: list[float] = dataclasses.field(init=False, default_factory=list)
    _radii: tuple[float, np.ndarray | float] | None = dataclasses.field(init=False, default=None)

    def __post_init__(self) -> None:
        n = self._n = (self.uv.shape[1] - 2) // 2
        uv = self.uv
        self.taxel_uv, self.tip_uv = uv[:, 0 : 2 * n : 2], uv[:, 1 : 2 * n : 2]
        self.centre_uv, self.centre_tip_uv = uv[:, 2 * n], uv[:, -1]
        self.tail_tip = uv[:, : 2 * n].reshape(uv.shape[0], n, 4)

    @property
    def pads(self) -> int:
        return len(self.names)

    @property
    def taxel_ok(self) -> np.ndarray:
        """(P, N)"""
        return self.ok[:, 0 : 2 * self._n : 2]

    @property
    def tip_ok(self) -> np.ndarray:
        """(P, N)"""
        return self.ok[:, 1 : 2 * self._n : 2]

    @property
    def centre_ok(self) -> np.ndarray:
        """(P,)"""
        return self.ok[:, 2 * self._n]

    @property
    def centre_tip_ok(self) -> np.ndarray:
        """(P,)"""
        return self.ok[:, -1]

    def spacing(self) -> np.ndarray:
        """(P,) smallest on-screen distance between neighbouring taxels of each pad, pixels (computed once)."""
        if self._spacing is None:
            if self.pairs is None or len(self.pairs[0]) == 0:
                self._spacing = np.full(len(self.names), np.inf)
            else:
                self._spacing = min_pair_distance(self.uv, *self.pairs)
            self._spacing_list = self._spacing.tolist()
        return self._spacing

    def marker_radii(self, radius: float) -> np.ndarray | float:
        """Position-marker radius: ``radius`` for every pad, or per pad (P,) shrunk to keep neighbours 1 px apart.

        Returns ``radius`` itself when no pad is crowded (callers then take the one-radius path).
        Below :data:`MIN_MARKER_PX` the taxels cannot be told apart anyway: the radius stays
        there and :meth:`disc_batches` fills the pad's markers as one blob (their convex hull).
        """
        if self._radii is not None and self._radii[0] == radius:
            return self._radii[1]
        self.spacing()
        radii = [min(radius, max(MIN_MARKER_PX, 0.5 * (s - 1.0))) for s in self._spacing_list]
        out: np.ndarray | float = radius if min(radii) == radius else np.array(radii)
        self._radii = (radius, out)
        return out

    def disc_batches(self, radii: np.ndarray | float) -> list[list[np.ndarray] | bool | str | None]:
        """Per pad, how to fill its taxel discs without the even-odd rule cancelling overlaps.

        ``None``: all in one call (no two overlap); ``'hull'``: neighbours overlap (a pad a few
        pixels wide), so the union is filled as one convex polygon; a list
        of taxel index arrays: one call per batch (on a crowded grid, taxels two rows or columns
        apart may still be apart); ``True``: disc by disc.
        """
        self.spacing()
        spacing = self._spacing_list
        per_pad = [float(radii)] * len(spacing) if np.ndim(radii) == 0 else np.asarray(radii, dtype=float).tolist()
        out: list[list[np.ndarray] | bool | str | None] = []
        for p, (gap, radius) in enumerate(zip(spacing, per_pad, strict=True)):
            # discs that do not overlap fill correctly in one call (the polygons lie inside their circles)
            if gap >= 2.0 * radius + DISC_CLEARANCE:
                out.append(None)
            elif gap <= 2.0 * radius:
                out.append('hull')
            elif self.batches is not None and len(self.batches[1][0]) and self._batch_gap(p) >= 2.0 * radius + DISC_CLEARANCE:
                out.append(self.batches[0])
            else:
                out.append(True)
        return out

    def _batch_gap(self, pad: int) -> float:
        """Smallest distance between two taxels of one batch of :attr:`batches` (pixels)."""
        assert self.batches is not None
        a, b = self.batches[1]
        d = self.taxel_uv[pad, a] - self.taxel_uv[pad, b]
        return float(np.sqrt((d * d).sum(axis=-1).min()))

    def crowded(self, radius: np.ndarray | float) -> np.ndarray:
        """(P,) True where two neighbouring taxel discs of ``radius`` px would overlap (see :meth:`disc_batches`)."""
        return self.spacing() < 2.0 * np.asarray(radius, dtype=float) + DISC_CLEARANCE

    def pad_boxes(self, margin: float) -> list[Box | None]:
        """Per pad, the box (pixels) around all its projected points grown by ``margin``; None if none is valid."""
        lo, hi = np.minimum.reduce(self.uv, axis=1).tolist(), np.maximum.reduce(self.uv, axis=1).tolist()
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
