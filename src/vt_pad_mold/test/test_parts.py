"""The written STL files, measured: closed volumes, cavities where the layout says, and a sealed secondary mold.

Everything here reads the files a build wrote to disk (trimesh) and measures them; the expected
positions come from DESIGN.md's grid formula written out in the test, not from the generator.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import trimesh
import yaml
from manifold3d import Manifold, Mesh

from vt_pad_mold.measure import circle_centres, match_positions, section_loops
from vt_pad_mold.pipeline import BuildResult

FILES = ['mold_1.stl', 'mold_2.stl', 'mold_3.stl', 'spacer.stl', 'reference/pad.stl', 'reference/first_pour.stl',
         'reference/second_pour.stl', 'reference/magnets.stl']


def out_dir(result: BuildResult) -> Path:
    return result.sheet_path.parent


def load(result: BuildResult, name: str) -> trimesh.Trimesh:
    return trimesh.load(out_dir(result) / name, file_type='stl', force='mesh')


def design_grid_mm(rows: int, cols: int, pitch_mm: float) -> np.ndarray:
    """DESIGN.md: taxel i = r*cols + c at ((c - (cols-1)/2) p, (r - (rows-1)/2) p)."""
    return np.array([[(c - (cols - 1) / 2) * pitch_mm, (r - (rows - 1) / 2) * pitch_mm]
                     for r in range(rows) for c in range(cols)])


def expected_xy(result: BuildResult) -> np.ndarray:
    n = int(round(math.sqrt(result.spec.layout.count)))
    return design_grid_mm(n, n, 9.0)


def stack_pose(result: BuildResult, name: str) -> np.ndarray:
    """The manifest's stack -> print transform, inverted: puts a print-pose mesh back into the assembly."""
    manifest = yaml.safe_load((out_dir(result) / 'manifest.yaml').read_text())
    return np.linalg.inv(np.array(manifest['parts'][name]['stack_to_print']))


def as_manifold(mesh: trimesh.Trimesh, pose: np.ndarray | None = None) -> Manifold:
    if pose is not None:
        mesh = mesh.copy().apply_transform(pose)
    return Manifold(Mesh(np.asarray(mesh.vertices, dtype=np.float32), np.asarray(mesh.faces, dtype=np.uint32)))


@pytest.mark.parametrize('name', FILES)
def test_every_part_is_a_closed_oriented_volume(built: BuildResult, name: str):
    mesh = load(built, name)
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.is_volume
    assert mesh.volume > 0


def test_mold_1_pins_sit_at_the_layout_positions(built: BuildResult):
    mesh = load(built, 'mold_1.stl')
    floor = built.spec.mold.floor_mm
    # print pose: floor 0..2 mm, pins 2..3 mm; half-way up the pins
    found = circle_centres(mesh.vertices, mesh.faces, floor + 0.5, max_diameter=3.0)
    expected = expected_xy(built)
    # Mold 1 casts the first pour upside down (turned about x): a pin at print (x, y) is the cavity at pad (x, -y)
    in_pad_frame = found * [1.0, -1.0]
    assert len(found) == len(expected)
    assert match_positions(in_pad_frame, expected).max() < 0.01
    # the pins are exactly one magnet high: none left just above their tips, all just below
    assert len(circle_centres(mesh.vertices, mesh.faces, floor + 1.0 + 1e-3, 3.0)) == 0
    assert len(circle_centres(mesh.vertices, mesh.faces, floor + 1.0 - 1e-3, 3.0)) == len(expected)


def test_first_pour_cavities_sit_at_the_layout_positions(built: BuildResult):
    mesh = load(built, 'reference/first_pour.stl')  # stack frame: pad -4..-1 mm, cavities -2..-1 mm
    found = circle_centres(mesh.vertices, mesh.faces, -1.5, max_diameter=3.0)
    assert len(found) == len(expected_xy(built))
    assert match_positions(found, expected_xy(built)).max() < 0.01
    # blind: 2 mm of silicone under every cavity, so no cavity at -2.2 mm
    assert len(circle_centres(mesh.vertices, mesh.faces, -2.2, max_diameter=3.0)) == 0


