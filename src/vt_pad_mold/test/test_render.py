"""The renderer on shapes with known pictures, and the build's preview sheet."""

from __future__ import annotations

import cv2
import numpy as np
import trimesh

from vt_pad_mold.pipeline import BuildResult
from vt_pad_mold.preview import COLOURS, HEADER, LABEL, TILE
from vt_pad_mold.render import View, bisect_long_triangles, render

WHITE = (255, 255, 255)


def box(size: float, centre: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    mesh = trimesh.creation.box(extents=[size] * 3).apply_translation(centre)
    return np.asarray(mesh.vertices), np.asarray(mesh.faces)


def test_cube_silhouette_area_and_three_shades():
    view = View()
    v, f = box(10.0, (0, 0, 0))
    image = render([(v, f, (200, 200, 200))], (400, 400), scale=15.0, view=view)
    covered = np.any(image != 255, axis=2)
    # an orthographic cube of side s covers (|cx| + |cy| + |cz|) s^2 on screen
    toward = view.basis()[2]
    expected = np.abs(toward).sum() * (10.0 * 15.0) ** 2
    assert abs(covered.sum() - expected) < 0.02 * expected
    shades = {tuple(int(c) for c in px) for px in image[covered]}
    solid = [s for s in shades if np.sum(np.all(image == s, axis=2)) > 2000]
    assert len(solid) == 3  # top, front and side faces, each one flat shade


def test_nearer_box_hides_the_farther_one():
    view = View()
    toward = view.basis()[2]
    far_v, far_f = box(10.0, (0, 0, 0))
    near_v, near_f = box(2.0, tuple(toward * 8.0))  # in front of the big box, towards the camera
    image = render([(near_v, near_f, (0, 0, 255)), (far_v, far_f, (255, 0, 0))], (300, 300), scale=10.0, view=view)
    centre = image[150, 150].astype(int)
    assert centre[2] > 100 and centre[0] < 50  # red (BGR) small box in front, not the blue one


def test_bisection_keeps_area_and_orientation():
    v = np.array([[0, 0, 0], [40, 0, 0], [0, 1, 0]], dtype=float)
    f = np.array([[0, 1, 2]])
    v2, f2, colours = bisect_long_triangles(v, f, max_edge=3.0, colours=np.array([[1.0, 2.0, 3.0]]))
    tri = v2[f2]
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert np.all(normals[:, 2] > 0)
    assert 0.5 * normals[:, 2].sum() == np.float64(20.0)
    assert np.linalg.norm(tri[:, [1, 2, 0]] - tri, axis=2).max() <= 3.0
    # fewer pieces than 4-way splitting needs (four rounds to get 40 mm under 3 mm: 4^4 = 256)
    assert len(f2) < 128 and colours.shape == (len(f2), 3)


def test_preview_sheet_shows_every_part(build_3x3: BuildResult):
    image = cv2.imread(str(build_3x3.preview_path))
    assert image.shape == (HEADER + 2 * TILE[1], 3 * TILE[0], 3)
    for k, name in enumerate(['mold_1', 'mold_2', 'mold_3', 'spacer', 'second_pour', 'magnets']):
        r, c = divmod(k, 3)
        tile = image[HEADER + r * TILE[1] + LABEL:HEADER + (r + 1) * TILE[1] - 2, c * TILE[0] + 2:(c + 1) * TILE[0] - 2]
        ink = np.any(tile != 255, axis=2).mean()
        assert 0.05 < ink < 0.9, name
        # the part's own colour, shaded, appears: some pixel is a positive multiple of it
        colour = np.array(COLOURS[name], dtype=float)
        flat = tile.reshape(-1, 3).astype(float)
        ratio = flat / np.maximum(colour, 1.0)
        near = np.all(np.abs(ratio - ratio.mean(axis=1, keepdims=True)) < 0.03, axis=1) & (ratio.mean(axis=1) > 0.3)
        assert near.sum() > 200, name
