"""A small shaded renderer for triangle meshes: orthographic view, painter's algorithm, numpy + OpenCV.

No OpenGL on a headless build machine, and matplotlib's 3-D is slow and cannot shade; a preview of
a few closed meshes needs little more than: cull back faces, cut long triangles so depth sorting
by centroid holds, sort far to near, fill each triangle with Lambert shading, supersample.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import cv2
import numpy as np

#: (vertices (V, 3) mm, faces (F, 3) counter-clockwise outward, colour BGR 0..255: one, or (F, 3) per face)
MeshItem = tuple[np.ndarray, np.ndarray, 'tuple[int, int, int] | np.ndarray']

_SHIFT = 4  # sub-pixel bits for cv2 polygon filling


@dataclasses.dataclass(frozen=True)
class View:
    """Camera direction: azimuth about +z from +x, elevation above the x-y plane (degrees)."""

    azimuth_deg: float = -60.0
    elevation_deg: float = 32.0

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(right, up, towards_camera) unit vectors of the screen in world coordinates."""
        az, el = math.radians(self.azimuth_deg), math.radians(self.elevation_deg)
        toward = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
        right = np.cross(-toward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        return right, np.cross(right, -toward), toward


def bisect_long_triangles(vertices: np.ndarray, faces: np.ndarray, max_edge: float, rounds: int = 14,
                          colours: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Split triangles across their longest edge until no edge exceeds ``max_edge`` (mm).

    Longest-edge bisection splits only what is long (a 4-way split would also cut a sliver
    across its width, multiplying the count by four each round). Orientation is kept; T-junctions are harmless for painting. Per-face
    ``colours`` (F, 3) follow their faces.
    """
    v = np.asarray(vertices, dtype=float)
    f = np.asarray(faces, dtype=np.int64)
    for _ in range(rounds):
        tri = v[f]
        lengths = np.linalg.norm(tri[:, [1, 2, 0]] - tri, axis=2)  # edges 01, 12, 20
        big = lengths.max(axis=1) > max_edge
        if not big.any():
            break
        fb, k = f[big], lengths[big].argmax(axis=1)
        rolled = np.take_along_axis(fb, (np.arange(3)[None, :] + k[:, None]) % 3, axis=1)
        mids = (v[rolled[:, 0]] + v[rolled[:, 1]]) / 2
        m = np.arange(len(v), len(v) + len(mids))
        v = np.concatenate([v, mids])
        new = np.concatenate([np.column_stack([rolled[:, 0], m, rolled[:, 2]]),
                              np.column_stack([m, rolled[:, 1], rolled[:, 2]])])
        f = np.concatenate([f[~big], new])
        if colours is not None:
            colours = np.concatenate([colours[~big], colours[big], colours[big]])
    return v, f, colours


def projected_bounds(items: Sequence[MeshItem], view: View) -> tuple[np.ndarray, np.ndarray]:
    """Screen-space (right, up) minimum and maximum of every vertex, mm."""
    right, up, _ = view.basis()
    pts = np.concatenate([np.asarray(v, dtype=float) for v, _, _ in items])
    screen = np.column_stack([pts @ right, pts @ up])
    return screen.min(axis=0), screen.max(axis=0)


def render(items: Sequence[MeshItem], size: tuple[int, int], scale: float, view: View = View(),
           background: tuple[int, int, int] = (255, 255, 255), supersample: int = 2) -> np.ndarray:
    """Shaded orthographic image (H, W, 3) uint8 BGR of the meshes, centred in the frame.

    :param size: (width, height) in pixels.
    :param scale: pixels per millimetre.
    """
    width, height = size
    ss = supersample
    image = np.full((height * ss, width * ss, 3), background, dtype=np.uint8)
    if not items:
        return image[::ss, ::ss].copy()
    right, up, toward = view.basis()
    light = -0.35 * right + 0.65 * up + 0.68 * toward
    light /= np.linalg.norm(light)
    lo, hi = projected_bounds(items, view)
    centre = (lo + hi) / 2
    max_edge = 40.0 / scale  # about forty output pixels
    polys, depths, colours = [], [], []
    for vertices, faces, colour in items:
        per_face = np.broadcast_to(np.asarray(colour, dtype=float).reshape(-1, 3), (len(faces), 3))
        v, f, base = bisect_long_triangles(vertices, faces, max_edge, colours=np.array(per_face))
        tri = v[f]
        normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        norm = np.linalg.norm(normals, axis=1)
        keep = (norm > 1e-12) & (normals @ toward > 0)
        tri, normals, base = tri[keep], normals[keep] / norm[keep, None], base[keep]
        shade = 0.32 + 0.68 * np.clip(normals @ light, 0.0, 1.0)
        sx = (tri @ right - centre[0]) * scale * ss + width * ss / 2
        sy = -(tri @ up - centre[1]) * scale * ss + height * ss / 2
        polys.append(np.round(np.stack([sx, sy], axis=2) * (1 << _SHIFT)).astype(np.int32))
        depths.append((tri @ toward).mean(axis=1))
        colours.append(np.clip(shade[:, None] * base, 0, 255).astype(np.uint8))
    order = np.argsort(np.concatenate(depths), kind='stable')
    all_polys, all_colours = np.concatenate(polys)[order], np.concatenate(colours)[order]
    for poly, colour in zip(all_polys, all_colours, strict=True):
        c = (int(colour[0]), int(colour[1]), int(colour[2]))
        cv2.fillConvexPoly(image, poly, c, lineType=cv2.LINE_8, shift=_SHIFT)
    return cv2.resize(image, (width, height), interpolation=cv2.INTER_AREA)


def put_lines(image: np.ndarray, lines: Sequence[str], origin: tuple[int, int], scale: float = 0.5,
              colour: tuple[int, int, int] = (40, 40, 40), step: int = 20) -> None:
    """Write text lines (Hershey simplex) from ``origin`` downwards, in place."""
    x, y = origin
    for i, text in enumerate(lines):
        cv2.putText(image, text, (x, y + i * step), cv2.FONT_HERSHEY_SIMPLEX, scale, colour,
                    1 if i else 2 if scale >= 0.6 else 1, cv2.LINE_AA)