def test_molds_2_and_3_enclose_exactly_the_pad(built: BuildResult):
    mold_2 = as_manifold(load(built, 'mold_2.stl'), stack_pose(built, 'mold_2'))
    mold_3 = as_manifold(load(built, 'mold_3.stl'), stack_pose(built, 'mold_3'))
    assert (mold_2 ^ mold_3).volume() < 1e-6  # the halves do not intersect
    assembly = mold_2 + mold_3
    # the space the assembly closes, up to just under the fill line (z = 0, the pad surface; the
    # groove starts exactly there, so the cut is taken 1 um lower to keep it out of the section)
    top = -1e-3
    enclosed = (assembly.hull() - assembly).trim_by_plane((0.0, 0.0, -1.0), -top)
    cavity = max(enclosed.decompose(), key=lambda m: m.volume())
    w, length = built.spec.pad.outline_mm
    r, t = built.spec.pad.corner_radius_mm, built.spec.pad.thickness_mm
    by_hand = (w * length - (4 - math.pi) * r * r) * t
    assert cavity.volume() == pytest.approx(by_hand * (t + top) / t, rel=1e-3)
    np.testing.assert_allclose(cavity.bounding_box(), (-w / 2, -length / 2, -t, w / 2, length / 2, top), atol=1e-4)
    pad = as_manifold(load(built, 'reference/pad.stl')).trim_by_plane((0.0, 0.0, -1.0), -top)
    assert (cavity - pad).volume() < 1e-3 and (pad - cavity).volume() < 1e-3
    # each half holds its share: Mold 2 the first pour's depth, Mold 3 the second pour's
    assert (pad - mold_3.hull()).volume() == pytest.approx(by_hand * 3 / 4, rel=1e-3)


def test_fill_line_is_at_the_pad_surface(built: BuildResult):
    mesh = load(built, 'mold_3.stl')  # print pose: z = 1 mm is the pad surface
    w = built.spec.pad.outline_mm[0]

    def inner_width(z: float) -> float:
        return min(float(max(loop.extent)) for loop in section_loops(mesh.vertices, mesh.faces, z)
                   if max(loop.extent) > w - 1)

    assert inner_width(0.7) == pytest.approx(w, abs=1e-4)             # below the line: the pad's wall
    assert inner_width(1.3) == pytest.approx(w + 2 * 0.4, abs=1e-4)   # in the 0.6 mm groove, 0.4 mm deep
    assert inner_width(1.9) == pytest.approx(w, abs=1e-4)             # above it


def test_spacer_holes_and_pocket(built: BuildResult):
    mesh = load(built, 'spacer.stl')  # print pose: bonding face on the bed, 0.6 mm skin, pocket above
    half = built.spec.pad.outline_mm[0] / 2 + 5.0 - 2.5
    holes = circle_centres(mesh.vertices, mesh.faces, 1.3, max_diameter=3.0)
    corners = np.array([[sx * half, sy * half] for sx in (-1, 1) for sy in (-1, 1)])
    assert len(holes) == 4 and match_positions(holes, corners).max() < 1e-4
    assert np.all(np.abs(holes) > built.spec.pad.outline_mm[0] / 2)  # outside the pad
    n = int(round(math.sqrt(built.spec.layout.count)))
    pocket = 9.0 * (n - 1) + 2 * 3.0  # outermost magnets + 3 mm keep-out on each side
    widths = sorted(float(max(lp.extent)) for lp in section_loops(mesh.vertices, mesh.faces, 1.3))
    assert pocket == pytest.approx(widths[-2], abs=1e-4)
    assert len(section_loops(mesh.vertices, mesh.faces, 0.3)) == 5  # skin: outline + 4 holes, no pocket


def test_asymmetric_layout_is_mirrored_in_mold_1_only(tmp_path: Path, pad_dir: Path):
    """An L of explicit positions: a grid is symmetric and would hide a wrong flip."""
    positions = [[0.010, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.006, 0.0], [0.0, 0.012, 0.0], [-0.007, -0.009, 0.0]]
    pad = tmp_path / 'l_pad.yaml'
    pad.write_text(yaml.safe_dump({'layout': {'positions': positions}, 'bom': {'prices': str(pad_dir / 'prices.yaml')}}))
    from vt_pad_mold.pipeline import build_pad

    result = build_pad(pad, tmp_path / 'out', preview=False)
    expected = np.array(positions)[:, :2] * 1000
    mold_1 = load(result, 'mold_1.stl')
    pins = circle_centres(mold_1.vertices, mold_1.faces, result.spec.mold.floor_mm + 0.5, 3.0)
    assert len(pins) == 5 and match_positions(pins * [1.0, -1.0], expected).max() < 0.01
    assert match_positions(pins, expected).max() > 1.0  # not the unmirrored positions
    first = load(result, 'reference/first_pour.stl')
    cavities = circle_centres(first.vertices, first.faces, -1.5, 3.0)
    assert len(cavities) == 5 and match_positions(cavities, expected).max() < 0.01
