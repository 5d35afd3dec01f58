"""Measure a mesh instead of trusting the numbers it was built from: plane sections and the circles in them.

Used by the build's self-check and by the tests on the STL files written to disk: a horizontal
section through the magnet pins (Mold 1) or cavities (the first pour) is a set of closed loops;
the small round ones are the pins, and the perimeter centroid of a regular polygon is exactly its
centre. Pure numpy on (vertices, faces) arrays, so it works on any loaded mesh.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class Loop:
    """One closed section loop: its segments and summary numbers (mm)."""

    segments: np.ndarray
    centre: np.ndarray
    #: bounding-box size (x, y) of the loop.
    extent: np.ndarray
    #: mean distance of the loop's points from its centre, times two.
    diameter: float


def plane_segments(vertices: np.ndarray, faces: np.ndarray, z: float) -> np.ndarray:
    """(M, 2, 2) x-y segments where the plane ``z = const`` cuts the triangles.

    Each crossing is computed from the edge's endpoints in a canonical (index) order, so the two
    triangles sharing an edge produce bit-identical points and loops close exactly.
    """
    v = np.asarray(vertices, dtype=float)
    f = np.asarray(faces, dtype=np.int64)
    above = v[:, 2] >= z
    tri_above = above[f]
    count = tri_above.sum(axis=1)
    cut = (count == 1) | (count == 2)
    segments = []
    for tri, flags in zip(f[cut], tri_above[cut], strict=True):
        points = []
        for a, b in ((tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0])):
            if flags[list(tri).index(a)] == flags[list(tri).index(b)]:
                continue
            lo, hi = (a, b) if a < b else (b, a)
            da, db = v[lo, 2] - z, v[hi, 2] - z
            t = da / (da - db)
            points.append(v[lo, :2] + (v[hi, :2] - v[lo, :2]) * t)
        segments.append(points)
    return np.asarray(segments, dtype=float).reshape(-1, 2, 2)


def section_loops(vertices: np.ndarray, faces: np.ndarray, z: float) -> list[Loop]:
    """The closed loops of the section at height ``z`` (mm), grouped by shared endpoints."""
    segments = plane_segments(vertices, faces, z)
    if len(segments) == 0:
        return []
    keys, inverse = np.unique(segments.reshape(-1, 2), axis=0, return_inverse=True)
    inverse = inverse.reshape(-1, 2)
    parent = np.arange(len(keys))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = int(parent[i])
        return i

    for a, b in inverse:
        ra, rb = find(int(a)), find(int(b))
        if ra != rb:
            parent[ra] = rb
    roots = np.array([find(int(a)) for a in inverse[:, 0]])
    loops = []
    for root in np.unique(roots):
        seg = segments[roots == root]
        mid = seg.mean(axis=1)
        length = np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1)
        centre = (mid * length[:, None]).sum(axis=0) / length.sum()
        pts = seg.reshape(-1, 2)
        diameter = 2 * float(np.linalg.norm(pts - centre, axis=1).mean())
        loops.append(Loop(seg, centre, pts.max(axis=0) - pts.min(axis=0), diameter))
    return loops


def circle_centres(vertices: np.ndarray, faces: np.ndarray, z: float, max_diameter: float) -> np.ndarray:
    """(K, 2) centres of the round loops no wider than ``max_diameter`` (mm) in the section at ``z``.

    "Round": both extents within 5 % of each other and of twice the mean radius.
    """
    centres = []
    for loop in section_loops(vertices, faces, z):
        ex, ey = loop.extent
        if max(ex, ey) > max_diameter or min(ex, ey) <= 0:
            continue
        if abs(ex - ey) <= 0.05 * ex and abs(loop.diameter - ex) <= 0.05 * ex:
            centres.append(loop.centre)
    return np.asarray(centres, dtype=float).reshape(-1, 2)


def match_positions(measured: np.ndarray, expected: np.ndarray) -> np.ndarray:
    """Distance (mm) from each expected position to its nearest measured one; inf if none measured."""
    expected = np.asarray(expected, dtype=float).reshape(-1, 2)
    if len(measured) == 0:
        return np.full(len(expected), np.inf)
    d = np.linalg.norm(expected[:, None, :] - np.asarray(measured)[None, :, :], axis=2)
    return d.min(axis=1)
