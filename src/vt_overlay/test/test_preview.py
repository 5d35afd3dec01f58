"""Contact-sheet samples: which frames are picked, the zoom box, and the sheet's layout."""

from __future__ import annotations

import numpy as np

from vt_overlay.contact_sheet import GAP, LABEL_HEIGHT, contact_sheet
from vt_overlay.preview import MIN_CROP, THUMB_WIDTH, ZOOM_SIDE, PreviewPicker, crop_box, make_preview


def test_each_slot_keeps_its_frame_of_strongest_contact() -> None:
    picker = PreviewPicker(samples=3, count=30)  # slots of 10 frames
    contact = [0.0] * 30
    contact[14], contact[17] = 0.4, 0.9  # slot 1: the stronger one wins, whenever it comes
    contact[21] = 0.2  # slot 2
    for index, strength in enumerate(contact):
        slot = picker.offer(index, strength)
        if slot is not None:
            picker.keep(slot, 'v', make_preview(np.full((48, 64, 3), index, np.uint8), index, None))
    picked = [int(p.stamp_ns) for p in picker.previews()['v']]
    assert picked[1:] == [17, 21]
    assert picked[0] in (4, 5)  # no contact in slot 0: the frame nearest its middle


def test_fewer_frames_than_samples() -> None:
    picker = PreviewPicker(samples=4, count=2)
    assert [picker.offer(i, 0.0) for i in range(2)] == [0, 1]


def test_crop_box_holds_the_points_inside_the_image() -> None:
    uv = np.array([[[100.0, 50.0], [130.0, 90.0], [5000.0, 5000.0]]])  # the last point is far off the image
    ok = np.array([[True, True, True]])
    x0, y0, x1, y1 = crop_box(uv, ok, 640, 480)
    assert 0 <= x0 < 100 and 130 < x1 <= 640 and 0 <= y0 < 50 and 90 < y1 <= 480
    assert x1 - x0 >= MIN_CROP and y1 - y0 >= MIN_CROP
    assert crop_box(uv, np.zeros_like(ok), 640, 480) is None
    x0, y0, x1, y1 = crop_box(np.array([[[1.0, 1.0], [639.0, 2.0]]]), np.ones((1, 2), bool), 640, 480)
    assert (x0, x1) == (0, 640) and y0 == 0  # clipped to the image, not shifted out of it


def test_zoom_magnifies_the_box() -> None:
    rgb = np.zeros((480, 640, 3), np.uint8)
    rgb[200:210, 300:310] = 255
    preview = make_preview(rgb, 7, (280, 180, 340, 240))  # 60 x 60 px -> 240 x 240: x4
    assert preview.thumb.shape == (240, THUMB_WIDTH, 3) and preview.zoom.shape == (ZOOM_SIDE, ZOOM_SIDE, 3)
    assert preview.zoom_factor == ZOOM_SIDE / 60
    assert preview.zoom[(205 - 180) * 4, (305 - 280) * 4].min() > 200  # the white square, magnified
    assert preview.zoom[10, 10].max() == 0


def test_sheet_rows_columns_and_labels() -> None:
    rgb = np.full((480, 640, 3), 90, np.uint8)
    samples = [make_preview(rgb, t * 1_000_000_000, (0, 0, 100, 100)) for t in (1, 2)]
    sheet = contact_sheet({'multi_arrows': samples, 'none': samples}, start_ns=0)
    assert sheet.shape == (2 * (LABEL_HEIGHT + ZOOM_SIDE), 2 * (THUMB_WIDTH + GAP + ZOOM_SIDE) + GAP, 3)
    strip = sheet[:LABEL_HEIGHT]
    assert (strip > 200).sum() > 200  # the variant name and the sample times are written (light on dark)
    assert (sheet[LABEL_HEIGHT + 10, 10] == 90).all()  # the first sample's full view below its label
