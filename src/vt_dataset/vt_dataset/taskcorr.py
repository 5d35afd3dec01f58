"""Correlating task properties with the per-task overlay benefit Δ (Appendix C.4's table).

The Δ table is a CSV with a ``task`` column (the task string of the recordings, matched exactly,
then case-insensitively), a ``delta`` column and optionally ``headroom`` (1 - plain success).
Every other numeric column is one more predictor. Each predictor gets a raw Pearson r against Δ
and, when a control column is present, the partial r after regressing the control out of both.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from vt_dataset.correlation import Correlation, partial, pearson
from vt_dataset.errors import TableError
from vt_dataset.taskstats import TaskStats

#: Appendix C.4's properties: label -> TaskStats attribute.
PROPERTIES = {
    '#grasps': 'grasps_median',
    'trajectory length': 'trajectory_length',
    '%contact': 'contact_percent',
    '#contact onsets': 'contact_onsets',
}
CORRELATION_HEADER = ('feature', 'n', 'r', 'p', 'partial_r', 'partial_p')


@dataclasses.dataclass(frozen=True)
class DeltaTable:
    """Per-task values from the Δ CSV: ``values[task][column]``, plus the columns in file order."""

    source: str
    columns: tuple[str, ...]
    values: dict[str, dict[str, float]]

    def lookup(self, task: str) -> dict[str, float] | None:
        if task in self.values:
            return self.values[task]
        folded = {k.casefold(): v for k, v in self.values.items()}
        return folded.get(task.casefold())


def load_delta_table(path: str | Path, delta_column: str = 'delta') -> DeltaTable:
    """Read the Δ CSV; a missing column or a non-numeric cell fails naming file, line and column."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise TableError(str(path), 0, f'cannot read: {exc.strerror}') from None
    reader = csv.DictReader(text.splitlines())
    columns = tuple(c.strip() for c in (reader.fieldnames or ()))
    for required in ('task', delta_column):
        if required not in columns:
            raise TableError(str(path), 1, f'no {required!r} column (columns: {", ".join(columns) or "none"})')
    values: dict[str, dict[str, float]] = {}
    text_columns: set[str] = set()
    for line, raw in enumerate(reader, start=2):
        row = {k.strip(): (v or '').strip() for k, v in raw.items() if k is not None}
        task = row.pop('task')
        if not task:
            raise TableError(str(path), line, 'empty task name')
        if task in values:
            raise TableError(str(path), line, f'task {task!r} appears twice')
        parsed: dict[str, float] = {}
        for column, cell in row.items():
            if cell == '':
                parsed[column] = math.nan
                continue
            try:
                parsed[column] = float(cell)
            except ValueError:
                if column == delta_column:
                    raise TableError(str(path), line, f'{column}: {cell!r} is not a number') from None
                text_columns.add(column)  # a text column (e.g. a suite name) is not a predictor
        values[task] = parsed
    for row in values.values():
        for column in text_columns:
            row.pop(column, None)
    return DeltaTable(str(path), tuple(c for c in columns if c != 'task' and c not in text_columns), values)


@dataclasses.dataclass(frozen=True)
class CorrelationRow:
    feature: str
    raw: Correlation
    partial: Correlation | None


def correlate(
    stats: Sequence[TaskStats],
    table: DeltaTable,
    delta_column: str = 'delta',
    control: str | None = 'headroom',
) -> tuple[list[CorrelationRow], list[str]]:
    """Raw and partial correlations of every property with Δ across the tasks in both inputs.

    :param control: Δ-table column regressed out for the partial correlations (skipped when absent).
    :return: the rows, and the task names that were in only one of the inputs.
    """
    by_task = {s.task: s for s in stats if s.task != 'All'}
    matched = [(s, table.lookup(t)) for t, s in by_task.items()]
    unmatched = [t for (t, _), (_, v) in zip(by_task.items(), matched, strict=True) if v is None]
    pairs = [(s, v) for s, v in matched if v is not None]
    known = {s.task.casefold() for s, _ in pairs}
    unmatched += [t for t in table.values if t.casefold() not in known]
    delta = np.array([v.get(delta_column, math.nan) for _, v in pairs])
    use_control = control is not None and control in table.columns
    ctrl = np.array([v.get(control, math.nan) for _, v in pairs]) if use_control else None
    features: list[tuple[str, np.ndarray]] = []
    if use_control:
        features.append((str(control), ctrl))
    for label, attribute in PROPERTIES.items():
        features.append((label, np.array([getattr(s, attribute) for s, _ in pairs], dtype=np.float64)))
    for column in table.columns:
        if column in (delta_column, control):
            continue
        features.append((column, np.array([v.get(column, math.nan) for _, v in pairs])))
    rows = []
    for label, values in features:
        raw = pearson(values, delta)
        part = None
        if use_control and label != control:
            part = partial(values, delta, ctrl.reshape(-1, 1))
        rows.append(CorrelationRow(label, raw, part))
    return rows, unmatched


def correlation_rows(rows: Sequence[CorrelationRow]) -> list[list[object]]:
    """Rows for :data:`CORRELATION_HEADER`."""
    out = []
    for row in rows:
        part = row.partial
        out.append([row.feature, row.raw.n, row.raw.r, row.raw.p,
                    math.nan if part is None else part.r, math.nan if part is None else part.p])
    return out
