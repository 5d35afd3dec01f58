"""``sensor_msgs/CameraInfo`` <-> :class:`CameraIntrinsics`, the pinhole model the overlay projects with.

Only the raw-image model is kept: K and D for the image as published (binning and ROI already
applied, as image_geometry's ``PinholeCameraModel`` does), so a projection needs nothing else.
R and P describe stereo rectification, which the overlay never uses; on the way out they are
written as identity and ``[K|0]``, what a monocular calibration produces.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from vt_msgs_py.convert.stamps import make_header
from vt_msgs_py.errors import ConversionError
from vt_msgs_py.typestore import msg_class

# distortion_model -> number of coefficients in D (sensor_msgs/distortion_models.hpp)
DISTORTION_MODELS: dict[str, int] = {'plumb_bob': 5, 'rational_polynomial': 8, 'equidistant': 4}


def intrinsics_problem(
    width: Any, height: Any, k: np.ndarray, d: np.ndarray, distortion_model: Any
) -> tuple[str, str] | None:
    """Return ``(attribute, problem)`` for the first invalid value, or None when all are valid.

    Shared by the message, YAML and dataclass paths so that each can name the field in its own
    vocabulary (``CameraInfo.k``, ``camera_matrix.data``, ``CameraIntrinsics.K``).

    :param k: intrinsic matrix K as given (any shape; 3x3 is required).
    :param d: distortion coefficients D as given (1-D is required).
    """
    for attr, value in (('width', width), ('height', height)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value <= 0:
            return attr, f'{value!r} is not a positive integer number of pixels'
    if k.shape != (3, 3):
        return 'K', f'shape {k.shape}, expected 3x3 (9 values)'
    if not np.isfinite(k).all():
        return 'K', f'non-finite values in {k.ravel().tolist()}'
    if not (k[0, 0] > 0 and k[1, 1] > 0):
        hint = ' (all zeros: the camera is not calibrated)' if not k.any() else ''
        return 'K', f'fx={float(k[0, 0])}, fy={float(k[1, 1])} must both be > 0{hint}'
    if k[1, 0] != 0 or k[2, 0] != 0 or k[2, 1] != 0 or k[2, 2] != 1:
        return 'K', f'{k.ravel().tolist()} is not upper triangular with K[2][2] = 1'
    if d.ndim != 1:
        return 'D', f'shape {d.shape}, expected a 1-D list of coefficients'
    if not np.isfinite(d).all():
        return 'D', f'non-finite values in {d.tolist()}'
    if not isinstance(distortion_model, str):
        return 'distortion_model', f'{distortion_model!r} is not a str'
    if d.size == 0 and distortion_model in ('', *DISTORTION_MODELS):
        return None
    expected = DISTORTION_MODELS.get(distortion_model)
    if expected is None:
        known = ', '.join(DISTORTION_MODELS)
        return 'distortion_model', f'{distortion_model!r} is not supported ({known}; or empty D)'
    if d.size != expected:
        return 'D', f'{d.size} coefficients, but {distortion_model!r} has {expected} (or 0 for none)'
    return None


@dataclass(frozen=True, eq=False)
class CameraIntrinsics:
    """Pinhole intrinsics of one camera stream; immutable (its arrays are read-only) and hashable."""

    # image size in pixels, for the image these intrinsics project into
    width: int
    height: int
    # 3x3 intrinsic matrix [[fx, s, cx], [0, fy, cy], [0, 0, 1]], pixels
    K: np.ndarray
    # distortion coefficients in OpenCV's order for distortion_model; empty = no distortion
    D: np.ndarray
    # 'plumb_bob', 'rational_polynomial' or 'equidistant' ('' allowed with empty D)
    distortion_model: str = 'plumb_bob'
    # the optical frame the intrinsics belong to (z forward, x right, y down)
    frame_id: str = ''

    def __post_init__(self) -> None:
        k = np.array(self.K, dtype=np.float64)
        d = np.array(self.D, dtype=np.float64)
        if k.size == 9:
            k = k.reshape(3, 3)
        problem = intrinsics_problem(self.width, self.height, k, d, self.distortion_model)
        if problem is not None:
            raise ConversionError(f'CameraIntrinsics.{problem[0]}: {problem[1]}')
        if not isinstance(self.frame_id, str):
            raise ConversionError(f'CameraIntrinsics.frame_id: {self.frame_id!r} is not a str')
        k.flags.writeable = False
        d.flags.writeable = False
        object.__setattr__(self, 'width', int(self.width))
        object.__setattr__(self, 'height', int(self.height))
        object.__setattr__(self, 'K', k)
        object.__setattr__(self, 'D', d)

    @property
    def fx(self) -> float:
        """Focal length along x, pixels."""
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        """Focal length along y, pixels."""
        return float(self.K[1, 1])

    @property
    def cx(self) -> float:
        """Principal point x, pixels (pixel centres at integer coordinates)."""
        return float(self.K[0, 2])

    @property
    def cy(self) -> float:
        """Principal point y, pixels."""
        return float(self.K[1, 2])

    def scaled(self, width: int, height: int) -> CameraIntrinsics:
        """Intrinsics for the same camera resized (``cv2.resize``) to ``width`` x ``height``.

        Uses the exact pixel-centre mapping ``u' = (u + 0.5) * s - 0.5`` of a resize, so
        ``cx' = (cx + 0.5) * sx - 0.5``; image_proc's resize scales ``cx`` by ``sx`` alone, which
        differs by ``0.5 * (sx - 1)`` pixels. Focal lengths and skew scale by ``sx``/``sy``;
        D is unchanged (it acts on normalized coordinates). A different aspect ratio is
        allowed (anisotropic scaling), but a crop is not a resize and is not modelled here.

        :param width: new image width, pixels (> 0).
        :param height: new image height, pixels (> 0).
        :raises ConversionError: for a non-positive size.
        """
        for attr, value in (('width', width), ('height', height)):
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value <= 0:
                raise ConversionError(
                    f'scaled(): {attr} {value!r} is not a positive integer number of pixels'
                )
        sx, sy = width / self.width, height / self.height
        k = self.K.copy()
        k[0, :2] *= sx
        k[1, 1] *= sy
        k[0, 2] = (k[0, 2] + 0.5) * sx - 0.5
        k[1, 2] = (k[1, 2] + 0.5) * sy - 0.5
        return CameraIntrinsics(int(width), int(height), k, self.D, self.distortion_model, self.frame_id)

    def _key(self) -> tuple[Any, ...]:
        return (
            self.width,
            self.height,
            self.K.tobytes(),
            self.D.tobytes(),
            self.distortion_model,
            self.frame_id,
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, CameraIntrinsics):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())


_INFO_FIELDS = {
    'width': 'width',
    'height': 'height',
    'K': 'k',
    'D': 'd',
    'distortion_model': 'distortion_model',
}


def camera_info_to_intrinsics(msg: Any) -> CameraIntrinsics:
    """Read the raw-image pinhole model out of a CameraInfo.

    ``width``/``height``/``K`` in a CameraInfo describe the full calibrated sensor. When the
    message declares binning or a region of interest, the published image is smaller, and
    (as image_geometry does) the result describes that image: ``cx -= roi.x_offset``, then
    the x row of K and the width are divided by ``binning_x`` (the same for y).

    :param msg: a ``sensor_msgs/CameraInfo`` (typestore dataclass or rclpy object).
    :raises ConversionError: naming the CameraInfo field (``k``, ``d``, ``width``, ...) at fault.
    """
    k = np.array(msg.k, dtype=np.float64)
    k = k.reshape(3, 3) if k.size == 9 else k
    d = np.array(msg.d, dtype=np.float64)
    width, height, model = msg.width, msg.height, msg.distortion_model
    problem = intrinsics_problem(width, height, k, d, model)
    if problem is not None:
        raise ConversionError(f'CameraInfo.{_INFO_FIELDS[problem[0]]}: {problem[1]}')
    bx, by = int(msg.binning_x) or 1, int(msg.binning_y) or 1
    roi = msg.roi
    full = int(roi.x_offset) == int(roi.y_offset) == int(roi.width) == int(roi.height) == 0
    if not full or bx > 1 or by > 1:
        x0, y0 = (0, 0) if full else (int(roi.x_offset), int(roi.y_offset))
        roi_w, roi_h = (int(width), int(height)) if full else (int(roi.width), int(roi.height))
        if roi_w <= 0 or roi_h <= 0 or x0 + roi_w > width or y0 + roi_h > height:
            raise ConversionError(
                f'CameraInfo.roi: offset ({x0}, {y0}) size {roi_w}x{roi_h} does not fit in {width}x{height}'
            )
        k[0, 2] -= x0
        k[1, 2] -= y0
        k[0, :] /= bx
        k[1, :] /= by
        width, height = roi_w // bx, roi_h // by
    return CameraIntrinsics(int(width), int(height), k, d, model, str(msg.header.frame_id))


def intrinsics_to_camera_info(intrinsics: CameraIntrinsics, stamp_ns: int = 0) -> Any:
    """Build a ``sensor_msgs/msg/CameraInfo`` for a monocular camera: R = I, P = [K|0], no binning/ROI.

    :param intrinsics: the camera model; its ``frame_id`` becomes the header's.
    :param stamp_ns: integer ns; the stamp of the image this info accompanies.
    """
    p = np.zeros((3, 4), dtype=np.float64)
    p[:, :3] = intrinsics.K
    roi = msg_class('sensor_msgs/msg/RegionOfInterest')(
        x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
    )
    return msg_class('sensor_msgs/msg/CameraInfo')(
        header=make_header(stamp_ns, intrinsics.frame_id),
        height=intrinsics.height,
        width=intrinsics.width,
        distortion_model=intrinsics.distortion_model,
        d=np.array(intrinsics.D, dtype=np.float64),
        k=intrinsics.K.reshape(-1).copy(),
        r=np.eye(3, dtype=np.float64).reshape(-1),
        p=p.reshape(-1),
        binning_x=0,
        binning_y=0,
        roi=roi,
    )
