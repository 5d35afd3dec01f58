"""The first, cheap pass over a recording: trajectory, gripper, contact and frame choice per tick.

Reads joint states (or a recorded end-effector pose), the gripper, the taxels and the *stamps*
of the camera frames (from their CDR headers; no image is decoded), then lays the control grid
``t_k = t_0 + k / fps`` over the span where every required stream has data, and computes at every
tick: the end-effector pose (FK of the interpolated joints, or the interpolated recorded pose),
the gripper closure, whether any taxel is in contact, and which frame of each camera is nearest.
Acceptance (:mod:`vt_dataset.acceptance`) is decided here, so ``accept`` and ``stats`` never
touch an image and ``export`` knows every episode's length before writing it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

from vt_dataset.acceptance import Acceptance, AcceptanceCriteria, evaluate
from vt_dataset.errors import DatasetError
from vt_dataset.sources import StreamConfig, header_stamp_ns, msg_stamp_ns, normalized_readings
from vt_dataset.taskstats import EpisodeSummary
from vt_dataset.trajectory import Trajectory, control_grid, interpolate_linear, interpolate_rotations
from vt_msgs_py.bag import bag_info, open_bag
from vt_msgs_py.convert import taxels_to_numpy
from vt_msgs_py.errors import BagError, ConversionError

#: Forward kinematics: joint positions by URDF name (radians) -> base_M_ee (4x4, metres).
PoseFunction = Callable[[Mapping[str, float]], np.ndarray]
TASK_KEY = 'task'
OPERATOR_KEY = 'operator'


@dataclasses.dataclass(frozen=True)
class EpisodeScan:
    """Everything the first pass learned about one recording.

    :param grid_ns: (N,) control ticks, ns (bag clock).
    :param trajectory: pose and closure at the ticks.
    :param frames: per camera topic, (N,) ordinal (k-th message on that topic) of the frame
        nearest each tick.
    :param contact: (N,) any taxel in contact at the tick, or ``None`` without usable taxels.
    """

    source: str
    task: str
    operator: str
    fps: float
    grid_ns: np.ndarray
    trajectory: Trajectory
    frames: dict[str, np.ndarray]
    contact: np.ndarray | None
    acceptance: Acceptance

    @property
    def kept(self) -> slice:
        """Ticks whose step is exported: after the leading idle trim, up to the last step."""
        start = self.acceptance.leading_idle
        return slice(start, start + self.acceptance.steps)

    def summary(self) -> EpisodeSummary:
        contact = None if self.contact is None else self.contact[self.kept]
        return EpisodeSummary(self.source, self.task, self.operator, self.fps, self.acceptance, contact)


class _Series:
    """Samples of one scalar stream, in arrival order."""

    def __init__(self) -> None:
        self.stamps: list[int] = []
        self.values: list[float] = []

    def add(self, stamp: int, value: float) -> None:
        self.stamps.append(stamp)
        self.values.append(value)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        stamps = np.asarray(self.stamps, dtype=np.int64)
        order = np.argsort(stamps, kind='stable')
        return stamps[order], np.asarray(self.values, dtype=np.float64)[order]


def _nearest(stamps: np.ndarray, query: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index of the nearest stamp to each query, and its distance (ns)."""
    hi = np.clip(np.searchsorted(stamps, query), 1, len(stamps) - 1) if len(stamps) > 1 else np.zeros(len(query), int)
    lo = np.maximum(hi - 1, 0)
    pick = np.where(np.abs(stamps[hi] - query) < np.abs(stamps[lo] - query), hi, lo)
    return pick, np.abs(stamps[pick] - query)


def read_metadata(path: str | Path) -> tuple[str, str]:
    """(task, operator) from the recording's rosbag2 custom data ('' when absent)."""
    info = bag_info(path)
    return info.custom_data.get(TASK_KEY, ''), info.custom_data.get(OPERATOR_KEY, '')


