"""Write the parts: printable STLs in print pose, reference bodies, a manifest, and a self-check.

Output folder layout::

    mold_1.stl mold_2.stl mold_3.stl spacer.stl    print pose, flat face on z = 0, mm
    reference/pad.stl first_pour.stl second_pour.stl magnets.stl   stack frame, not printed
    manifest.yaml                                  per part: file, checks, volume, stack->print transform

The self-check slices the written Mold 1 STL through its pins and refuses to finish if a pin is
more than 0.01 mm off its layout position: what is printed is what the rig file draws.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from vt_pad_mold.cad import mesh_report, require_cad, to_trimesh
from vt_pad_mold.errors import GeometryError, OutputError
from vt_pad_mold.measure import circle_centres, match_positions
from vt_pad_mold.parts import PadParts

#: Largest allowed distance (mm) between a measured pin and its layout position.
CAVITY_TOLERANCE_MM = 0.01


@dataclasses.dataclass(frozen=True)
class ExportResult:
    files: dict[str, Path]
    reports: dict[str, dict[str, Any]]
    #: worst distance (mm) between a pin measured in the written Mold 1 and its layout position.
    cavity_error_mm: float


def pin_centres_from_mold_1(vertices: np.ndarray, faces: np.ndarray, pad_parts: PadParts) -> np.ndarray:
    """Pin centres measured in a print-pose Mold 1 mesh, returned in the pad frame (mm).

    The section is taken half-way up the pins; the print pose is undone on the measured points.
    """
    plan = pad_parts.plan
    z = plan.mold1_floor + plan.magnet_height / 2
    found = circle_centres(vertices, faces, z, max_diameter=2 * plan.cavity_mouth_r + 0.5)
    homog = np.column_stack([found, np.full(len(found), z), np.ones(len(found))])
    return (np.linalg.inv(pad_parts['mold_1'].print_matrix) @ homog.T).T[:, :2]


def in_taxel_order(measured: np.ndarray, expected: np.ndarray) -> np.ndarray:
    """The measured centre nearest each expected one, so row i is taxel i's pin."""
    if len(measured) == 0:
        return measured
    d = np.linalg.norm(np.asarray(expected)[:, None, :] - measured[None, :, :], axis=2)
    return measured[d.argmin(axis=1)]


def cavity_error_mm(measured: np.ndarray, pad_parts: PadParts) -> float:
    """Worst layout-to-measurement distance; inf when the count differs."""
    expected = pad_parts.plan.magnets_xy
    if len(measured) != len(expected):
        return float('inf')
    return float(match_positions(measured, expected).max())


def write_parts(pad_parts: PadParts, out_dir: str | Path) -> ExportResult:
    """Write every part's STL and the manifest into ``out_dir`` (created), then run the self-check.

    :raises GeometryError: a written mesh is not a closed, consistently oriented volume, or a pin
        is more than :data:`CAVITY_TOLERANCE_MM` off its layout position.
    :raises OutputError: a file cannot be written.
    """
    _, trimesh = require_cad()
    out = Path(out_dir)
    files, reports = {}, {}
    for name, part in pad_parts.parts.items():
        mesh = to_trimesh(part.print_solid())
        path = out / f'{name}.stl' if part.printed else out / 'reference' / f'{name}.stl'
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(trimesh.exchange.stl.export_stl(mesh))
        except OSError as exc:
            raise OutputError(f'{path}: cannot write the STL: {exc.strerror}') from None
        written = trimesh.load(path, file_type='stl', force='mesh')
        report = mesh_report(written)
        if not (report['watertight'] and report['winding_consistent'] and report['is_volume']):
            raise GeometryError(f'{path}: not a closed, consistently oriented volume: {report}')
        files[name], reports[name] = path, report
    mold_1 = trimesh.load(files['mold_1'], file_type='stl', force='mesh')
    measured = pin_centres_from_mold_1(np.asarray(mold_1.vertices), np.asarray(mold_1.faces), pad_parts)
    error = cavity_error_mm(measured, pad_parts)
    if error > CAVITY_TOLERANCE_MM:
        raise GeometryError(f'{files["mold_1"]}: measured {len(measured)} pins for {len(pad_parts.plan.magnets_xy)} '
                            f'magnets, worst {error:.4f} mm off the layout (limit {CAVITY_TOLERANCE_MM} mm)')
    _write_manifest(pad_parts, out / 'manifest.yaml', files, reports, measured, error)
    return ExportResult(files, reports, error)


def _write_manifest(pad_parts: PadParts, path: Path, files: dict[str, Path], reports: dict[str, dict[str, Any]],
                    measured: np.ndarray, error: float) -> None:
    spec = pad_parts.spec
    manifest = {
        'pad_file': spec.source,
        'layout': {'source': f'{spec.layout.source}: {spec.layout.field}', 'description': spec.layout.describe(),
                   'magnets_mm': (np.round(pad_parts.plan.magnets_xy, 6) + 0.0).tolist()},
        'self_check': {'pins_measured_mm': (np.round(in_taxel_order(measured, pad_parts.plan.magnets_xy), 6) + 0.0).tolist(),
                       'worst_error_mm': float(error),
                       'tolerance_mm': CAVITY_TOLERANCE_MM},
        'frames': 'stack frame: pad-frame x, y; z = 0 at the contact surface, pad in -thickness..0 (mm)',
        'parts': {
            name: {'file': str(files[name].relative_to(path.parent)), 'title': part.title, 'printed': part.printed,
                   'stack_to_print': (np.round(part.print_matrix, 9) + 0.0).tolist(), **reports[name]}
            for name, part in pad_parts.parts.items()
        },
    }
    try:
        path.write_text(yaml.safe_dump(manifest, sort_keys=False, width=120, default_flow_style=None))
    except OSError as exc:
        raise OutputError(f'{path}: cannot write the manifest: {exc.strerror}') from None
