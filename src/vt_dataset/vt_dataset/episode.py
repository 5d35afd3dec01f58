"""The first, cheap pass over a recording: trajectory, gripper, contact and frame choice per tick.

Reads joint states (or a recorded end-effector pose), the gripper, the taxels and the *stamps*
of the camera frames (from their CDR headers; no image is decoded), then lays the control grid
``t_k = t_0 + k / fps`` over the span where every required stream has data, and computes at every
tick: the end-effector pose (FK of the interpolated joints, or the interpolated recorded pose),
the arm joints, the gripper closure, whether any taxel is in contact (and, for the Proprio
baseline, the contact wrench), and which frame of each camera is nearest. Taxels are read from
the source ``vt-overlay replay`` would draw with (:func:`vt_dataset.overlay_replay.taxel_source`:
the normalized topic, or the raw one through vt_overlay's Normalizer with ``--scale`` and
``--baseline-samples``), so contact statistics and overlays see the same readings. Acceptance (:mod:`vt_dataset.acceptance`) is decided here, so ``accept`` and ``stats`` never
touch an image and ``export`` knows every episode's length before writing it.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vt_dataset.acceptance import Acceptance, AcceptanceCriteria, evaluate
from vt_dataset.errors import DatasetError
from vt_dataset.overlay_replay import TaxelSource
from vt_dataset.sources import StreamConfig, header_stamp_ns, msg_stamp_ns
from vt_dataset.taskstats import EpisodeSummary
from vt_dataset.trajectory import Trajectory, control_grid, interpolate_linear, interpolate_rotations
from vt_msgs_py.bag import ReadStats, bag_info, open_bag
from vt_msgs_py.convert import TaxelFrame, taxels_to_numpy
from vt_msgs_py.errors import ConfigError, VtError
from vt_policy_bridge.contact import contact_wrench

_LOG = logging.getLogger('vt.dataset.episode')
#: Forward kinematics: joint positions by URDF name (radians) -> base_M_ee (4x4, metres).
PoseFunction = Callable[[Mapping[str, float]], np.ndarray]
TASK_KEY = 'task'
OPERATOR_KEY = 'operator'


@dataclasses.dataclass(frozen=True)
class WrenchSpec:
    """The Proprio baseline's contact wrench, as the schema's ``contact:`` section defines it.

    :param positions: (N, 3) taxel positions in the pad frame, metres (the schema's layout).
    :param max_age_ns: the newest sample at or before a tick may be at most this old.
    """

    positions: np.ndarray
    max_age_ns: int


@dataclasses.dataclass(frozen=True)
class EpisodeScan:
    """Everything the first pass learned about one recording.

    :param grid_ns: (N,) control ticks, ns (bag clock).
    :param trajectory: pose and closure at the ticks.
    :param frames: per camera topic, (N,) ordinal (k-th message on that topic) of the frame
        nearest each tick.
    :param contact: (N,) any taxel in contact at the tick, or ``None`` without usable taxels.
    :param joints: (N, J) arm joint positions at the ticks, radians, in ``arm_joints`` order
        (``None`` when no arm joints were asked for).
    :param wrench: (N, 12) contact wrench of the newest normalized taxel sample at or before each
        tick (NaN where none is fresh), when asked for.
    :param taxel_source: where the taxels were read from (the second pass draws from the same).
    :param skipped_chunks: corrupt chunks the read skipped (warned, with their byte offsets): the
        episode lacks what they held, so the verbs that read it exit 1.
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
    joints: np.ndarray | None = None
    wrench: np.ndarray | None = None
    taxel_source: TaxelSource | None = None
    skipped_chunks: int = 0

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


class _Taxels:
    """Normalized taxel samples of one recording: contact per sample and, when asked, the wrench."""

    def __init__(self, source: TaxelSource, threshold: float, wrench: WrenchSpec | None) -> None:
        self.topic = source.topic
        self.normalizer = source.normalizer()
        self.threshold = threshold
        self.wrench_spec = wrench
        self.stamps: list[int] = []
        self.contact: list[bool] = []
        self.wrenches: list[np.ndarray] = []

    def add(self, frame: TaxelFrame) -> None:
        """One sample as recorded; raw ones are normalized (baseline samples are consumed, as replay does)."""
        normalized = self.normalizer(frame) if self.normalizer is not None else frame
        if normalized is None or not normalized.normalized:
            return
        readings = np.asarray(normalized.readings)
        self.stamps.append(normalized.stamp_ns)
        self.contact.append(bool(np.max(np.linalg.norm(readings, axis=-1)) > self.threshold))
        if self.wrench_spec is not None:
            self.wrenches.append(contact_wrench(readings, self.wrench_spec.positions))

    def contact_at(self, grid: np.ndarray, gap_ns: int) -> np.ndarray | None:
        """Contact of the sample nearest each tick (False when it is more than ``gap_ns`` away)."""
        if not self.stamps:
            return None
        t = np.asarray(self.stamps, dtype=np.int64)
        order = np.argsort(t, kind='stable')
        pick, dist = _nearest(t[order], grid)
        return np.asarray(self.contact)[order][pick] & (dist <= gap_ns)

    def wrench_at(self, grid: np.ndarray) -> np.ndarray | None:
        """(N, 12): the wrench of the newest sample at or before each tick, NaN where none is fresh."""
        if self.wrench_spec is None:
            return None
        out = np.full((grid.size, 12), np.nan)
        if not self.stamps:
            return out
        t = np.asarray(self.stamps, dtype=np.int64)
        order = np.argsort(t, kind='stable')
        t, values = t[order], np.stack(self.wrenches)[order]
        idx = np.searchsorted(t, grid, side='right') - 1
        fresh = (idx >= 0) & (grid - t[np.maximum(idx, 0)] <= self.wrench_spec.max_age_ns)
        out[fresh] = values[idx[fresh]]
        return out


def scan_episode(
    path: str | Path,
    streams: StreamConfig,
    pose: PoseFunction | None,
    fps: float,
    camera_topics: Sequence[str] = (),
    arm_joints: Sequence[str] = (),
    criteria: AcceptanceCriteria | None = None,
    task: str | None = None,
    wrench: WrenchSpec | None = None,
    require_taxels: bool = True,
) -> EpisodeScan:
    """Run the first pass over one recording.

    :param pose: FK of the end effector; ``None`` when ``streams.ee_pose_topic`` is recorded.
    :param camera_topics: image topics every tick needs a frame of (export, and acceptance over the same grid).
    :param arm_joints: URDF joints the FK needs (and the ``joints`` of the scan, in this order).
    :param task: overrides the task recorded in the bag's custom data.
    :param wrench: also compute the contact wrench at every tick (schemas with ``contact_wrench``).
    :param require_taxels: a recording whose taxels cannot be normalized (raw only, no scale) fails;
        off (acceptance, statistics), it is scanned without contact and a warning says why.
    :raises DatasetError: a required stream is missing, or has no sample near some tick.
    """
    source = str(path)
    try:
        info = bag_info(path)
    except VtError as exc:
        raise DatasetError(str(exc)) from None
    taxel_source = TaxelSource(None)
    if streams.taxel_source is not None:
        try:
            taxel_source = streams.taxel_source(list(info.topics), source)
        except ConfigError as exc:
            if require_taxels or wrench is not None:
                raise DatasetError(str(exc)) from None
            _LOG.warning('%s: no contact statistics: %s', source, exc)
    recorded_task, operator = info.custom_data.get(TASK_KEY, ''), info.custom_data.get(OPERATOR_KEY, '')
    task = task if task is not None else recorded_task
    if not task:
        raise DatasetError(f'{source}: no task in the metadata custom_data (record with --task, or pass --task)')
    joints: dict[str, _Series] = {}
    poses: list[tuple[int, np.ndarray]] = []
    images: dict[str, list[int]] = {t: [] for t in camera_topics}
    taxels = _Taxels(taxel_source, streams.contact_threshold, wrench)
    renames = streams.joint_names
    topics = {streams.joint_state_topic, *camera_topics}
    if taxels.topic is not None:
        topics.add(taxels.topic)
    if streams.ee_pose_topic:
        topics.add(streams.ee_pose_topic)
    read = ReadStats()
    try:
        for msg in open_bag(path, topics=topics, stats=read):
            if msg.topic in images:
                images[msg.topic].append(header_stamp_ns(msg.msgtype, msg.data, msg.log_time_ns))
            elif msg.topic == streams.joint_state_topic:
                js = msg.decode()
                stamp = msg_stamp_ns(js, msg.log_time_ns)
                for name, value in zip(js.name, np.asarray(js.position, dtype=np.float64), strict=False):
                    if np.isfinite(value):
                        joints.setdefault(renames.get(name, name), _Series()).add(stamp, float(value))
            elif msg.topic == taxels.topic:
                taxels.add(taxels_to_numpy(msg.decode()))
            elif msg.topic == streams.ee_pose_topic:
                poses.append(_pose_sample(msg.decode(), msg.log_time_ns))
    except VtError as exc:
        raise DatasetError(f'{source}: {exc}') from None
    gripper = joints.get(streams.gripper.joint)
    if gripper is None:
        raise DatasetError(f'{source}: gripper joint {streams.gripper.joint!r} never on {streams.joint_state_topic}')
    spans = [('gripper', gripper.arrays()[0])]
    if streams.ee_pose_topic:
        if not poses:
            raise DatasetError(f'{source}: no end-effector pose on {streams.ee_pose_topic}')
        poses.sort(key=lambda p: p[0])
        spans.append((streams.ee_pose_topic, np.array([p[0] for p in poses], dtype=np.int64)))
    missing = [j for j in arm_joints if j not in joints]
    if missing:
        raise DatasetError(f'{source}: joint(s) {", ".join(missing)} never on {streams.joint_state_topic}')
    spans += [(j, joints[j].arrays()[0]) for j in arm_joints]
    for topic, stamps in images.items():
        if not stamps:
            raise DatasetError(f'{source}: no frames on camera topic {topic}')
        spans.append((topic, np.sort(np.asarray(stamps, dtype=np.int64))))
    if taxels.wrench_spec is not None:  # the state needs a normalized sample at every tick: none
        if not taxels.stamps:           # exists before the baseline is in, so the grid starts after it
            raise DatasetError(f'{source}: contact_wrench: no normalized sample on {taxels.topic or "a taxel topic"}')
        spans.append(('contact_wrench', np.sort(np.asarray(taxels.stamps, dtype=np.int64))))
    start = max(int(s[0]) for _, s in spans)
    end = min(int(s[-1]) for _, s in spans)
    grid = control_grid(start, end, fps)
    if grid.size < 2:
        raise DatasetError(f'{source}: the streams overlap for {(end - start) / 1e9:.2f} s, less than one step')
    gap = int(streams.max_gap_s * 1e9)
    for name, stamps in spans:
        _, dist = _nearest(stamps, grid)
        if dist.max() > gap:
            k = int(np.argmax(dist))
            raise DatasetError(f'{source}: {name} has no sample within {streams.max_gap_s * 1e3:.0f} ms '
                               f'of tick {k} ({(grid[k] - start) / 1e9:.2f} s)')
    g_stamps, g_values = gripper.arrays()
    closure = streams.gripper.closure(interpolate_linear(g_stamps, g_values, grid))
    at = {j: interpolate_linear(*joints[j].arrays(), grid) for j in arm_joints}
    if streams.ee_pose_topic:
        p_stamps = np.array([p[0] for p in poses], dtype=np.int64)
        mats = np.stack([p[1] for p in poses])
        positions = interpolate_linear(p_stamps, mats[:, :3, 3], grid)
        rotations = interpolate_rotations(p_stamps, mats[:, :3, :3], grid)
    else:
        if pose is None:
            raise DatasetError(f'{source}: no forward kinematics and no --ee-pose-topic')
        mats = np.stack([pose({j: float(v[k]) for j, v in at.items()}) for k in range(grid.size)])
        positions, rotations = mats[:, :3, 3], mats[:, :3, :3]
    trajectory = Trajectory(grid, positions, rotations, closure)
    frames = {}
    for topic, stamps in images.items():
        arr = np.asarray(stamps, dtype=np.int64)
        order = np.argsort(arr, kind='stable')
        pick, _ = _nearest(arr[order], grid)
        frames[topic] = order[pick]
    acceptance = evaluate(trajectory, streams.gripper, criteria)
    wrenches = taxels.wrench_at(grid)
    if wrenches is not None:
        kept = slice(acceptance.leading_idle, acceptance.leading_idle + acceptance.steps)
        stale = np.flatnonzero(np.isnan(wrenches[kept]).any(axis=1))
        if stale.size:
            k = int(stale[0]) + acceptance.leading_idle
            raise DatasetError(f'{source}: contact_wrench: no normalized sample on {taxels.topic or "a taxel topic"} '
                               f'within {wrench.max_age_ns / 1e6:.0f} ms before tick {k} '  # type: ignore[union-attr]
                               f'({(grid[k] - start) / 1e9:.2f} s)')
    joint_matrix = np.stack([at[j] for j in arm_joints], axis=1) if arm_joints else None
    return EpisodeScan(source, task, operator, fps, grid, trajectory, frames, taxels.contact_at(grid, gap),
                       acceptance, joint_matrix, wrenches, taxel_source, read.skipped_chunks)


def damaged(scans: Sequence[EpisodeScan]) -> list[str]:
    """One line per scanned recording that had corrupt chunks skipped (for the verbs' error log)."""
    return [f'{s.source}: {s.skipped_chunks} corrupt chunk(s) skipped (see the warnings): the episode lacks '
            'what they held' for s in scans if s.skipped_chunks]


def _pose_sample(ps: Any, log_time_ns: int) -> tuple[int, np.ndarray]:
    """(stamp, base_M_ee) of a PoseStamped."""
    m = np.eye(4)
    q = ps.pose.orientation
    m[:3, :3] = _quat_matrix(q.x, q.y, q.z, q.w)
    m[:3, 3] = (ps.pose.position.x, ps.pose.position.y, ps.pose.position.z)
    return msg_stamp_ns(ps, log_time_ns), m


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