def scan_episode(
    path: str | Path,
    streams: StreamConfig,
    pose: PoseFunction | None,
    fps: float,
    camera_topics: Sequence[str] = (),
    arm_joints: Sequence[str] = (),
    criteria: AcceptanceCriteria | None = None,
    task: str | None = None,
) -> EpisodeScan:
    """Run the first pass over one recording.

    :param pose: FK of the end effector; ``None`` when ``streams.ee_pose_topic`` is recorded.
    :param camera_topics: image topics every tick needs a frame of (export); empty for acceptance.
    :param arm_joints: URDF joints the FK needs.
    :param task: overrides the task recorded in the bag's custom data.
    :raises DatasetError: a required stream is missing, or has no sample near some tick.
    """
    source = str(path)
    try:
        recorded_task, operator = read_metadata(path)
    except BagError as exc:
        raise DatasetError(str(exc)) from None
    task = task if task is not None else recorded_task
    if not task:
        raise DatasetError(f'{source}: no task in the metadata custom_data (record with --task, or pass --task)')
    joints: dict[str, _Series] = {}
    poses: list[tuple[int, np.ndarray]] = []
    images: dict[str, list[int]] = {t: [] for t in camera_topics}
    taxel_stamps: list[int] = []
    taxel_contact: list[bool] = []
    renames = streams.joint_names
    topics = {streams.joint_state_topic, streams.taxel_topic, *camera_topics}
    if streams.ee_pose_topic:
        topics.add(streams.ee_pose_topic)
    try:
        for msg in open_bag(path, topics=topics):
            if msg.topic in images:
                images[msg.topic].append(header_stamp_ns(msg.msgtype, msg.data, msg.log_time_ns))
            elif msg.topic == streams.joint_state_topic:
                js = msg.decode()
                stamp = msg_stamp_ns(js, msg.log_time_ns)
                for name, value in zip(js.name, np.asarray(js.position, dtype=np.float64), strict=False):
                    if np.isfinite(value):
                        joints.setdefault(renames.get(name, name), _Series()).add(stamp, float(value))
            elif msg.topic == streams.taxel_topic:
                frame = taxels_to_numpy(msg.decode())
                readings = normalized_readings(frame, streams)
                if readings is not None:
                    taxel_stamps.append(frame.stamp_ns)
                    taxel_contact.append(bool(np.max(np.linalg.norm(readings, axis=-1)) > streams.contact_threshold))
            elif msg.topic == streams.ee_pose_topic:
                ps = msg.decode()
                m = np.eye(4)
                q = ps.pose.orientation
                m[:3, :3] = _quat_matrix(q.x, q.y, q.z, q.w)
                m[:3, 3] = (ps.pose.position.x, ps.pose.position.y, ps.pose.position.z)
                poses.append((msg_stamp_ns(ps, msg.log_time_ns), m))
    except (BagError, ConversionError) as exc:
        raise DatasetError(f'{source}: {exc}') from None
    gripper = joints.get(streams.gripper.joint)
    if gripper is None:
        raise DatasetError(f'{source}: gripper joint {streams.gripper.joint!r} never on {streams.joint_state_topic}')
    spans = [gripper.arrays()[0]]
    if streams.ee_pose_topic:
        if not poses:
            raise DatasetError(f'{source}: no end-effector pose on {streams.ee_pose_topic}')
        poses.sort(key=lambda p: p[0])
        spans.append(np.array([p[0] for p in poses], dtype=np.int64))
    else:
        missing = [j for j in arm_joints if j not in joints]
        if missing:
            raise DatasetError(f'{source}: joint(s) {", ".join(missing)} never on {streams.joint_state_topic}')
        spans += [joints[j].arrays()[0] for j in arm_joints]
    for topic, stamps in images.items():
        if not stamps:
            raise DatasetError(f'{source}: no frames on camera topic {topic}')
        spans.append(np.sort(np.asarray(stamps, dtype=np.int64)))
    start = max(int(s[0]) for s in spans)
    end = min(int(s[-1]) for s in spans)
    grid = control_grid(start, end, fps)
    if grid.size < 2:
        raise DatasetError(f'{source}: the streams overlap for {(end - start) / 1e9:.2f} s, less than one step')
    gap = int(streams.max_gap_s * 1e9)
    for name, stamps in [('gripper', spans[0])] + [(f'span {i}', s) for i, s in enumerate(spans[1:], 1)]:
        _, dist = _nearest(stamps, grid)
        if dist.max() > gap:
            k = int(np.argmax(dist))
            raise DatasetError(f'{source}: {name} stream has no sample within {streams.max_gap_s * 1e3:.0f} ms '
                               f'of tick {k} ({(grid[k] - start) / 1e9:.2f} s)')
    g_stamps, g_values = gripper.arrays()
    closure = streams.gripper.closure(interpolate_linear(g_stamps, g_values, grid))
    if streams.ee_pose_topic:
        p_stamps = np.array([p[0] for p in poses], dtype=np.int64)
        mats = np.stack([p[1] for p in poses])
        positions = interpolate_linear(p_stamps, mats[:, :3, 3], grid)
        rotations = interpolate_rotations(p_stamps, mats[:, :3, :3], grid)
    else:
        assert pose is not None
        at = {j: interpolate_linear(*joints[j].arrays(), grid) for j in arm_joints}
        mats = np.stack([pose({j: float(v[k]) for j, v in at.items()}) for k in range(grid.size)])
        positions, rotations = mats[:, :3, 3], mats[:, :3, :3]
    trajectory = Trajectory(grid, positions, rotations, closure)
    frames = {}
    for topic, stamps in images.items():
        arr = np.asarray(stamps, dtype=np.int64)
        order = np.argsort(arr, kind='stable')
        pick, _ = _nearest(arr[order], grid)
        frames[topic] = order[pick]
    contact = None
    if taxel_stamps:
        t = np.asarray(taxel_stamps, dtype=np.int64)
        order = np.argsort(t, kind='stable')
        pick, dist = _nearest(t[order], grid)
        contact = np.asarray(taxel_contact)[order][pick] & (dist <= gap)
    acceptance = evaluate(trajectory, streams.gripper, criteria)
    return EpisodeScan(source, task, operator, fps, grid, trajectory, frames, contact, acceptance)


def _quat_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Rotation matrix of a (normalized here) quaternion."""
    n = np.sqrt(x * x + y * y + z * z + w * w)
    if n == 0:
        raise DatasetError('end-effector pose has a zero quaternion')
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
