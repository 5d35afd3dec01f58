"""The CAD kernel behind one door: manifold3d solids, trimesh meshes, imported only when geometry is built.

manifold3d does the booleans (its output is guaranteed manifold), trimesh writes STL and checks
meshes. Both are the optional ``cad`` extra; :func:`require_cad` turns their absence into a
:class:`~vt_pad_mold.errors.CadUnavailableError` naming the extra, so everything else in the
package (pad files, fit checks, the casting sheet arithmetic) works without them.
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np

from vt_pad_mold.errors import CadUnavailableError, GeometryError
from vt_pad_mold.plan import RoundedRect

if TYPE_CHECKING:
    from manifold3d import CrossSection, Manifold
    from trimesh import Trimesh


def require_cad() -> tuple[ModuleType, ModuleType]:
    """``(manifold3d, trimesh)``, or CadUnavailableError naming the 'cad' extra and the missing module."""
    modules = []
    for name in ('manifold3d', 'trimesh'):
        try:
            modules.append(importlib.import_module(name))
        except ImportError:
            raise CadUnavailableError(name) from None
    return modules[0], modules[1]


def rounded_rect(rect: RoundedRect, segments: int) -> CrossSection:
    """The outline as a 2-D cross-section; corners are ``segments``-per-circle polygons."""
    m3d, _ = require_cad()
    cs = m3d.CrossSection
    inner = cs.square((2 * (rect.hx - rect.r), 2 * (rect.hy - rect.r)), center=True)
    if rect.r > 0:
        inner = inner.offset(rect.r, m3d.JoinType.Round, 2.0, segments)
    return inner.translate((rect.cx, rect.cy))


def prism(rect: RoundedRect, z0: float, z1: float, segments: int) -> Manifold:
    """The outline extruded from ``z0`` to ``z1`` (mm)."""
    m3d, _ = require_cad()
    return m3d.Manifold.extrude(rounded_rect(rect, segments), z1 - z0).translate((0.0, 0.0, z0))


def stacked_hull(rings: list[tuple[RoundedRect, float]], segments: int) -> Manifold:
    """Convex hull of outlines at heights ``[(outline, z), ...]``: a drafted pocket or slab (all convex).

    Every ring's polygon is the same one :func:`prism` extrudes, so a face of the hull that lies on
    a ring meets a prism of that outline vertex for vertex (no near-coincident slivers).
    """
    m3d, _ = require_cad()
    points = []
    for rect, z in rings:
        for polygon in rounded_rect(rect, segments).to_polygons():
            ring = np.asarray(polygon, dtype=float)
            points.append(np.column_stack([ring, np.full(len(ring), z)]))
    return m3d.Manifold.hull_points(np.concatenate(points))


def cylinder(x: float, y: float, z0: float, z1: float, r0: float, r1: float, segments: int) -> Manifold:
    """A (possibly tapered) cylinder on the vertical axis through (x, y): radius ``r0`` at ``z0``, ``r1`` at ``z1``."""
    m3d, _ = require_cad()
    return m3d.Manifold.cylinder(z1 - z0, r0, r1, segments).translate((x, y, z0))


def union(solids: list[Manifold]) -> Manifold:
    m3d, _ = require_cad()
    return m3d.Manifold.batch_boolean(solids, m3d.OpType.Add) if solids else m3d.Manifold()


def transformed(solid: Manifold, matrix: np.ndarray) -> Manifold:
    """``solid`` moved by a 4x4 rigid transform."""
    return solid.transform(np.asarray(matrix, dtype=float)[:3, :4])


def checked(solid: Manifold, name: str) -> Manifold:
    """Fail loudly on an empty or erroneous solid instead of writing a broken STL."""
    status = solid.status()
    if str(status) not in ('Error.NoError', 'NoError') or solid.is_empty() or solid.volume() <= 0:
        raise GeometryError(f'{name}: the CAD kernel produced an invalid solid ({status}, '
                            f'volume {solid.volume():.3f} mm^3)')
    return solid


def to_arrays(solid: Manifold) -> tuple[np.ndarray, np.ndarray]:
    """(V, 3) float64 vertices (mm) and (F, 3) int64 triangles, outward-facing counter-clockwise."""
    mesh = solid.to_mesh64() if hasattr(solid, 'to_mesh64') else solid.to_mesh()
    return np.asarray(mesh.vert_properties, dtype=float)[:, :3].copy(), np.asarray(mesh.tri_verts, dtype=np.int64)


def to_trimesh(solid: Manifold) -> Trimesh:
    _, trimesh = require_cad()
    vertices, faces = to_arrays(solid)
    return trimesh.Trimesh(vertices, faces, process=False)


def mesh_report(mesh: Any) -> dict[str, Any]:
    """The checks every exported part must pass, as plain values (for the manifest and tests)."""
    return {
        'triangles': int(len(mesh.faces)),
        'watertight': bool(mesh.is_watertight),
        'winding_consistent': bool(mesh.is_winding_consistent),
        'is_volume': bool(mesh.is_volume),
        'volume_mm3': float(mesh.volume),
        'bounds_mm': np.round(np.asarray(mesh.bounds, dtype=float), 4).tolist(),
    }
