"""The overlay's per-frame arithmetic, compiled with numba: projection, marker spacing, glyph vertices.

Per frame the overlay projects 2 x 20 points and turns them into about 200 polygon vertices.
In numpy that took some thirty small array calls, and each cost more than its arithmetic: right
after a camera frame has been written to memory (which evicts the caches, as every new frame
does), those calls took about 60 us of a 160 us frame at 640x480. The same loops compiled take
about 15 us (``benchmarks/bench_overlay_frame.py``). What stays in numpy is what runs once per
view or per calibration, and the distorted-camera projection (:mod:`vt_overlay.camera_model`).

The kernels compile on first use and are cached on disk by numba, so a machine compiles them
once (about two seconds) and later processes load them in a fraction of a second; :func:`warm_up`
does that at start-up, so that no camera frame waits for the compiler. numba caches in
``__pycache__`` beside this file or, when that is read-only (a root-owned install), in the user's
cache directory (``~/.cache/numba``), or wherever ``NUMBA_CACHE_DIR`` points. Where none of those
is writable (a container run read-only or without a home), this module caches in a per-user
folder under the temporary directory, and where even that fails, or the cache holds files this
user may not read (another user's, written with ``umask 077``), it compiles in memory in every
process: one warning, never a crash.

Every kernel takes C-contiguous float64 arrays (numba compiles one version per array layout);
the callers pass what they build, which is.
"""

from __future__ import annotations

import functools
import logging
import os
import tempfile
from collections.abc import Callable
from typing import Any

import numpy as np
from numba import config as numba_config
from numba import njit
from numba.core.caching import NullCache

_LOG = logging.getLogger(__name__)

#: fixed-point fraction of OpenCV's ``shift=4`` (see :mod:`vt_overlay.canvas`)
_ONE = 16.0
#: the arrow head's wings: the tip minus the back vector rotated by -+26.6 degrees (times 1 -+ 0.5i)
_WING = 0.5
#: a head is at most this fraction of its arrow
HEAD_FRACTION = 0.4


def _fallback_cache_dir() -> str | None:
    """A per-user folder under the temporary directory for numba's cache, or None when it cannot be made."""
    folder = os.path.join(tempfile.gettempdir(), f'vt_overlay_numba_{os.getuid()}')
    try:
        os.makedirs(folder, mode=0o700, exist_ok=True)
    except OSError:
        return None
    return folder if os.access(folder, os.W_OK) else None


def _compiled(fn: Callable[..., Any]) -> Any:
    """``njit(cache=True)`` where numba has somewhere to cache; else a per-user temporary cache; else in memory.

    numba picks its cache folder when the function is decorated and raises ``RuntimeError`` ("no
    locator available") when neither ``__pycache__`` nor the user's cache directory is writable.
    """
    try:
        return njit(cache=True, nogil=True)(fn)
    except RuntimeError:
        pass
    fallback = None if numba_config.CACHE_DIR else _fallback_cache_dir()
    if fallback is not None:
        numba_config.CACHE_DIR = fallback
        _LOG.warning('vt_overlay kernels: no writable numba cache beside %s nor in the home directory; caching in '
                     '%s (set NUMBA_CACHE_DIR to keep it elsewhere)', __file__, fallback)
        try:
            return njit(cache=True, nogil=True)(fn)
        except RuntimeError:
            pass
    if not _IN_MEMORY:
        _LOG.warning('vt_overlay kernels: no writable numba cache (set NUMBA_CACHE_DIR to a writable folder): '
                     'compiling in memory, about 2 s at every start')
    _IN_MEMORY.append(fn.__name__)
    return njit(nogil=True)(fn)


#: kernels compiled in memory because numba had nowhere to cache them (warned once)
_IN_MEMORY: list[str] = []


@_compiled
def project_points(template: np.ndarray, offsets: np.ndarray, readings: np.ndarray, km: np.ndarray,
                   min_depth: float, max_pixel: float) -> tuple[np.ndarray, np.ndarray, bool]:
    """Project every pad's points, undistorted camera: X = template + offsets @ readings, uv = K [R | t] X.

    :param template: (P, M, 3) pad-frame points at zero reading, metres.
    :param offsets: (M, N) how much of each taxel's reading moves each point (lambda, or lambda / N).
    :param readings: (P, N, 3) pad-frame readings, or a (0, 0, 3) array for none (markers only).
    :param km: (P, 3, 4) ``K @ cam_M_pad[:3]`` per pad.
    :param min_depth: points at or nearer than this (metres) are culled (``ok`` False).
    :param max_pixel: coordinates are clamped to +-this (a point almost on the camera plane).
    :return: (P, M, 2) pixels, (P, M) validity, whether every point is valid.
    """
    pads, points, _ = template.shape
    taxels = offsets.shape[1]
    has = readings.shape[0] > 0
    uv = np.empty((pads, points, 2))
    ok = np.empty((pads, points), np.bool_)
    all_ok = True
    for p in range(pads):
        k = km[p]
        for m in range(points):
            x, y, z = template[p, m, 0], template[p, m, 1], template[p, m, 2]
            if has:
                for n in range(taxels):
                    w = offsets[m, n]
                    if w != 0.0:
                        x += w * readings[p, n, 0]
                        y += w * readings[p, n, 1]
                        z += w * readings[p, n, 2]
            u = k[0, 0] * x + k[0, 1] * y + k[0, 2] * z + k[0, 3]
            v = k[1, 0] * x + k[1, 1] * y + k[1, 2] * z + k[1, 3]
            depth = k[2, 0] * x + k[2, 1] * y + k[2, 2] * z + k[2, 3]
            if depth > min_depth:
                ok[p, m] = True
            else:  # behind or on the camera plane: culled, its coordinates kept finite
                ok[p, m] = False
                all_ok = False
                depth = 1.0
            uv[p, m, 0] = min(max(u / depth, -max_pixel), max_pixel)
            uv[p, m, 1] = min(max(v / depth, -max_pixel), max_pixel)
    return uv, ok, all_ok


