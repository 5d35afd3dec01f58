"""Gripper closure from a joint position, its binary state with hysteresis, and grasp events.

The xArm gripper's ``drive_joint`` runs from 0 (open) to 0.85 rad (closed); other grippers report
millimetres of opening (decreasing as they close). :class:`GripperConfig` maps any of them to a
closure fraction in [0, 1], and the binary state uses two thresholds so that sensor noise around
one value never counts as a grasp. The recordings hold the *measured* position, not the operator's
command, and a gripper closing on an object stalls at the object's width (a 5 cm cube in the xArm
gripper's 85 mm stroke: closure roughly 0.4 if the opening is about linear in ``drive_joint``; the
sample recording: 0.7; the MuJoCo rig's cube: 0.6), so the default thresholds sit low (closed
above 0.3, open again below 0.15): a grasp of anything up to ~6 cm counts as a close event and as
+1 grasp actions while it is held.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from vt_dataset.errors import DatasetError


@dataclasses.dataclass(frozen=True)
class GripperConfig:
    """Where the gripper is read and how its position maps to closure.

    :param joint: JointState name of the gripper joint.
    :param open_position: joint position when fully open (radians or metres, as published).
    :param closed_position: joint position when fully closed.
    :param close_above: closure fraction above which an open gripper counts as closed.
    :param open_below: closure fraction below which a closed gripper counts as open.
    """

    joint: str = 'drive_joint'
    open_position: float = 0.0
    closed_position: float = 0.85
    close_above: float = 0.3
    open_below: float = 0.15

    def __post_init__(self) -> None:
        if self.open_position == self.closed_position:
            raise DatasetError(f'gripper {self.joint!r}: open and closed positions are both {self.open_position}')
        if not 0.0 <= self.open_below < self.close_above <= 1.0:
            raise DatasetError(
                f'gripper {self.joint!r}: need 0 <= open_below < close_above <= 1, '
                f'got {self.open_below} and {self.close_above}'
            )

    def closure(self, positions: np.ndarray) -> np.ndarray:
        """Closure fraction (0 open .. 1 closed), clipped, of joint positions."""
        span = self.closed_position - self.open_position
        return np.clip((np.asarray(positions, dtype=np.float64) - self.open_position) / span, 0.0, 1.0)


def closed_states(closure: np.ndarray, config: GripperConfig) -> np.ndarray:
    """Binary closed state per sample with hysteresis; the first sample decides at the band's middle."""
    closure = np.asarray(closure, dtype=np.float64)
    out = np.zeros(closure.shape[0], dtype=bool)
    if closure.shape[0] == 0:
        return out
    state = bool(closure[0] > (config.close_above + config.open_below) / 2)
    for k, value in enumerate(closure):
        if state and value < config.open_below:
            state = False
        elif not state and value > config.close_above:
            state = True
        out[k] = state
    return out


def close_events(closed: np.ndarray) -> int:
    """Number of open -> closed transitions (the paper's gripper-close events, #grasps)."""
    closed = np.asarray(closed, dtype=bool)
    return int(np.count_nonzero(~closed[:-1] & closed[1:]))


def grasp_command(closed: np.ndarray) -> np.ndarray:
    """The policy's grasp signal: +1 closed, -1 open (float32)."""
    return np.where(np.asarray(closed, dtype=bool), 1.0, -1.0).astype(np.float32)
