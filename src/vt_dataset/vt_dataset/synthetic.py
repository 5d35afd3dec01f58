"""Scripted demonstrations with known answers: a tiny robot, its rig, and recordings of it.

Tests and benchmarks need recordings whose every derived number is known by construction. The
robot (:data:`URDF`) has three prismatic joints (``joint1..3``: the tool position in metres in the
base frame, exactly) and two revolute ones (``joint4`` about base z, then ``joint5`` about x), so
``base_R_tcp = Rz(q4) Rx(q5)``: turning ``q4`` by δ per step is a *world-frame* rotation
``dR = Rz(δ)`` whatever ``q5`` is, which a body-frame (right-multiplied) delta would get wrong.
The gripper's ``drive_joint`` runs 0 (open) .. 0.85 (closed) as on the xArm. A
:class:`ScriptedDemo` holds still for ``idle_s``, then moves at constant velocity, closes the
gripper at ``close_s`` and opens it at ``open_s``; the pads read 30 µT on z while it is closed.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import yaml

from vt_msgs_py.bag import BagWriter
from vt_msgs_py.convert import (
    CameraIntrinsics,
    dict_to_joint_state,
    intrinsics_to_camera_info,
    numpy_to_compressed,
    numpy_to_image,
    numpy_to_taxels,
)

ARM_JOINTS = ('joint1', 'joint2', 'joint3', 'joint4', 'joint5')
GRIPPER_CLOSED = 0.85
CONTACT_UT = 30.0
SCALE_UT = 40.0

_LINK = '<link name="{0}"/>'
_JOINT = ('<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
          '<origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="{axis}"/>{limit}</joint>')


def _urdf() -> str:
    links = ['link_base', 'l1', 'l2', 'l3', 'l4', 'link_eef', 'link_tcp', 'gripper_base', 'left_finger',
             'right_finger']
    joints = [
        ('joint1', 'prismatic', 'link_base', 'l1', '0 0 0', '1 0 0', -2, 2),
        ('joint2', 'prismatic', 'l1', 'l2', '0 0 0', '0 1 0', -2, 2),
        ('joint3', 'prismatic', 'l2', 'l3', '0 0 0', '0 0 1', -2, 2),
        ('joint4', 'revolute', 'l3', 'l4', '0 0 0', '0 0 1', -6.28, 6.28),
        ('joint5', 'revolute', 'l4', 'link_eef', '0 0 0', '1 0 0', -3.14, 3.14),
        ('joint_tcp', 'fixed', 'link_eef', 'link_tcp', '0 0 0', '0 0 1', None, None),
        ('gripper_fix', 'fixed', 'link_eef', 'gripper_base', '0 0 0', '0 0 1', None, None),
        ('drive_joint', 'revolute', 'gripper_base', 'left_finger', '0 0.02 0.05', '1 0 0', 0, 0.85),
        ('right_fix', 'fixed', 'gripper_base', 'right_finger', '0 -0.02 0.05', '0 0 1', None, None),
    ]
    body = [_LINK.format(n) for n in links]
    for name, kind, parent, child, xyz, axis, lo, hi in joints:
        limit = '' if lo is None else f'<limit lower="{lo}" upper="{hi}" effort="10" velocity="1"/>'
        body.append(_JOINT.format(name=name, kind=kind, parent=parent, child=child, xyz=xyz, axis=axis, limit=limit))
    return '<?xml version="1.0"?>\n<robot name="vt_synthetic">\n  ' + '\n  '.join(body) + '\n</robot>\n'


URDF = _urdf()
EXTERNAL = CameraIntrinsics(160, 120, np.array([[120.0, 0, 80], [0, 120.0, 60], [0, 0, 1]]), np.zeros(5))
WRIST = CameraIntrinsics(96, 64, np.array([[70.0, 0, 48], [0, 70.0, 32], [0, 0, 1]]), np.zeros(5))


def write_rig(folder: str | Path, raw_taxels: bool = True) -> Path:
    """Write ``robot.urdf``, ``scale.yaml`` and ``rig.yaml`` for the synthetic robot; returns the rig path.

    The rig names the normalized ``/vt/taxels`` (as every rig does); with ``raw_taxels`` it also
    points at ``scale.yaml``, so raw-only recordings (what ``vt-dataset record`` keeps) are
    normalized post hoc exactly as ``vt-overlay replay`` normalizes them.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / 'robot.urdf').write_text(URDF)
    scale = {'pads': ['left', 'right'], 'taxels_per_pad': 9, 'scale': [[[SCALE_UT] * 3] * 9] * 2}
    (folder / 'scale.yaml').write_text(yaml.safe_dump(scale))
    rig = {
        'robot': {'urdf': 'robot.urdf', 'base_frame': 'link_base', 'joint_state_topic': '/joint_states'},
        'sensor': {
            'taxel_topic': '/vt/taxels',
            **({'scale_file': 'scale.yaml'} if raw_taxels else {}),
            'layout': {'rows': 3, 'cols': 3, 'pitch': 0.004},
            'pads': [
                {'name': 'left', 'link': 'left_finger', 'xyz': [0, 0, 0], 'rpy': [0, 0, 0], 'color': [0, 200, 255]},
                {'name': 'right', 'link': 'right_finger', 'xyz': [0, 0, 0], 'rpy': [0, 0, 0], 'color': [255, 0, 160]},
            ],
        },
        'cameras': [
            {'name': 'external', 'image_topic': '/camera/external/color/image_raw',
             'info_topic': '/camera/external/color/camera_info', 'parent': 'link_base',
             'xyz': [0.3, 0.0, 0.8], 'rpy': [3.14159265, 0.0, 0.0]},
            {'name': 'wrist', 'image_topic': '/camera/wrist/color/image_raw/compressed',
             'info_topic': '/camera/wrist/color/camera_info', 'parent': 'link_tcp',
             'xyz': [0.0, 0.0, -0.1], 'rpy': [0.0, 0.0, 0.0]},
        ],
        'overlay': {'variant': 'avg_arrow', 'lambda': 0.02},
    }
    path = folder / 'rig.yaml'
    path.write_text(yaml.safe_dump(rig, sort_keys=False))
    return path


