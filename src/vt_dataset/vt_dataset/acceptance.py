"""The paper's demonstration acceptance criterion (Appendix F.2).

A demonstration is accepted when (i) the operator performed at least one gripper open -> close
transition during the episode and (ii) at least 5 non-paused control steps remain after trimming
the leading idle frames, an idle step being one whose translation is below 0.5 mm *and* whose
rotation is below 0.5 degrees. No success label enters: the paper found that an offline review
biased the data towards short trajectories.

Steps are the intervals between consecutive control ticks, so an episode of N ticks has N - 1
steps; trimming ``m`` leading idle steps drops the first ``m`` ticks, and the exported episode
keeps one frame per remaining step (frame k observes tick k, its action moves to tick k + 1).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from vt_dataset.gripper import GripperConfig, close_events, closed_states
from vt_dataset.trajectory import Trajectory, step_motion


@dataclasses.dataclass(frozen=True)
class AcceptanceCriteria:
    """Thresholds of the criterion; the defaults are the paper's.

    :param min_close_events: open -> close transitions required in the whole episode.
    :param min_active_steps: non-idle steps required after the leading idle trim.
    :param idle_translation_m: a step moving less than this (metres) ...
    :param idle_rotation_rad: ... and turning less than this (radians) is idle.
    """

    min_close_events: int = 1
    min_active_steps: int = 5
    idle_translation_m: float = 0.5e-3
    idle_rotation_rad: float = math.radians(0.5)


@dataclasses.dataclass(frozen=True)
class Acceptance:
    """The verdict on one episode and the numbers behind it.

    :param leading_idle: idle steps trimmed from the start (= ticks dropped).
    :param steps: control steps kept after the trim (the exported episode length).
    :param active_steps: non-idle steps among those kept.
    :param close_events: open -> close transitions over the whole episode.
    :param reasons: why it was rejected (empty when accepted).
    """

    accepted: bool
    reasons: tuple[str, ...]
    close_events: int
    leading_idle: int
    steps: int
    active_steps: int


def idle_steps(trajectory: Trajectory, criteria: AcceptanceCriteria) -> np.ndarray:
    """(N-1,) bool: step k (tick k -> k+1) is idle."""
    translation, rotation = step_motion(trajectory)
    return (translation < criteria.idle_translation_m) & (rotation < criteria.idle_rotation_rad)


def leading_idle_count(idle: np.ndarray) -> int:
    """Number of idle steps before the first moving one (all of them if none moves)."""
    idle = np.asarray(idle, dtype=bool)
    moving = np.flatnonzero(~idle)
    return int(moving[0]) if moving.size else int(idle.shape[0])


def evaluate(
    trajectory: Trajectory,
    gripper: GripperConfig | None = None,
    criteria: AcceptanceCriteria | None = None,
) -> Acceptance:
    """Apply the criterion to a trajectory on the control grid.

    :param trajectory: poses and closure at the control ticks (see :func:`~vt_dataset.trajectory.control_grid`).
    """
    gripper = gripper or GripperConfig()
    criteria = criteria or AcceptanceCriteria()
    closed = closed_states(trajectory.gripper, gripper)
    events = close_events(closed)
    idle = idle_steps(trajectory, criteria) if len(trajectory) > 1 else np.zeros(0, dtype=bool)
    lead = leading_idle_count(idle)
    kept = idle[lead:]
    active = int(np.count_nonzero(~kept))
    reasons: list[str] = []
    if events < criteria.min_close_events:
        reasons.append(
            f'{events} gripper open->close transition(s), need {criteria.min_close_events}'
        )
    if active < criteria.min_active_steps:
        reasons.append(
            f'{active} non-paused step(s) after trimming {lead} leading idle step(s), '
            f'need {criteria.min_active_steps}'
        )
    return Acceptance(
        accepted=not reasons,
        reasons=tuple(reasons),
        close_events=events,
        leading_idle=lead,
        steps=int(kept.shape[0]),
        active_steps=active,
    )
