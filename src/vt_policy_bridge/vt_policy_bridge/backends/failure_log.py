"""Logging a run of failed robot calls without flooding the log.

The servo streams call the arm 100-200 times a second. An arm in an error state (a collision
stop, a fault code) refuses every one of those calls until someone clears it: each refusal is
counted (the safety layer needs every one), but a warning per refusal is 200 lines a second for
as long as the bridge runs, which buries everything else in the console and in ``/rosout``.
"""

from __future__ import annotations

import logging
import math

#: while every call fails, the failure is logged at most this often, seconds
FAILURE_LOG_PERIOD_S = 1.0


class FailureStreak:
    """The failures of one kind of call since it last went through: the first one of a streak is
    logged, then at most every :data:`FAILURE_LOG_PERIOD_S`, and the end of the streak once.

    :param logger: where the lines go.
    :param what: what fails, as the lines name it (``'servo setpoint'``, a service name).
    """

    def __init__(self, logger: logging.Logger, what: str) -> None:
        self.logger, self.what = logger, what
        #: failures since the call last went through
        self.count = 0
        self._logged_s = -math.inf

    def failed(self, now_s: float, error: str) -> None:
        """One more failure at ``now_s`` (the caller's clock, seconds)."""
        self.count += 1
        if now_s - self._logged_s >= FAILURE_LOG_PERIOD_S:
            self._logged_s = now_s
            self.logger.warning('%s failed (%d in a row): %s', self.what, self.count, error)

    def succeeded(self) -> None:
        """The call went through: the streak, if there was one, is over."""
        if self.count:
            self.logger.info('%s goes through again, after %d failed in a row', self.what, self.count)
        self.count, self._logged_s = 0, -math.inf
