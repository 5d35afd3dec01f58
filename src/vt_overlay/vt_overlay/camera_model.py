"""Pinhole camera with lens distortion applied to projected points (not to images).

The overlay never undistorts an image: the camera image is drawn on as it came, so the 3-D
points are pushed through the same distortion the lens applied (OpenCV's models, the ones ROS
CameraInfo names: ``plumb_bob``, ``rational_polynomial``, ``equidistant``). The projection is a
vectorised numpy equivalent of ``cv2.projectPoints`` (checked against it in the tests), because
the OpenCV call costs more in argument conversion than the arithmetic for 18 points.

Points at or behind the camera plane are culled, and so are points far outside the calibrated
field of view, where the distortion polynomial folds back into the image.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import cv2
import numpy as np

from vt_msgs_py.errors import ConfigError
from vt_overlay.kernels import project_points

_COEFFS = {'plumb_bob': 5, 'rational_polynomial': 8, 'equidistant': 4}
#: Closest depth a point may have and still be drawn, metres (the camera plane itself projects to infinity).
MIN_DEPTH_M = 1e-3
#: projected coordinates are clamped to +-MAX_PIXEL (a point almost on the camera plane projects to infinity)
MAX_PIXEL = 1e5


#: the projection kernel's "no readings"
_NO_READINGS = np.zeros((0, 0, 3))


@dataclasses.dataclass(frozen=True, eq=False)
class CameraModel:
    """Intrinsics of the image being drawn on.

    :param width: image width, pixels.
    :param height: image height, pixels.
    :param K: 3x3 intrinsic matrix, pixels.
    :param D: distortion coefficients in OpenCV order for ``distortion_model``.
    :param distortion_model: ``plumb_bob``, ``rational_polynomial``, ``equidistant`` or ``''``/``none``.
    """

    width: int
    height: int
    K: np.ndarray
    D: np.ndarray
    distortion_model: str = 'plumb_bob'
    #: largest normalized radius^2 (x/z)^2 + (y/z)^2 that is still inside the calibrated view (x2.25 margin).
    max_r2: float = math.inf

    @classmethod
    def create(cls, width: int, height: int, K: Any, D: Any = (), distortion_model: str = 'plumb_bob') -> CameraModel:  # noqa: N803
        """Validate and build; computes the field-of-view limit used for culling.

        :raises ConfigError: for an unknown distortion model or a wrong number of coefficients.
        """
        k = np.array(K, dtype=float).reshape(3, 3)
        d = np.array(D, dtype=float).reshape(-1)
        model = (distortion_model or 'none').lower()
        if model in ('none', ''):
            model, d = 'none', np.zeros(0)
        if model not in _COEFFS and model != 'none':
            raise ConfigError('camera intrinsics', 'distortion_model', f'{distortion_model!r} is not supported')
        if model != 'none':
            n = _COEFFS[model]
            if len(d) > n and not (model == 'plumb_bob' and len(d) in (8, 12, 14) and not d[5:].any()):
                raise ConfigError('camera intrinsics', 'D', f'{len(d)} coefficients for {model!r}, at most {n}')
            d = np.concatenate([d[:n], np.zeros(max(0, n - len(d)))])
            if not d.any():
                model, d = 'none', np.zeros(0)
        if not (np.isfinite(k).all() and k[0, 0] > 0 and k[1, 1] > 0 and width > 0 and height > 0):
            raise ConfigError('camera intrinsics', 'K', f'fx, fy and the size must be positive, got {k.tolist()}')
        max_r2 = math.inf
        if model != 'none':
            corners = np.array([[0, 0], [width, 0], [0, height], [width, height]], dtype=np.float64).reshape(-1, 1, 2)
            if model == 'equidistant':
                norm = cv2.fisheye.undistortPoints(corners, k, d)
            else:
                norm = cv2.undistortPoints(corners, k, d)
            max_r2 = float((norm.reshape(-1, 2) ** 2).sum(axis=1).max()) * 2.25
        return cls(int(width), int(height), k, d, model, max_r2)

    @classmethod
    def from_intrinsics(cls, intrinsics: Any) -> CameraModel:
        """From anything with ``width, height, K, D, distortion_model`` (CameraIntrinsics, RigIntrinsics)."""
        return cls.create(intrinsics.width, intrinsics.height, intrinsics.K, intrinsics.D, intrinsics.distortion_model)

    def for_resolution(self, width: int, height: int) -> CameraModel:
        """The same camera for an image resized to ``width`` x ``height`` (K scaled, D unchanged).

        Pixel centres follow OpenCV's resize (``x_dst = (x_src + 0.5) * s - 0.5``), so a point
        lands where it does in a ``cv2.resize`` of the calibrated image.
        """
        if (width, height) == (self.width, self.height):
            return self
        sx, sy = width / self.width, height / self.height
        k = self.K.copy()
        k[0, 0] *= sx
        k[0, 1] *= sx
        k[0, 2] = (k[0, 2] + 0.5) * sx - 0.5
        k[1, 1] *= sy
        k[1, 2] = (k[1, 2] + 0.5) * sy - 0.5
        return dataclasses.replace(self, width=int(width), height=int(height), K=k)

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Project (N, 3) points in the camera optical frame (metres) to (N, 2) pixels.

        Extra columns (a homogeneous 1) are ignored.

        :return: ``(uv, valid)``; ``valid`` is False for points at or behind the camera plane or
            outside the calibrated field of view (their ``uv`` is meaningless, but finite).
        """
        z = points[:, 2]
        valid = z > MIN_DEPTH_M
        inv_z = 1.0 / np.where(valid, z, 1.0)
        k = self.K
        if self.distortion_model == 'none':
            # pinhole: K @ X, then divide by depth (3 numpy calls for every point of every pad)
            uv = np.matmul(points[:, :3], k[:2].T)
            uv *= inv_z[:, None]
            return uv, valid
        x = points[:, 0] * inv_z
        y = points[:, 1] * inv_z
        model, d = self.distortion_model, self.D
        r2 = x * x + y * y
        valid &= r2 <= self.max_r2
        if model == 'equidistant':
            r = np.sqrt(r2)
            theta = np.arctan(r)
            t2 = theta * theta
            theta_d = theta * (1 + t2 * (d[0] + t2 * (d[1] + t2 * (d[2] + t2 * d[3]))))
            scale = np.where(r > 1e-12, theta_d / np.where(r > 1e-12, r, 1.0), 1.0)
            x, y = x * scale, y * scale
        else:
            k1, k2, p1, p2, k3 = d[0], d[1], d[2], d[3], d[4]
            radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
            if model == 'rational_polynomial':
                radial = radial / (1 + r2 * (d[5] + r2 * (d[6] + r2 * d[7])))
            xy2 = 2 * x * y
            x, y = (
                x * radial + p1 * xy2 + p2 * (r2 + 2 * x * x),
                y * radial + p1 * (r2 + 2 * y * y) + p2 * xy2,
            )
        uv = np.empty((len(points), 2))
        uv[:, 0] = k[0, 0] * x + k[0, 1] * y + k[0, 2]
        uv[:, 1] = k[1, 1] * y + k[1, 2]
        return uv, valid

    def project_frames(self, points: np.ndarray, cam_M_frames: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # noqa: N803
        """Project (F, M, 3) points given in F frames, with (F, 4, 4) poses of those frames in the camera.

        Same result as :meth:`project` of the transformed points; for an undistorted camera the
        intrinsics are folded into the poses first (K @ [R | t]), so transform and projection are
        one matrix product per frame.

        :return: ``(uv, valid)`` of shapes (F, M, 2) and (F, M).
        """
        uv, valid, _ = self.project_frames_checked(points, cam_M_frames)
        return uv, valid

    def project_frames_checked(self, points: np.ndarray,
                               cam_M_frames: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:  # noqa: N803
        """:meth:`project_frames` plus whether every point is valid (the per-frame path: no extra pass)."""
        if self.distortion_model != 'none':
            cam = np.matmul(points, cam_M_frames[:, :3, :3].transpose(0, 2, 1)) + cam_M_frames[:, None, :3, 3]
            uv, valid = self.project(cam.reshape(-1, 3))
            return uv.reshape(*points.shape[:-1], 2), valid.reshape(points.shape[:-1]), bool(valid.all())
        return self.project_projective(points, np.matmul(self.K, cam_M_frames[:, :3, :]))

    @staticmethod
    def project_projective(points: np.ndarray, km: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
        """Undistorted projection of (F, M, 3) points with (F, 3, 4) matrices ``K @ cam_M_frame[:3]``.

        The compiled kernel the overlay's per-frame path uses (:func:`vt_overlay.kernels.project_points`,
        with no readings): points at or behind the camera plane are culled (``valid`` False), and
        coordinates stay within +-:data:`MAX_PIXEL`.

        :return: ``(uv, valid, all_valid)``: (F, M, 2) pixels, (F, M), and whether every point is valid.
        """
        # fresh C-contiguous float64 copies: the argument types warm_up() compiled (callers pass views)
        pts = np.array(points, dtype=np.float64, order='C')
        return project_points(pts, np.zeros((pts.shape[1], 0)), _NO_READINGS, np.array(km, dtype=np.float64, order='C'),
                              MIN_DEPTH_M, MAX_PIXEL)

    def project_cv2(self, points: np.ndarray) -> np.ndarray:
        """The same projection through ``cv2.projectPoints`` (reference for tests; no culling)."""
        rvec = tvec = np.zeros(3)
        pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 1, 3)
        if self.distortion_model == 'equidistant':
            out, _ = cv2.fisheye.projectPoints(pts, rvec, tvec, self.K, self.D)
        else:
            out, _ = cv2.projectPoints(pts, rvec, tvec, self.K, self.D if len(self.D) else np.zeros(5))
        return out.reshape(-1, 2)
