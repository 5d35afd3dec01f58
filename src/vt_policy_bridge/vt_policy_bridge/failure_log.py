"""Logging a run of failed calls without flooding the log, and without hiding one.

The servo streams call the arm 100-200 times a second. An arm in an error state (a collision
stop, a fault code) refuses every one of those calls until someone clears it; a full disk
refuses every recorded message. Each failure is counted (the safety layer needs every one), but
a warning per failure is hundreds of lines a second for as long as the bridge runs, which buries
everything else in the console and in ``/rosout``. So a :class:`FailureStreak` logs a failure
when it is the first one, when it is of another kind than the last one logged, and otherwise at
most every :data:`FAILURE_LOG_PERIOD_S`, each line saying what failed since the line before.
Failures after the last line are told by the next call that goes through once that line is due,
or by :meth:`FailureStreak.close` when the caller stops (a recording closed, a stream, a backend or
a worker stopped).
"""

from __future__ import annotations

import collections
import logging

#: while the same failure repeats, it is logged at most this often, seconds
FAILURE_LOG_PERIOD_S = 1.0
#: a failure of another kind is logged at once, but not within this of the last line (two kinds
#: alternating would flood the log again), seconds
NEW_KIND_GAP_S = 0.1


class FailureStreak:
    """The failures of one kind of call: logged as the module docstring says; the end of a streak
    that was logged gets one line too.

    :param logger: where the lines go.
    :param what: what fails, as the lines name it (``'servo setpoint'``, a service name).
    :param level: the failures' level (the end of a streak is INFO).
    """

    def __init__(self, logger: logging.Logger, what: str, level: int = logging.WARNING) -> None:
        self.logger, self.what, self.level = logger, what, level
        #: failures since the call last went through
        self.count = 0
        self._last_s: float | None = None  # when a line was last logged (the caller's clock)
        self._kind: str | None = None  # the kind of failure that line was about
        self._since: collections.Counter[str] = collections.Counter()  # kinds not logged since then
        self._logged_streak = False  # the current streak has a line

    def failed(self, now_s: float, error: str, kind: str | None = None) -> None:
        """One more failure at ``now_s`` (the caller's clock, seconds; a clock stepped back logs at once).

        :param error: the failure, as the line shows it.
        :param kind: what makes two failures the same (default ``error``), e.g. ``'ret 1'``.
        """
        kind = error if kind is None else kind
        self.count += 1
        last = self._last_s
        waited = None if last is None or now_s < last else now_s - last
        due = waited is None or waited >= FAILURE_LOG_PERIOD_S or (kind != self._kind and waited >= NEW_KIND_GAP_S)
        if not due:
            self._since[kind] += 1
            return
        since = self._untold()
        self.logger.log(self.level, '%s failed (%d in a row%s): %s', self.what, self.count,
                        f'; since the last line: {since}' if since else '', error)
        self._last_s, self._kind, self._since, self._logged_streak = now_s, kind, collections.Counter(), True

    def succeeded(self, now_s: float | None = None) -> None:
        """The call went through at ``now_s``: the streak, if there was one, is over (said, when it was
        logged). Failures not logged yet are summed up once their line is due: a streak that ended
        before its next line would otherwise never be told."""
        if self._since and now_s is not None:
            last = self._last_s
            if last is None or now_s < last or now_s - last >= FAILURE_LOG_PERIOD_S:
                self.logger.log(self.level, '%s failed %d more time(s) since the last line: %s', self.what,
                                sum(self._since.values()), self._untold())
                self._last_s, self._since = now_s, collections.Counter()
        if self.count and self._logged_streak:
            self.logger.info('%s goes through again, after %d failed in a row', self.what, self.count)
        self.count, self._logged_streak = 0, False

    def close(self) -> None:
        """The caller stops calling (a recording closed, a stream or a backend stopped): failures not
        told yet are told now, since no later call will bring their line."""
        if self._since:
            self.logger.log(self.level, '%s failed %d more time(s) since the last line, before it stopped: %s',
                            self.what, sum(self._since.values()), self._untold())
            self._since = collections.Counter()

    def _untold(self) -> str:
        """The failures not logged since the last line, by kind (``'ret 1 x99, ret 9 x1'``)."""
        return ', '.join(f'{kind} x{n}' for kind, n in self._since.items())
