"""Joint positions merged by name across JointState messages, interpolated at an image stamp.

xarm_ros2 publishes the arm and the gripper in separate JointState messages (the arm at 5 Hz
unless ``report_type:=dev``), so a message never replaces the whole state: each joint keeps its
own short history and therefore its own age. An image is drawn with every joint interpolated
at the image's stamp; a joint never seen, or whose nearest sample is older than the limit,
raises :class:`~vt_overlay.kinematics.JointStateError` naming it.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from vt_msgs_py.convert import stamp_to_ns
from vt_overlay.kinematics import JointStateError


class _History:
    """Sorted (stamp, position) samples of one joint, at most ``size`` of them."""

    __slots__ = ('positions', 'size', 'stamps')

    def __init__(self, size: int) -> None:
        self.size = size
        self.stamps: list[int] = []
        self.positions: list[float] = []

    def add(self, stamp_ns: int, position: float) -> None:
        if not self.stamps or stamp_ns > self.stamps[-1]:
            self.stamps.append(stamp_ns)
            self.positions.append(position)
        else:  # out of order or repeated stamp: keep the list sorted, the newest value wins
            i = bisect.bisect_left(self.stamps, stamp_ns)
            if i < len(self.stamps) and self.stamps[i] == stamp_ns:
                self.positions[i] = position
            else:
                self.stamps.insert(i, stamp_ns)
                self.positions.insert(i, position)
        if len(self.stamps) > self.size:
            del self.stamps[0], self.positions[0]


class JointTracker:
    """Per-joint histories fed by JointState messages.

    :param renames: JointState name -> URDF joint name (the rig file's ``robot.joint_names``).
    :param history: samples kept per joint (64 covers > 0.5 s of a 100 Hz ``report_type:=dev`` stream).
    :param topic: the JointState topic, named in errors.
    """

    def __init__(self, renames: Mapping[str, str] | None = None, history: int = 64, topic: str = '/joint_states') -> None:
        self.renames = dict(renames or {})
        self.history = history
        self.topic = topic
        self._joints: dict[str, _History] = {}
        #: increments on every accepted sample: (version, stamp) identifies a kinematic state.
        self.version = 0
        #: samples dropped because their position was missing or non-finite.
        self.rejected = 0

    def update(self, names: Sequence[str], positions: Sequence[float], stamp_ns: int) -> None:
        """Add one message's positions (radians / metres) at ``stamp_ns`` (the message's header stamp)."""
        if len(positions) < len(names):
            self.rejected += len(names) - len(positions)
        for name, position in zip(names, positions, strict=False):
            value = float(position)
            if not math.isfinite(value):
                self.rejected += 1
                continue
            joint = self.renames.get(name, name)
            hist = self._joints.get(joint)
            if hist is None:
                hist = self._joints[joint] = _History(self.history)
            hist.add(int(stamp_ns), value)
        self.version += 1

    def update_msg(self, msg: Any) -> None:
        """Add a ``sensor_msgs/JointState`` (dataclass or rclpy object, read by attribute)."""
        self.update(list(msg.name), list(msg.position), stamp_to_ns(msg.header.stamp))

    def known(self) -> list[str]:
        """URDF names of every joint seen so far."""
        return list(self._joints)

    def latest_ns(self, joint: str) -> int | None:
        hist = self._joints.get(joint)
        return hist.stamps[-1] if hist and hist.stamps else None

    def position_at(self, joint: str, stamp_ns: int, max_age_ns: int) -> float:
        """Position of ``joint`` at ``stamp_ns``: linear between the bracketing samples, held at the ends.

        :param max_age_ns: the nearest sample may be at most this far from ``stamp_ns``.
        :raises JointStateError: never received, or the nearest sample is too far away.
        """
        hist = self._joints.get(joint)
        if hist is None or not hist.stamps:
            raise JointStateError(joint, f'never received on {self.topic}')
        stamps, positions = hist.stamps, hist.positions
        i = bisect.bisect_left(stamps, stamp_ns)
        if i < len(stamps) and stamps[i] == stamp_ns:
            return positions[i]
        if i == len(stamps):
            age = stamp_ns - stamps[-1]
            if age > max_age_ns:
                raise JointStateError(joint, f'{age / 1e6:.0f} ms old at the image stamp, limit {max_age_ns / 1e6:.0f} ms')
            return positions[-1]
        if i == 0:
            lead = stamps[0] - stamp_ns
            if lead > max_age_ns:
                raise JointStateError(
                    joint, f'first sample {lead / 1e6:.0f} ms after the image stamp, limit {max_age_ns / 1e6:.0f} ms'
                )
            return positions[0]
        t0, t1 = stamps[i - 1], stamps[i]
        if min(stamp_ns - t0, t1 - stamp_ns) > max_age_ns:
            raise JointStateError(
                joint, f'no sample within {max_age_ns / 1e6:.0f} ms of the image stamp (gap of {(t1 - t0) / 1e6:.0f} ms)'
            )
        w = (stamp_ns - t0) / (t1 - t0)
        return positions[i - 1] + w * (positions[i] - positions[i - 1])

    def positions_at(self, stamp_ns: int, joints: Iterable[str], max_age_ns: int) -> dict[str, float]:
        """Positions of ``joints`` (URDF names) at ``stamp_ns``; see :meth:`position_at`."""
        out: dict[str, float] = {}
        get = self._joints.get
        for joint in joints:
            hist = get(joint)
            # fast path: the stamp is at or after the newest sample and recent enough (hold it)
            if hist is not None and hist.stamps and 0 <= stamp_ns - hist.stamps[-1] <= max_age_ns:
                out[joint] = hist.positions[-1]
            else:
                out[joint] = self.position_at(joint, stamp_ns, max_age_ns)
        return out
