"""The section measurements, checked on meshes this package did not build (trimesh primitives)."""

from __future__ import annotations

import numpy as np
import trimesh

from vt_pad_mold.measure import circle_centres, match_positions, section_loops


def test_finds_cylinder_centres_and_ignores_the_big_loop():
    centres = np.array([[3.25, -1.5], [-7.0, 4.125]])
    parts = [trimesh.creation.cylinder(radius=1.05, height=2.0, sections=48).apply_translation([x, y, 1.0])
             for x, y in centres]
    plate = trimesh.creation.box(extents=[30.0, 30.0, 0.5]).apply_translation([0, 0, 0.25])
    mesh = trimesh.util.concatenate([*parts, plate])
    found = circle_centres(mesh.vertices, mesh.faces, z=1.2, max_diameter=3.0)
    assert len(found) == 2
    assert match_positions(found, centres).max() < 1e-9
    # at z = 0.3 the plate's 30 mm square is the only loop besides the two circles
    loops = section_loops(mesh.vertices, mesh.faces, 0.3)
    assert sorted(round(float(max(lp.extent)), 6) for lp in loops) == [2.1, 2.1, 30.0]
    assert len(circle_centres(mesh.vertices, mesh.faces, 0.3, max_diameter=3.0)) == 2


def test_loops_close_exactly():
    mesh = trimesh.creation.annulus(r_min=2.0, r_max=5.0, height=1.0, sections=40)
    loops = section_loops(mesh.vertices, mesh.faces, 0.1)
    assert len(loops) == 2  # inner and outer wall, each one closed chain
    for loop in loops:
        points, counts = np.unique(loop.segments.reshape(-1, 2), axis=0, return_counts=True)
        assert (counts == 2).all()  # every end point shared by exactly two segments


def test_no_section_above_the_mesh():
    mesh = trimesh.creation.box(extents=[1, 1, 1])
    assert section_loops(mesh.vertices, mesh.faces, 5.0) == []
    assert np.isinf(match_positions(np.zeros((0, 2)), [[0, 0]])).all()