@_compiled
def min_pair_distance(points: np.ndarray, first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """(P,) per pad the smallest distance between ``points[p, first[k]]`` and ``points[p, second[k]]``.

    :param points: (P, M, 2) pixels.
    :param first: (K,) int64 point indices; ``second`` likewise (K >= 1).
    """
    pads = points.shape[0]
    out = np.empty(pads)
    for p in range(pads):
        best = np.inf
        for k in range(first.shape[0]):
            a, b = first[k], second[k]
            dx = points[p, a, 0] - points[p, b, 0]
            dy = points[p, a, 1] - points[p, b, 1]
            d = np.sqrt(dx * dx + dy * dy)
            if d < best:
                best = d
        out[p] = best
    return out


@_compiled
def glyph_vertices(tail_tip: np.ndarray, radii: np.ndarray, head: float, ring: np.ndarray) -> np.ndarray:
    """Disc polygons around each tail and arrows tail -> tip, int32 1/16 px, every pad and taxel.

    :param tail_tip: (P, N, 4) pixels, [u, v] of each taxel then of its arrow's tip (a view is fine).
    :param radii: (P,) disc radius per pad, pixels.
    :param head: arrow head length, pixels (at most :data:`HEAD_FRACTION` of its arrow).
    :param ring: (S, 2) unit-circle corners of the disc polygons.
    :return: (P, N, 2 S + 10): S disc corners (x, y), then the arrow's tail, tip, left wing,
        right wing and tip again (a polyline that returns to the tip after the wings).
    """
    pads, taxels = tail_tip.shape[0], tail_tip.shape[1]
    sides = ring.shape[0]
    a = 2 * sides
    out = np.empty((pads, taxels, a + 10), np.int32)
    floor = head / HEAD_FRACTION
    for p in range(pads):
        r = radii[p]
        for n in range(taxels):
            tx, ty = tail_tip[p, n, 0], tail_tip[p, n, 1]
            hx, hy = tail_tip[p, n, 2], tail_tip[p, n, 3]
            row = out[p, n]
            for s in range(sides):
                row[2 * s] = np.int32((tx + r * ring[s, 0]) * _ONE)
                row[2 * s + 1] = np.int32((ty + r * ring[s, 1]) * _ONE)
            dx, dy = hx - tx, hy - ty
            scale = head / max(np.sqrt(dx * dx + dy * dy), floor)
            bx, by = dx * scale, dy * scale
            row[a], row[a + 1] = np.int32(tx * _ONE), np.int32(ty * _ONE)
            row[a + 2], row[a + 3] = np.int32(hx * _ONE), np.int32(hy * _ONE)
            row[a + 4] = np.int32((hx - bx - _WING * by) * _ONE)
            row[a + 5] = np.int32((hy + _WING * bx - by) * _ONE)
            row[a + 6] = np.int32((hx - bx + _WING * by) * _ONE)
            row[a + 7] = np.int32((hy - _WING * bx - by) * _ONE)
            row[a + 8], row[a + 9] = row[a + 2], row[a + 3]
    return out


@functools.cache
def warm_up() -> None:
    """Compile (or load from numba's cache) every kernel for the argument types the overlay passes.

    Once per process, from :class:`~vt_overlay.overlay_engine.OverlayEngine`'s constructor (a node,
    a replay worker, an export), so that the first camera frame is not the one that waits for the
    compiler. A cache this user may not read (numba only tolerates missing files) turns caching
    off: the kernels are compiled in memory instead.
    """
    try:
        _warm()
    except OSError as exc:
        _LOG.warning('vt_overlay kernels: numba cache not readable (%s): compiling in memory', exc)
        for kernel in (project_points, min_pair_distance, glyph_vertices):
            kernel._cache = NullCache()  # numba's own no-cache (what a dispatcher without cache=True has)
        _warm()


def _warm() -> None:
    """One call of each kernel per argument type the overlay passes: numba compiles one version per
    array type, and readings arrive both writable and read-only (decoded in place from a message's
    bytes), views or not."""
    pads, taxels = 2, 2
    template = np.zeros((pads, 2 * taxels + 2, 3))
    template[..., 2] = 1.0
    offsets = np.zeros((2 * taxels + 2, taxels))
    km = np.zeros((pads, 3, 4))
    km[:, :, :3] = np.eye(3)
    readonly = np.zeros((pads, taxels, 3))
    readonly.setflags(write=False)
    for readings in (np.zeros((pads, taxels, 3)), readonly, np.zeros((0, 0, 3))):
        uv, _, _ = project_points(template, offsets, readings, km, 1e-3, 1e5)
    index = np.zeros(1, np.int64)
    min_pair_distance(uv, index, index + 1)
    ring = np.zeros((6, 2))
    for tail_tip in (uv[:, : 2 * taxels].reshape(pads, taxels, 4), np.zeros((pads, taxels, 4))):
        glyph_vertices(tail_tip, np.ones(pads), 3.0, ring)
