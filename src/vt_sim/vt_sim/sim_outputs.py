"""What the sim node publishes besides joint states: camera images + CameraInfo, poses as messages."""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np

from vt_msgs_py.convert import CameraIntrinsics, intrinsics_to_camera_info, make_header, numpy_to_image
from vt_msgs_py.typestore import msg_class
from vt_runtime.context import RELIABLE, NodeContext
from vt_sim.model import SimRig
from vt_sim.render import CameraRenderer


def optical_frame_id(camera: str) -> str:
    """The frame id of a sim camera's images: ``<camera>_optical_frame``."""
    return f'{camera}_optical_frame'


class CameraOutputs:
    """Renders the rig cameras into ``image_topic`` (rgb8) and ``info_topic`` messages for each.

    :param ctx: the sim node's context.
    :param sim: the simulated rig.
    :param cameras: names to publish (default: every rig camera).
    """

    def __init__(self, ctx: NodeContext, sim: SimRig, cameras: Sequence[str] | None = None) -> None:
        self.renderer = CameraRenderer(sim, cameras)
        self._outputs = []
        for name in self.renderer.names:
            config = sim.rig.camera(name)
            intr = config.intrinsics
            intrinsics = CameraIntrinsics(intr.width, intr.height, intr.K, intr.D, intr.distortion_model or 'plumb_bob',
                                          optical_frame_id(name))
            image_pub = ctx.create_publisher('sensor_msgs/msg/Image', config.image_topic, RELIABLE)
            info_pub = (ctx.create_publisher('sensor_msgs/msg/CameraInfo', config.info_topic, RELIABLE)
                        if config.info_topic else None)
            self._outputs.append((name, intrinsics, image_pub, info_pub))
        self.frames = 0
        self._render_s = 0.0

    def topics(self) -> list[str]:
        return [pub.topic_name for _, _, pub, _ in self._outputs]

    def capture(self, stamp_ns: int) -> list[tuple[Any, Any]]:
        """Render every camera at the current sim state: the image and info messages, not yet published.

        Rendering now and publishing later lets the sim send the images after the joint states
        that bracket their stamp, as a camera's pipeline lags the arm's on a robot.
        """
        pending = []
        for name, intrinsics, image_pub, info_pub in self._outputs:
            start = time.perf_counter()
            rgb = self.renderer.render(name, copy=True)
            self._render_s += time.perf_counter() - start
            pending.append((image_pub, numpy_to_image(rgb, 'rgb8', stamp_ns, intrinsics.frame_id)))
            if info_pub is not None:
                pending.append((info_pub, intrinsics_to_camera_info(intrinsics, stamp_ns)))
            self.frames += 1
        return pending

    def mean_render_ms(self) -> float:
        return 1000.0 * self._render_s / self.frames if self.frames else 0.0

    def close(self) -> None:
        self.renderer.close()


def pose_stamped(base_m_x: np.ndarray, stamp_ns: int, frame_id: str) -> Any:
    """A ``geometry_msgs/PoseStamped`` of a 4x4 pose (metres) in ``frame_id``."""
    quat = np.zeros(4)  # w, x, y, z
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(base_m_x[:3, :3], dtype=float).reshape(9))
    pose_cls, point_cls, quat_cls = (msg_class(t) for t in ('geometry_msgs/msg/Pose', 'geometry_msgs/msg/Point',
                                                            'geometry_msgs/msg/Quaternion'))
    pose = pose_cls(position=point_cls(x=float(base_m_x[0, 3]), y=float(base_m_x[1, 3]), z=float(base_m_x[2, 3])),
                    orientation=quat_cls(x=float(quat[1]), y=float(quat[2]), z=float(quat[3]), w=float(quat[0])))
    return msg_class('geometry_msgs/msg/PoseStamped')(header=make_header(stamp_ns, frame_id), pose=pose)


def pose_matrix_of(pose: Any) -> np.ndarray:
    """4x4 transform of a ``geometry_msgs/Pose`` (read by attribute; a bad quaternion gives NaNs)."""
    q = np.array([pose.orientation.w, pose.orientation.x, pose.orientation.y, pose.orientation.z], dtype=float)
    norm = float(np.linalg.norm(q))
    out = np.full((4, 4), np.nan)
    if not np.isfinite(norm) or norm < 1e-9:
        return out
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, q / norm)
    out = np.eye(4)
    out[:3, :3] = rotation.reshape(3, 3)
    out[:3, 3] = [pose.position.x, pose.position.y, pose.position.z]
    return out
