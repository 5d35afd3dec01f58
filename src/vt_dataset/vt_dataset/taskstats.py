"""Per-task demonstration statistics (Appendix F.2) and task properties (Appendix C.4).

Lengths are counted in control steps after acceptance and the leading idle trim, durations are
steps / fps (the paper's 131 steps = 13.1 s at 10 Hz). Task properties follow Appendix C.4:
#grasps is the *median* number of gripper-close events per demonstration, trajectory length the
mean length in steps, %contact the mean fraction of steps in contact, #contact onsets the mean
number of no-contact -> contact transitions per trajectory. Standard deviations are sample
standard deviations (ddof = 1; 0 for a single episode).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Sequence

import numpy as np

from vt_dataset.acceptance import Acceptance


@dataclasses.dataclass(frozen=True)
class EpisodeSummary:
    """What statistics need to know about one recorded episode.

    :param source: the recording (path as given).
    :param task: the episode's task string (its prompt).
    :param fps: control rate of the steps, Hz.
    :param contact: (steps,) bool per kept step, True when any taxel exceeds the contact
        threshold; ``None`` when the recording has no taxels.
    """

    source: str
    task: str
    operator: str
    fps: float
    acceptance: Acceptance
    contact: np.ndarray | None = None

    @property
    def contact_fraction(self) -> float:
        if self.contact is None or self.contact.size == 0:
            return math.nan
        return float(np.mean(self.contact))

    @property
    def contact_onsets(self) -> int | None:
        if self.contact is None:
            return None
        c = np.asarray(self.contact, dtype=bool)
        return int(np.count_nonzero(~c[:-1] & c[1:]))


@dataclasses.dataclass(frozen=True)
class TaskStats:
    """One row of the demonstration-statistics table plus the task's C.4 properties."""

    task: str
    n: int
    rejected: int
    steps_mean: float
    steps_std: float
    steps_min: int
    steps_max: int
    seconds_mean: float
    seconds_std: float
    seconds_min: float
    seconds_max: float
    grasps_median: float
    trajectory_length: float
    contact_percent: float
    contact_onsets: float


def _std(values: np.ndarray) -> float:
    return float(np.std(values, ddof=1)) if values.size > 1 else 0.0 if values.size else math.nan


def _row(task: str, accepted: Sequence[EpisodeSummary], rejected: int) -> TaskStats:
    steps = np.array([e.acceptance.steps for e in accepted], dtype=np.float64)
    seconds = np.array([e.acceptance.steps / e.fps for e in accepted], dtype=np.float64)
    grasps = np.array([e.acceptance.close_events for e in accepted], dtype=np.float64)
    fractions = np.array([e.contact_fraction for e in accepted], dtype=np.float64)
    onsets = np.array([np.nan if e.contact_onsets is None else e.contact_onsets for e in accepted], dtype=np.float64)
    empty = steps.size == 0
    return TaskStats(
        task=task,
        n=int(steps.size),
        rejected=rejected,
        steps_mean=math.nan if empty else float(steps.mean()),
        steps_std=_std(steps),
        steps_min=0 if empty else int(steps.min()),
        steps_max=0 if empty else int(steps.max()),
        seconds_mean=math.nan if empty else float(seconds.mean()),
        seconds_std=_std(seconds),
        seconds_min=math.nan if empty else float(seconds.min()),
        seconds_max=math.nan if empty else float(seconds.max()),
        grasps_median=math.nan if empty else float(np.median(grasps)),
        trajectory_length=math.nan if empty else float(steps.mean()),
        contact_percent=_nanmean(fractions) * 100.0,
        contact_onsets=_nanmean(onsets),
    )


def _nanmean(values: np.ndarray) -> float:
    finite = values[np.isfinite(values)]
    return float(finite.mean()) if finite.size else math.nan


def task_stats(episodes: Iterable[EpisodeSummary], all_row: bool = True) -> list[TaskStats]:
    """One row per task (in first-seen order) over accepted episodes, plus an 'All' row."""
    episodes = list(episodes)
    tasks: dict[str, list[EpisodeSummary]] = {}
    for episode in episodes:
        tasks.setdefault(episode.task, []).append(episode)
    rows = []
    for task, group in tasks.items():
        accepted = [e for e in group if e.acceptance.accepted]
        rows.append(_row(task, accepted, len(group) - len(accepted)))
    if all_row and len(tasks) > 1:
        accepted = [e for e in episodes if e.acceptance.accepted]
        rows.append(_row('All', accepted, len(episodes) - len(accepted)))
    return rows


STATS_HEADER = (
    'task', 'n', 'rejected', 'steps_mean', 'steps_std', 'steps_min', 'steps_max',
    'seconds_mean', 'seconds_std', 'seconds_min', 'seconds_max', 'grasps_median', 'trajectory_length', 'contact_percent', 'contact_onsets',
)


def stats_rows(rows: Sequence[TaskStats]) -> list[list[object]]:
    """Rows for :data:`STATS_HEADER` (CSV and text table)."""
    return [[getattr(r, name) for name in STATS_HEADER] for r in rows]
