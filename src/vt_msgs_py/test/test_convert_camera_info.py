"""CameraInfo <-> CameraIntrinsics, resolution scaling, binning/ROI and validation."""

from __future__ import annotations

import array
from types import SimpleNamespace

import cv2
import numpy as np
import pytest

from vt_msgs_py.convert import (
    CameraIntrinsics,
    camera_info_to_intrinsics,
    intrinsics_to_camera_info,
    stamp_to_ns,
)
from vt_msgs_py.errors import ConversionError
from vt_msgs_py.typestore import deserialize, serialize

K = np.array([[616.8, 0.0, 321.8], [0.0, 616.6, 239.9], [0.0, 0.0, 1.0]])
D = np.array([0.1, -0.2, 0.001, 0.002, 0.03])


def _intrinsics(**overrides) -> CameraIntrinsics:
    values = dict(width=640, height=480, K=K, D=D, distortion_model='plumb_bob', frame_id='external_optical')
    values.update(overrides)
    return CameraIntrinsics(**values)


def _info(**overrides):
    """A CameraInfo as a driver publishes it (built from the dataclass, then fields overridden)."""
    msg = intrinsics_to_camera_info(_intrinsics())
    for name, value in overrides.items():
        setattr(msg, name, value)
    return msg


def test_camera_info_fields_for_a_monocular_camera() -> None:
    msg = intrinsics_to_camera_info(_intrinsics(), stamp_ns=7_000_000_005)
    assert (msg.width, msg.height, msg.distortion_model) == (640, 480, 'plumb_bob')
    assert msg.header.frame_id == 'external_optical'
    assert stamp_to_ns(msg.header.stamp) == 7_000_000_005
    assert np.array_equal(msg.k, K.ravel())
    assert np.array_equal(msg.d, D)
    assert np.array_equal(msg.r, np.eye(3).ravel())
    assert np.array_equal(np.asarray(msg.p).reshape(3, 4), np.hstack([K, np.zeros((3, 1))]))
    assert (msg.binning_x, msg.binning_y, msg.roi.width, msg.roi.height) == (0, 0, 0, 0)


def test_round_trip_through_cdr() -> None:
    original = _intrinsics()
    back = deserialize(serialize(intrinsics_to_camera_info(original)), 'sensor_msgs/msg/CameraInfo')
    result = camera_info_to_intrinsics(back)
    assert result == original
    assert (result.fx, result.fy, result.cx, result.cy) == (616.8, 616.6, 321.8, 239.9)


def test_rclpy_like_camera_info() -> None:
    # rclpy holds float64[9] as a numpy array and float64[] as array.array('d')
    msg = SimpleNamespace(
        header=SimpleNamespace(stamp=SimpleNamespace(sec=0, nanosec=0), frame_id='cam'),
        width=640,
        height=480,
        distortion_model='plumb_bob',
        d=array.array('d', D.tolist()),
        k=K.ravel().copy(),
        r=np.eye(3).ravel(),
        p=np.zeros(12),
        binning_x=0,
        binning_y=0,
        roi=SimpleNamespace(x_offset=0, y_offset=0, width=0, height=0, do_rectify=False),
    )
    result = camera_info_to_intrinsics(msg)
    assert np.array_equal(result.K, K)
    assert np.array_equal(result.D, D)
    assert result.frame_id == 'cam'


@pytest.mark.parametrize(('model', 'n'), [('plumb_bob', 5), ('rational_polynomial', 8), ('equidistant', 4)])
def test_each_distortion_model_with_its_coefficient_count(model: str, n: int) -> None:
    result = camera_info_to_intrinsics(_info(distortion_model=model, d=np.linspace(-0.1, 0.1, n)))
    assert result.D.shape == (n,)
    assert result.distortion_model == model


@pytest.mark.parametrize('model', ['plumb_bob', 'equidistant', ''])
def test_empty_distortion_means_none(model: str) -> None:
    assert camera_info_to_intrinsics(_info(distortion_model=model, d=np.zeros(0))).D.size == 0


def test_intrinsics_are_immutable_and_hashable() -> None:
    a, b = _intrinsics(), _intrinsics()
    assert a == b and hash(a) == hash(b)
    assert a != _intrinsics(frame_id='other')
    with pytest.raises(ValueError, match='read-only'):
        a.K[0, 0] = 1.0
    with pytest.raises(AttributeError):
        a.width = 10  # type: ignore[misc]


def test_intrinsics_copy_their_input() -> None:
    k = K.copy()
    intr = _intrinsics(K=k)
    k[0, 0] = 1.0
    assert intr.fx == 616.8


# ---- scaling ------------------------------------------------------------------------------------------


def test_scaled_follows_the_pixel_centre_mapping_of_a_resize() -> None:
    half = _intrinsics().scaled(320, 240)
    assert (half.width, half.height) == (320, 240)
    assert half.fx == pytest.approx(616.8 / 2)
    assert half.fy == pytest.approx(616.6 / 2)
    assert half.cx == pytest.approx((321.8 + 0.5) / 2 - 0.5)
    assert half.cy == pytest.approx((239.9 + 0.5) / 2 - 0.5)
    assert np.array_equal(half.D, D)
    back = half.scaled(640, 480)
    assert np.allclose(back.K, K)


