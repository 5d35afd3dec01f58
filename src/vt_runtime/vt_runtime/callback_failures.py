"""Failed callbacks, counted per label and logged without flooding: what a long run keeps of them.

Both executors (the in-process one and the rclpy adapter's) keep spinning when a callback
raises. A node whose callback fails on every message -- a malformed stream, a bug hit at 30 Hz
-- then fails for hours, and what is kept of each failure must not grow with the run: an
exception holds its traceback, and the traceback every local of the failed call (an image, a
message). A list of them grows by a frame-sized allocation per failure at the frame rate. So this keeps the
count per label, the first :data:`KEEP` failures whole (for the run's summary), and tells the
caller what to log: the first failure of each label with its traceback, then at most one line
per label every :data:`LOG_PERIOD_S`, saying how many went unlogged in between.
"""

from __future__ import annotations

import collections
import time
from collections.abc import Callable, Iterator, Sequence
from typing import NamedTuple, overload

#: failures kept whole (label, exception), the first ones of the run
KEEP = 10
#: after the first failure of a label, at most one log line per label in this period, seconds
LOG_PERIOD_S = 5.0

Failure = tuple[str, BaseException]


class LogLine(NamedTuple):
    """What to log for a failure just counted."""

    text: str
    #: the first failure of its label: log it with its traceback
    first: bool


class CallbackFailures(Sequence[Failure]):
    """Every callback failure of a run, counted; a sequence of the first :data:`KEEP` of them.

    :param keep: failures kept whole.
    :param log_period_s: quiet period per label after a logged failure, seconds.
    :param clock: monotonic seconds (a test passes its own).
    """

    def __init__(self, keep: int = KEEP, log_period_s: float = LOG_PERIOD_S,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self._keep = keep
        self._period = log_period_s
        self._clock = clock
        self._kept: list[Failure] = []
        self._counts: collections.Counter[str] = collections.Counter()
        self._logged_at: dict[str, float] = {}
        self._unlogged: collections.Counter[str] = collections.Counter()

    def add(self, label: str, exc: BaseException) -> LogLine | None:
        """Count a failure of the callback ``label``; the line to log now, or None (quiet period)."""
        self._counts[label] += 1
        if len(self._kept) < self._keep:
            self._kept.append((label, exc))
        now = self._clock()
        last = self._logged_at.get(label)
        if last is not None and now - last < self._period:
            self._unlogged[label] += 1
            return None
        self._logged_at[label] = now
        text = f'{label} failed: {type(exc).__name__}: {exc}'
        unlogged = self._unlogged.pop(label, 0)
        if unlogged:
            text += f' ({unlogged} more failure{"s" if unlogged > 1 else ""} of it since the last line,' \
                    f' {self._counts[label]} in all)'
        return LogLine(text, last is None)

    @property
    def total(self) -> int:
        """Failures counted, kept or not."""
        return self._counts.total()

    @property
    def counts(self) -> dict[str, int]:
        """Failures per callback label."""
        return dict(self._counts)

    def summary(self, limit: int = KEEP) -> list[str]:
        """Lines for a run's summary: the first ``limit`` failures, then how many more and where."""
        lines = [f'FAILED {label}: {type(exc).__name__}: {exc}' for label, exc in self._kept[:limit]]
        shown = len(lines)
        if self.total > shown:
            per_label = ', '.join(f'{label}: {n}' for label, n in self._counts.most_common())
            lines.append(f'... and {self.total - shown} more callback failures ({per_label})')
        return lines

    # --- the kept failures, as a sequence ------------------------------------------------------
    @overload
    def __getitem__(self, index: int) -> Failure: ...

    @overload
    def __getitem__(self, index: slice) -> list[Failure]: ...

    def __getitem__(self, index: int | slice) -> Failure | list[Failure]:
        return self._kept[index]

    def __len__(self) -> int:
        return len(self._kept)

    def __iter__(self) -> Iterator[Failure]:
        return iter(self._kept)

    def __repr__(self) -> str:
        return f'CallbackFailures(total={self.total}, counts={self.counts})'
