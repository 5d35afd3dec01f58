"""Each variant's pixels: colours where expected, untouched elsewhere, markers at zero reading, alpha, encodings."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from overlay_testkit import GRID, PAD_ROTATION, bench_rig_text, engine_for, project

from vt_overlay.canvas import Style, draw_op, encode_color
from vt_overlay.renderers import RENDERERS
from vt_overlay.renderers.base import MIN_MARKER_PX
from vt_overlay.renderers.binbars import bar_boxes
from vt_overlay.renderers.tac_view import TacView, z_color

LEFT, RIGHT = (0, 200, 255), (255, 0, 160)
BG = 90


def render(engine, variant: str, encoding: str = 'rgb8', shape=(480, 640, 3), dtype=np.uint8, fill=BG):
    img = np.full(shape, fill, dtype)
    status = engine.render('front', img, encoding, 0, variant)
    return img, status


def layer_boxes(engine, variant: str) -> list[tuple[int, int, int, int]]:
    view, _ = engine.frame_view('front', 640, 480, 0)
    canvas = engine.cameras['front'].canvas
    return [box for layer in RENDERERS[variant](canvas, view, engine._render_settings) for box, _ in canvas.regions(layer)]


def px(img: np.ndarray, uv: np.ndarray) -> np.ndarray:
    return img[int(round(uv[1])), int(round(uv[0]))].astype(int)


def taxel_pixels(pad: int) -> list[np.ndarray]:
    origin = [0.5, 0, 0] if pad == 0 else [0.6, 0.1, 0]
    return [project(p @ PAD_ROTATION.T + origin) for p in GRID]


@pytest.mark.parametrize('variant', ['multi_arrows', 'avg_arrow', 'binbars', 'position_only', 'binary_1x', 'binary_9x'])
def test_pixels_change_only_inside_the_layer_regions(bench_rig, variant: str) -> None:
    engine = engine_for(bench_rig, reading=np.random.default_rng(2).uniform(-1, 1, (2, 9, 3)))
    img, status = render(engine, variant)
    assert status.drawn and img.shape == (480, 640, 3) and img.dtype == np.uint8
    changed = np.zeros(img.shape[:2], bool)
    changed |= (img != BG).any(axis=2)
    assert changed.any()
    inside = np.zeros_like(changed)
    for x0, y0, x1, y1 in layer_boxes(engine, variant):
        inside[y0:y1, x0:x1] = True
    assert not (changed & ~inside).any()


@pytest.mark.parametrize('variant', ['multi_arrows', 'avg_arrow', 'position_only', 'binary_1x', 'binary_9x'])
def test_markers_at_every_taxel_even_at_zero_reading(bench_rig, variant: str) -> None:
    engine = engine_for(bench_rig, reading=np.zeros((2, 9, 3)))
    img, _ = render(engine, variant)
    for pad, colour in ((0, LEFT), (1, RIGHT)):
        for uv in taxel_pixels(pad):
            assert np.abs(px(img, uv) - colour).sum() < 30, (variant, pad, uv)


def test_multi_arrows_point_along_the_reading(bench_rig) -> None:
    reading = np.zeros((2, 9, 3))
    reading[0, :, 1] = 1.0  # +y of the left pad = base +y = -u in the image: arrows point left, 0.02 m long
    engine = engine_for(bench_rig, reading=reading)
    img, _ = render(engine, 'multi_arrows')
    base, _ = engine.frame_view('front', 640, 480, 0)
    for tail, tip in zip(base.taxel_uv[0], base.tip_uv[0], strict=True):
        assert tip[0] < tail[0] - 15
        mid = (tail + tip) / 2
        assert np.abs(px(img, mid) - LEFT).sum() < 200
    # the right pad reads zero: markers only, nothing drawn beside them
    assert (px(img, (taxel_pixels(1)[0] + taxel_pixels(1)[4]) / 2) == BG).all()


def test_binary_variants_mark_contact_only(bench_rig) -> None:
    reading = np.zeros((2, 9, 3))
    reading[0, 4, 2] = 0.9  # one taxel of the left pad in contact; its pad mean 0.1 > threshold 0.05
    engine = engine_for(bench_rig, reading=reading)
    radius = Style.for_size(640, 480).marker_radius
    img9, _ = render(engine, 'binary_9x')
    centre = taxel_pixels(0)[4]
    ring = centre + [1.6 * radius, 0]  # outside a position marker, inside a 2x contact disc
    assert np.abs(px(img9, ring) - LEFT).sum() < 60
    assert (px(img9, taxel_pixels(0)[0] + [1.6 * radius, 0]) == BG).all()
    img1, _ = render(engine, 'binary_1x')
    diagonal = [(taxel_pixels(p)[4] + taxel_pixels(p)[8]) / 2 for p in (0, 1)]  # between markers, inside a 3x disc
    assert np.abs(px(img1, diagonal[0]) - LEFT).sum() < 60
    assert (px(img1, diagonal[1]) == BG).all()  # right pad: no contact


def test_binbars_height_follows_the_mean_magnitude(bench_rig) -> None:
    reading = np.zeros((2, 9, 3))
    reading[0, :, 2] = 0.5
    reading[1, :, 0] = 1.0
    engine = engine_for(bench_rig, reading=reading)
    img, _ = render(engine, 'binbars')
    (lx0, ltop, lx1, lbase), (rx0, rtop, rx1, rbase) = bar_boxes(640, 480, 2, engine._render_settings)
    lx, rx = int((lx0 + lx1) / 2), int((rx0 + rx1) / 2)
    level = lbase - 0.5 * (lbase - ltop)
    assert np.abs(img[int(lbase) - 3, lx].astype(int) - LEFT).sum() < 10
    assert np.abs(img[int(level) + 3, lx].astype(int) - LEFT).sum() < 10
    assert (img[int(level) - 3, lx] == BG).all()  # above the level: only the outline box
    assert np.abs(img[int(rtop) + 3, rx].astype(int) - RIGHT).sum() < 10  # |s| = 1: full height
    assert lx0 < rx0 and rtop == ltop  # side by side, same scale


def test_alpha_blends_per_layer_and_equals_a_full_frame_blend(bench_rig) -> None:
    import dataclasses

    engine = engine_for(bench_rig, reading=np.random.default_rng(3).uniform(-1, 1, (2, 9, 3)))
    engine.settings = dataclasses.replace(engine.settings, alpha=0.5)
    ours, _ = render(engine, 'multi_arrows')
    centre = taxel_pixels(0)[4]
    np.testing.assert_allclose(px(ours, centre), [(BG + c) / 2 for c in LEFT], atol=1.0)
    # the naive way: every primitive on a full-frame copy, one addWeighted over the whole frame
    view, _ = engine.frame_view('front', 640, 480, 0)
    layer = RENDERERS['multi_arrows'](engine.cameras['front'].canvas, view, engine._render_settings)[0]
    frame = np.full((480, 640, 3), BG, np.uint8)
    full = frame.copy()
    for _, ops in layer.groups:
        for op in ops:
            draw_op(full, op)
    naive = cv2.addWeighted(full, 0.5, frame, 0.5, 0.0)
    assert np.abs(ours.astype(int) - naive.astype(int)).max() <= 1


@pytest.mark.parametrize(('encoding', 'shape', 'dtype'), [
    ('bgr8', (480, 640, 3), np.uint8), ('rgba8', (480, 640, 4), np.uint8), ('bgra8', (480, 640, 4), np.uint8),
    ('mono8', (480, 640), np.uint8), ('mono16', (480, 640), np.uint16),
])
def test_encodings_keep_shape_dtype_and_convert_colours(bench_rig, encoding: str, shape, dtype) -> None:
    engine = engine_for(bench_rig, reading=np.zeros((2, 9, 3)))
    img, status = render(engine, 'position_only', encoding, shape, dtype, fill=0)
    assert status.drawn and img.shape == shape and img.dtype == dtype
    want = np.array(encode_color(LEFT, encoding))
    got = img[int(round(taxel_pixels(0)[4][1])), int(round(taxel_pixels(0)[4][0]))]
    np.testing.assert_allclose(np.atleast_1d(got).astype(float), want, atol=2 * (257 if dtype == np.uint16 else 1))
    if encoding == 'bgr8':
        assert tuple(want) == (255.0, 200.0, 0.0)
    if encoding == 'mono16':
        assert want[0] == round(0.299 * 0 + 0.587 * 200 + 0.114 * 255) * 257


def test_unsupported_encoding_passes_unchanged(bench_rig) -> None:
    engine = engine_for(bench_rig, reading=np.zeros((2, 9, 3)))
    img, status = render(engine, 'multi_arrows', '32FC1', (480, 640), np.float32, fill=1.5)
    assert not status.drawn and "'32FC1' is not drawn on" in status.reason and (img == 1.5).all()


def test_nothing_is_drawn_outside_the_image(write_rig) -> None:
    cams = '''cameras:
  - {name: front, image_topic: /f/image_raw, parent: base, xyz: [0, 0, 0], rpy: [-1.5707963267948966, 0, -1.5707963267948966],
     intrinsics: {width: 640, height: 480, K: [500, 0, 636, 0, 520, 476, 0, 0, 1]}}
'''
    engine = engine_for(write_rig(cameras=cams), reading=np.ones((2, 9, 3)))
    img, status = render(engine, 'multi_arrows')
    view, _ = engine.frame_view('front', 640, 480, 0)
    assert status.drawn and (view.taxel_uv[0, :, 0] > 640).any()  # part of the pad is off the image
    assert (img != BG).any()
    for x0, y0, x1, y1 in layer_boxes(engine, 'multi_arrows'):
        assert 0 <= x0 < x1 <= 640 and 0 <= y0 < y1 <= 480


def test_overlapping_markers_are_filled_not_cancelled(write_rig) -> None:
    edge_on = bench_rig_text().split('cameras:')[0].split('sensor:')[1]
    edge_on = 'sensor:' + edge_on.replace('link: thumb, xyz: [0, 0, 0], rpy: [0, -1.5707963267948966, 0]', 'link: thumb, xyz: [0, 0, 0], rpy: [0, 0, 0]')
    engine = engine_for(write_rig(sensor=edge_on), reading=np.zeros((2, 9, 3)))
    img, _ = render(engine, 'position_only')
    view, _ = engine.frame_view('front', 640, 480, 0)
    radius = Style.for_size(640, 480).marker_radius
    assert view.crowded(radius).tolist() == [False, True]  # the thumb pad is seen edge-on: taxels 1.3 px apart
    lo, hi = view.taxel_uv[1].min(axis=0), view.taxel_uv[1].max(axis=0)
    core = img[int(lo[1]) + 1 : int(hi[1]), int(lo[0]) + 1 : int(hi[0])].reshape(-1, 3).astype(int)
    assert (np.abs(core - RIGHT).sum(axis=1) < 30).all()  # no even-odd holes between overlapping discs


def test_line_widths_scale_with_the_image() -> None:
    small, vga, hd = Style.for_size(224, 224), Style.for_size(640, 480), Style.for_size(1920, 1080)
    assert small.thickness == vga.thickness == 1 and hd.thickness == 2
    assert small.marker_radius < vga.marker_radius < hd.marker_radius
    assert small.head < vga.head < hd.head


def test_tac_view_colours_by_normalized_z() -> None:
    tac = TacView(GRID, ['left', 'right'], [LEFT, RIGHT])
    readings = np.zeros((2, 9, 3))
    readings[1, :, 2] = 1.0
    img = tac.render(readings)
    assert img.shape == (240, 480, 3) and img.dtype == np.uint8
    for p, want in ((0, z_color(0.0)), (1, z_color(1.0))):
        u, v = tac.centres[4] + [p * 240, 0]
        assert np.abs(img[int(v), int(u)].astype(int) - want).sum() < 10
    assert z_color(0.0) == (0, 255, 0) and z_color(1.0) == (255, 0, 0) and z_color(-2.0) == (255, 0, 0)
    grey = tac.render(None)
    u, v = tac.centres[4]
    assert np.abs(grey[int(v), int(u)].astype(int) - 110).max() < 10


def test_avg_arrow_draws_the_pad_mean_from_the_centre_with_a_dark_rim(bench_rig) -> None:
    reading = np.zeros((2, 9, 3))
    reading[0, :, 1] = np.linspace(0.0, 1.0, 9)  # mean 0.5 along pad y = base +y = -u: 0.01 m, 10 px to the left
    engine = engine_for(bench_rig, reading=reading)
    img, status = render(engine, 'avg_arrow')
    view, _ = engine.frame_view('front', 640, 480, 0)
    centre, tip = view.centre_uv[0], view.centre_tip_uv[0]
    assert status.drawn and tip[0] < centre[0] - 9 and abs(tip[1] - centre[1]) < 1e-6
    shaft = (0.6 * centre + 0.4 * tip).round().astype(int)  # between the markers, before the head
    assert np.abs(img[shaft[1], shaft[0]].astype(int) - LEFT).sum() < 60
    for side in (-3, 3):  # beside the 2 px shaft: the dark outline, then the untouched frame
        assert img[shaft[1] + side, shaft[0]].max() < BG * 0.75
        assert (img[shaft[1] + 2 * side, shaft[0]] == BG).all()
    # the right pad reads zero: around it, exactly what position_only draws (markers, no arrow)
    markers, _ = render(engine, 'position_only')
    u, v = view.centre_uv[1].round().astype(int)
    assert (img[v - 30 : v + 30, u - 30 : u + 30] == markers[v - 30 : v + 30, u - 30 : u + 30]).all()


def test_glyph_vertices_match_the_per_taxel_formulas() -> None:
    from vt_overlay.canvas import ONE, unit_ring
    from vt_overlay.renderers.glyphs import markers_and_arrows

    rng = np.random.default_rng(5)
    tails = rng.uniform(50, 400, (2, 9, 2))
    tips = tails + rng.normal(0, 15, tails.shape)
    tips[0, 0] = tails[0, 0]  # a zero reading: the arrow collapses onto its tail
    head = 6.0
    glyphs = markers_and_arrows(np.concatenate([tails, tips], axis=-1), np.array([2.5, 1.0]), head)
    for p, radius in ((0, 2.5), (1, 1.0)):
        for i in range(9):
            t, q = tails[p, i], tips[p, i]
            disc = t + radius * unit_ring(glyphs.discs.shape[2])
            np.testing.assert_allclose(glyphs.discs[p, i] / ONE, disc, atol=1 / ONE)
            d = q - t
            length = np.hypot(*d)
            back = d * min(0.4, head / length) if length else np.zeros(2)
            perp = np.array([-back[1], back[0]])
            want = [t, q, q - back + 0.5 * perp, q - back - 0.5 * perp, q]  # tip, then both wings
            np.testing.assert_allclose(glyphs.arrows[p, i] / ONE, want, atol=1 / ONE)


def test_markers_closer_than_a_pixel_gap_but_not_overlapping_fill_in_one_call(write_rig) -> None:
    """Taxels 2.1 px apart get the smallest markers (0.75 px), 0.6 px apart: one fillPoly, nothing cancelled."""
    sensor = bench_rig_text().split('cameras:')[0].split('sensor:')[1].replace('pitch: 0.01', 'pitch: 0.0021')
    engine = engine_for(write_rig(sensor='sensor:' + sensor), reading=np.zeros((2, 9, 3)))
    view, _ = engine.frame_view('front', 640, 480, 0)
    radii = view.marker_radii(Style.for_size(640, 480).marker_radius)
    assert np.allclose(radii, MIN_MARKER_PX) and (view.spacing() < 2 * MIN_MARKER_PX + 1.0).all()
    assert view.disc_batches(radii) == [None, None]  # no two discs overlap: one call per pad
    img, _ = render(engine, 'position_only')
    for pad, colour in ((0, LEFT), (1, RIGHT)):
        for uv in view.taxel_uv[pad]:
            got = px(img, uv)
            assert np.abs(got - colour).sum() < np.abs(got - BG).sum(), (pad, uv, got)  # nearer the pad colour


def test_strokes_are_wider_on_larger_images(write_rig) -> None:
    """The same arrow on 640x480 and on 1920x1440 (same field of view): about 3x the shaft width."""
    widths = []
    for scale in (1, 3):
        cams = f'''cameras:
  - {{name: front, image_topic: /f/image_raw, parent: base, xyz: [0, 0, 0], rpy: [-1.5707963267948966, 0, -1.5707963267948966],
     intrinsics: {{width: {640 * scale}, height: {480 * scale}, K: [{500 * scale}, 0, {320 * scale}, 0, {500 * scale}, {240 * scale}, 0, 0, 1]}}}}
'''
        reading = np.zeros((2, 9, 3))
        reading[0, 4, 1] = 1.0  # one arrow, horizontal in the image
        engine = engine_for(write_rig(f'rig{scale}.yaml', cameras=cams), reading=reading)
        img, _ = render(engine, 'multi_arrows', shape=(480 * scale, 640 * scale, 3))
        view, _ = engine.frame_view('front', 640 * scale, 480 * scale, 0)
        tail, tip = view.taxel_uv[0, 4], view.tip_uv[0, 4]
        u = int(round(0.4 * tail[0] + 0.6 * tip[0]))  # on the shaft, clear of markers and head
        column = img[:, u].astype(int)
        widths.append(int((np.abs(column - LEFT).sum(axis=1) < 200).sum()))
    assert widths[0] >= 1 and widths[1] >= 2 * widths[0]
