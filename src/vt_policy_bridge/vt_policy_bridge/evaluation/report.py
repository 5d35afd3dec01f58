"""Aggregate recorded trials into the paper's table form (Table: real-world evaluation).

Every scored trial is one ``/vt/eval/trial`` record (``vt_msgs/TrialResult``) in an episode's
MCAP. Per condition and task: successes / trials for each sub-stage, the per-task mean
(sub-stage success rates averaged within the task), and the macro-averaged difference against a
baseline condition: the per-task means' differences averaged over the tasks both conditions were
evaluated on, in percentage points (the paper's "+30.3 pp" of Multi-arrows over Baseline).
A collision counts every stage of its trial as failed; unscored trials are left out and counted.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vt_msgs_py.errors import BagError
from vt_policy_bridge.messages import TRIAL_RESULT
from vt_policy_bridge.recorder import TRIAL_TOPIC
from vt_policy_bridge.tasks import load_tasks

_LOG = logging.getLogger('vt.policy.report')


@dataclasses.dataclass(frozen=True)
class TrialRecord:
    """One scored trial."""

    episode_id: str
    task: str
    condition: str
    trial: int
    stages: tuple[str, ...]
    stage_success: dict[str, bool]
    collision: bool
    scored: bool
    source: str = ''

    @classmethod
    def from_message(cls, msg: Any, source: str) -> TrialRecord:
        """From a ``vt_msgs/TrialResult`` (attribute access only, so rclpy objects work too).

        :raises BagError: when the stage successes do not match the stages (one per stage).
        """
        stages = tuple(str(s) for s in msg.stages)
        flags = [bool(v) for v in np.asarray(msg.stage_success).reshape(-1)]
        if len(flags) != len(stages):
            raise BagError(f'{source}: {TRIAL_TOPIC}: trial {msg.episode_id!r} has {len(flags)} stage results for '
                           f'{len(stages)} stages {list(stages)}')
        collision = bool(msg.collision)
        success = dict.fromkeys(stages, False) if collision else dict(zip(stages, flags, strict=True))
        return cls(str(msg.episode_id), str(msg.task), str(msg.condition), int(msg.trial), stages, success, collision,
                   bool(msg.scored), source)


def find_recordings(paths: Iterable[str | Path]) -> list[Path]:
    """Bags under ``paths``: a rosbag2 folder, a .mcap, or a folder of episode folders."""
    found: list[Path] = []
    for raw in paths:
        path = Path(raw)
        if path.is_file() or (path / 'metadata.yaml').exists() or any(path.glob('*.mcap')):
            found.append(path)
        elif path.is_dir():
            found.extend(sorted(p for p in path.iterdir() if p.is_dir() and (
                (p / 'metadata.yaml').exists() or any(p.glob('*.mcap')))))
        else:
            raise BagError(f'{path}: no such recording or folder')
    return found


def load_trials(paths: Iterable[str | Path],
                wrap: Callable[[list[Path]], Iterable[Path]] = iter) -> tuple[list[TrialRecord], int]:
    """All trial records of the recordings under ``paths``; returns (scored records, unscored count).

    A trial recorded twice (same episode id) counts once, its last record winning.

    :param wrap: wraps the list of recordings (a progress bar).
    """
    from vt_msgs_py.bag import open_bag

    by_id: dict[str, TrialRecord] = {}
    for bag in wrap(find_recordings(paths)):
        for message in open_bag(bag, topics=[TRIAL_TOPIC]):
            if message.msgtype != TRIAL_RESULT:
                raise BagError(f'{bag}: {TRIAL_TOPIC} at {message.log_time_ns} ns is a {message.msgtype}, '
                               f'not a {TRIAL_RESULT}')
            record = TrialRecord.from_message(message.decode(), str(bag))
            by_id[record.episode_id] = record
    scored = [r for r in by_id.values() if r.scored]
    return scored, len(by_id) - len(scored)


@dataclasses.dataclass(frozen=True)
class Report:
    """Counts per (condition, task, stage) and the derived rates.

    :param counts: ``(condition, task, stage) -> (successes, trials)``.
    :param stages: task -> its stages in order.
    :param tasks: task order of the table; :param conditions: row order (baseline first).
    """

    counts: dict[tuple[str, str, str], tuple[int, int]]
    stages: dict[str, tuple[str, ...]]
    tasks: tuple[str, ...]
    conditions: tuple[str, ...]
    baseline: str | None
    titles: dict[str, str]

    def rate(self, condition: str, task: str, stage: str) -> float | None:
        successes, trials = self.counts.get((condition, task, stage), (0, 0))
        return successes / trials if trials else None

    def task_mean(self, condition: str, task: str) -> float | None:
        """Mean of the sub-stage success rates of ``task`` (fraction), or None if not evaluated."""
        rates = [self.rate(condition, task, s) for s in self.stages[task]]
        if any(r is None for r in rates):
            return None
        return sum(rates) / len(rates)  # type: ignore[arg-type]

    def macro_difference(self, condition: str) -> float | None:
        """Mean over shared tasks of (task mean - baseline task mean), percentage points."""
        if self.baseline is None:
            return None
        diffs = []
        for task in self.tasks:
            mine, base = self.task_mean(condition, task), self.task_mean(self.baseline, task)
            if mine is not None and base is not None:
                diffs.append(mine - base)
        return 100.0 * sum(diffs) / len(diffs) if diffs else None


def aggregate(records: Sequence[TrialRecord], baseline: str | None = None,
              task_order: Sequence[str] | None = None) -> Report:
    """Count successes per (condition, task, stage)."""
    presets = load_tasks()
    order = list(task_order or presets)
    stages: dict[str, tuple[str, ...]] = {}
    counts: dict[tuple[str, str, str], tuple[int, int]] = {}
    conditions: list[str] = []
    for record in records:
        known = stages.setdefault(record.task, record.stages)
        if known != record.stages:
            raise BagError(f'{record.source}: trial {record.episode_id} of {record.task!r} has stages '
                           f'{list(record.stages)}, other trials {list(known)}')
        if record.condition not in conditions:
            conditions.append(record.condition)
        for stage in record.stages:
            successes, trials = counts.get((record.condition, record.task, stage), (0, 0))
            counts[(record.condition, record.task, stage)] = (successes + int(record.stage_success.get(stage, False)),
                                                             trials + 1)
    tasks = tuple([t for t in order if t in stages] + sorted(t for t in stages if t not in order))
    if baseline is not None:
        if baseline not in conditions:
            raise ValueError(f'baseline condition {baseline!r} has no trials (conditions: {", ".join(conditions)})')
        conditions.remove(baseline)
        conditions.insert(0, baseline)
    titles = {name: preset.title for name, preset in presets.items()}
    return Report(counts, stages, tasks, tuple(conditions), baseline, titles)


def render_markdown(report: Report) -> str:
    """Two tables: successes/trials per sub-task, then per-task means and the macro difference."""
    title = report.titles
    columns = [(t, s) for t in report.tasks for s in report.stages[t]]
    head = ['Method'] + [f'{title.get(t, t)}: {s.capitalize()}' for t, s in columns]
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for condition in report.conditions:
        cells = []
        for task, stage in columns:
            successes, trials = report.counts.get((condition, task, stage), (0, 0))
            cells.append(f'{successes}/{trials}' if trials else '-')
        lines.append(f'| {condition} | ' + ' | '.join(cells) + ' |')
    head2 = ['Method'] + [title.get(t, t) for t in report.tasks] + ['Mean']
    if report.baseline is not None:
        head2.append(f'Δ vs {report.baseline} (pp, macro)')
    lines += ['', '| ' + ' | '.join(head2) + ' |', '|' + '---|' * len(head2)]
    for condition in report.conditions:
        means = [report.task_mean(condition, t) for t in report.tasks]
        shown = [f'{100 * m:.1f}%' if m is not None else '-' for m in means]
        present = [m for m in means if m is not None]
        shown.append(f'{100 * sum(present) / len(present):.1f}%' if present else '-')
        if report.baseline is not None:
            diff = report.macro_difference(condition)
            shown.append('-' if condition == report.baseline or diff is None else f'{diff:+.1f}')
        lines.append(f'| {condition} | ' + ' | '.join(shown) + ' |')
    return '\n'.join(lines) + '\n'


def report_json(report: Report) -> dict[str, Any]:
    """The same numbers as a JSON-able dict (for scripts)."""
    return {
        'baseline': report.baseline,
        'tasks': {t: list(report.stages[t]) for t in report.tasks},
        'conditions': {
            c: {
                'counts': {f'{t}/{s}': list(report.counts.get((c, t, s), (0, 0))) for t in report.tasks
                           for s in report.stages[t]},
                'task_means': {t: report.task_mean(c, t) for t in report.tasks},
                'macro_difference_pp': report.macro_difference(c) if c != report.baseline else None,
            } for c in report.conditions
        },
    }