def test_scaled_projection_lands_where_cv2_resize_puts_the_point() -> None:
    # Render a smooth blob at the projection of a 3-D point, downsample it with cv2.resize (INTER_AREA,
    # factor 2), and check the blob's centroid against the projection through the scaled intrinsics.
    intr = _intrinsics(D=np.zeros(0))
    point = np.array([0.031, -0.017, 0.6])  # metres, camera optical frame

    def project(k: np.ndarray) -> np.ndarray:
        uvw = k @ point
        return uvw[:2] / uvw[2]

    u, v = project(intr.K)
    ys, xs = np.mgrid[0:480, 0:640]
    blob = np.exp(-((xs - u) ** 2 + (ys - v) ** 2) / (2 * 3.0**2))
    small = cv2.resize(blob, (320, 240), interpolation=cv2.INTER_AREA)
    sy, sx = np.mgrid[0:240, 0:320]
    centroid = np.array([(small * sx).sum(), (small * sy).sum()]) / small.sum()
    predicted = project(intr.scaled(320, 240).K)
    assert np.abs(centroid - predicted).max() < 0.01
    # image_proc's plain multiplication would be 0.25 px off here
    assert np.abs(centroid - np.array([u, v]) / 2).min() > 0.2


def test_scaled_anisotropic() -> None:
    wide = _intrinsics().scaled(1280, 240)
    assert wide.fx == pytest.approx(616.8 * 2)
    assert wide.fy == pytest.approx(616.6 / 2)


@pytest.mark.parametrize(
    ('w', 'h', 'bad'), [(0, 240, 'width 0'), (320, -1, 'height -1'), (320.0, 240, 'width 320.0')]
)
def test_scaled_refuses_bad_sizes(w: object, h: object, bad: str) -> None:
    with pytest.raises(ConversionError, match=rf'scaled\(\): {bad} is not a positive integer'):
        _intrinsics().scaled(w, h)  # type: ignore[arg-type]


# ---- binning and ROI ------------------------------------------------------------------------------------


def test_binning_halves_the_model() -> None:
    result = camera_info_to_intrinsics(_info(binning_x=2, binning_y=2))
    assert (result.width, result.height) == (320, 240)
    assert result.fx == pytest.approx(616.8 / 2)
    assert result.cx == pytest.approx(321.8 / 2)


def test_roi_moves_the_principal_point() -> None:
    roi = SimpleNamespace(x_offset=100, y_offset=40, width=320, height=200, do_rectify=False)
    result = camera_info_to_intrinsics(_info(roi=roi))
    assert (result.width, result.height) == (320, 200)
    assert result.cx == pytest.approx(221.8)
    assert result.cy == pytest.approx(199.9)
    assert result.fx == 616.8


def test_roi_outside_the_sensor() -> None:
    roi = SimpleNamespace(x_offset=400, y_offset=0, width=320, height=200, do_rectify=False)
    with pytest.raises(
        ConversionError, match=r'CameraInfo\.roi: offset \(400, 0\) size 320x200 does not fit in 640x480'
    ):
        camera_info_to_intrinsics(_info(roi=roi))


# ---- validation: each error names the CameraInfo field --------------------------------------------------


@pytest.mark.parametrize(
    ('overrides', 'pattern'),
    [
        (
            {'k': np.zeros(9)},
            r'CameraInfo\.k: fx=0\.0, fy=0\.0 must both be > 0 \(all zeros: the camera is not calibrated\)',
        ),
        ({'k': np.array([-1.0, 0, 320, 0, 500, 240, 0, 0, 1])}, r'CameraInfo\.k: fx=-1\.0'),
        ({'k': np.array([500.0, 0, np.nan, 0, 500, 240, 0, 0, 1])}, r'CameraInfo\.k: non-finite values'),
        ({'k': np.array([500.0, 0, 320, 0, 500, 240, 0, 0, 0])}, r'CameraInfo\.k: .* not upper triangular'),
        ({'d': np.zeros(4)}, r"CameraInfo\.d: 4 coefficients, but 'plumb_bob' has 5"),
        ({'d': np.array([0.1, np.inf, 0, 0, 0])}, r'CameraInfo\.d: non-finite values'),
        (
            {'distortion_model': 'rational_polynomial'},
            r"CameraInfo\.d: 5 coefficients, but 'rational_polynomial' has 8",
        ),
        ({'distortion_model': 'fisheye'}, r"CameraInfo\.distortion_model: 'fisheye' is not supported"),
        ({'width': 0}, r'CameraInfo\.width: 0 is not a positive integer'),
        ({'height': 0}, r'CameraInfo\.height: 0 is not a positive integer'),
    ],
)
def test_invalid_camera_info_names_the_field(overrides: dict, pattern: str) -> None:
    with pytest.raises(ConversionError, match=pattern):
        camera_info_to_intrinsics(_info(**overrides))


def test_direct_construction_validates_too() -> None:
    with pytest.raises(ConversionError, match=r'CameraIntrinsics\.K: shape \(2, 2\), expected 3x3'):
        _intrinsics(K=np.eye(2))
    with pytest.raises(ConversionError, match=r'CameraIntrinsics\.D: shape \(1, 5\), expected a 1-D'):
        _intrinsics(D=D[None, :])
    with pytest.raises(ConversionError, match=r'CameraIntrinsics\.frame_id: 3 is not a str'):
        _intrinsics(frame_id=3)