@dataclasses.dataclass(frozen=True)
class ScriptedDemo:
    """A demonstration's script; every length in metres, every angle in radians, times in seconds.

    :param start: tool position at rest.
    :param velocity: tool velocity while moving, m/s (base frame).
    :param yaw_rate: ``joint4`` rate while moving, rad/s (a world-frame rotation about z).
    :param move_until: the motion stops here (None: at the end).
    :param close_s: the gripper starts closing (None: never); it takes ``close_time`` to close.
    """

    duration: float = 4.0
    idle_s: float = 1.0
    start: tuple[float, float, float] = (0.3, 0.0, 0.2)
    velocity: tuple[float, float, float] = (0.02, 0.0, 0.0)
    yaw_rate: float = 0.1
    tilt: float = 0.5
    move_until: float | None = None
    close_s: float | None = 2.0
    open_s: float | None = 3.5
    close_time: float = 0.2

    def moving_time(self, t: np.ndarray) -> np.ndarray:
        end = self.duration if self.move_until is None else self.move_until
        return np.clip(np.asarray(t, dtype=np.float64), self.idle_s, end) - self.idle_s

    def joints(self, t: float) -> dict[str, float]:
        tau = float(self.moving_time(np.array(t)))
        q = {f'joint{i + 1}': self.start[i] + self.velocity[i] * tau for i in range(3)}
        q['joint4'] = self.yaw_rate * tau
        q['joint5'] = self.tilt
        q['drive_joint'] = GRIPPER_CLOSED * self.closure(t)
        return q

    def closure(self, t: float) -> float:
        if self.close_s is None or t < self.close_s:
            return 0.0
        closing = min(1.0, (t - self.close_s) / self.close_time)
        if self.open_s is None or t < self.open_s:
            return closing
        return max(0.0, 1.0 - (t - self.open_s) / self.close_time)


def _frame(width: int, height: int, k: int) -> np.ndarray:
    """A moving test pattern, so successive frames differ."""
    img = np.zeros((height, width, 3), dtype=np.uint8)
    img[:, :, 0] = np.linspace(0, 255, width, dtype=np.uint8)[None, :]
    img[:, :, 1] = (k * 7) % 256
    x = (k * 3) % max(width - 10, 1)
    img[height // 3: height // 3 + 10, x: x + 10, 2] = 255
    return img


def write_demo(folder: str | Path, demo: ScriptedDemo, task: str = 'pick up the cube', operator: str = 'tester',
               start_ns: int = 1_700_000_000_000_000_000, camera_hz: float = 15.0, joint_hz: float = 100.0,
               taxel_hz: float = 50.0, images: bool = True, camera_start_s: float = 0.0) -> Path:
    """Record ``demo`` as a rosbag2 folder with the task and operator in its custom data.

    :param camera_start_s: no camera frame before this time (cameras that come up after the arm).
    """
    folder = Path(folder)
    events: list[tuple[int, str, object]] = []

    def ticks(rate: float) -> np.ndarray:
        return np.arange(int(np.floor(demo.duration * rate + 1e-9)) + 1) / rate

    for t in ticks(joint_hz):
        stamp = start_ns + int(round(t * 1e9))
        q = demo.joints(float(t))
        arm = {k: v for k, v in q.items() if k != 'drive_joint'}
        events.append((stamp, '/joint_states', dict_to_joint_state(arm, stamp)))
        events.append((stamp, '/joint_states', dict_to_joint_state({'drive_joint': q['drive_joint']}, stamp)))
    for t in ticks(taxel_hz):
        stamp = start_ns + int(round(t * 1e9))
        readings = np.zeros((2, 9, 3))
        readings[:, :, 2] = CONTACT_UT * (demo.closure(float(t)) > 0.5)
        events.append((stamp, '/vt/taxels/raw', numpy_to_taxels(readings, ['left', 'right'], False, stamp,
                                                                ['left_pad', 'right_pad'])))
    if images:
        for k, t in enumerate(ticks(camera_hz)):
            if t < camera_start_s:  # the cameras came up late
                continue
            stamp = start_ns + int(round(t * 1e9))
            ext = numpy_to_image(_frame(EXTERNAL.width, EXTERNAL.height, k), 'rgb8', stamp, 'external_optical')
            wrist = numpy_to_compressed(_frame(WRIST.width, WRIST.height, k)[:, :, ::-1], 'jpeg', stamp, 'wrist_optical')
            events.append((stamp, '/camera/external/color/image_raw', ext))
            events.append((stamp, '/camera/wrist/color/image_raw/compressed', wrist))
            events.append((stamp, '/camera/external/color/camera_info', intrinsics_to_camera_info(EXTERNAL, stamp)))
            events.append((stamp, '/camera/wrist/color/camera_info', intrinsics_to_camera_info(WRIST, stamp)))
    events.sort(key=lambda e: e[0])
    with BagWriter(folder, custom_data={'task': task, 'operator': operator}) as bag:
        for stamp, topic, msg in events:
            bag.write(topic, msg, stamp)
    return folder
