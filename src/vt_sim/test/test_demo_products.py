"""The contact sheet's crop: around the pads, with the binbars' boxes, the tile's aspect, inside the image."""

from __future__ import annotations

import numpy as np
import pytest

from vt_sim.demo_products import crop_box, label_tile


@pytest.mark.parametrize(('centres', 'extra'), [
    ([[600.0, 440.0], [690.0, 460.0]], []),
    ([[600.0, 440.0], [690.0, 460.0]], [(790.0, 400.0, 815.0, 595.0)]),
    ([[20.0, 900.0], [110.0, 950.0]], []),  # at the image's corner: shifted inside, not cut
    ([[100.0, 100.0], [1200.0, 900.0]], []),  # larger than the image: the largest box of that aspect
])
def test_crop_box_holds_the_pads_and_extras_at_the_aspect_inside_the_image(centres, extra) -> None:
    centres = np.array(centres)
    x0, y0, x1, y1 = crop_box(centres, extra, 1280, 960, 4 / 3)
    assert 0 <= x0 < x1 <= 1280 and 0 <= y0 < y1 <= 960
    assert (x1 - x0) / (y1 - y0) == pytest.approx(4 / 3, abs=0.01)
    if x1 - x0 < 1280:
        for u, v in centres:
            assert x0 <= u <= x1 and y0 <= v <= y1
        for bx0, by0, bx1, by1 in extra:
            assert x0 <= bx0 and bx1 <= x1 and y0 <= by0 and by1 <= y1


def test_a_label_is_a_band_above_the_tile() -> None:
    tile = np.zeros((360, 480, 3), np.uint8)
    out = label_tile(tile, 'avg_arrow')
    assert out.shape == (390, 480, 3)
    assert np.array_equal(out[30:], tile) and out[:30].max() == 255  # white text on the band only
