"""What else wanted the core while a benchmark timed: printed beside its medians.

The overlay benchmarks pin themselves to one core and compare approaches by ratio. Another
process scheduled on that core does not slow every approach alike: it evicts the caches, and
an approach made of many small steps (ours) loses more per frame than one bound by full-frame
memory traffic (the naive ones), so a ratio read on a busy machine is worse than the same code
on a quiet one. Rather than leave the reader to guess, the script says how often the kernel
took the core away from it (involuntary context switches, ``getrusage``) and the load average
it saw, so a run disturbed by other work can be told from a quiet one.
"""

from __future__ import annotations

import os
import resource
import time


class Contention:
    """Counts this process's involuntary context switches over a ``with`` block."""

    def __init__(self) -> None:
        self.preempted = 0
        self.seconds = 0.0
        self.load = (0.0, 0.0)

    def __enter__(self) -> Contention:
        self._switches = resource.getrusage(resource.RUSAGE_SELF).ru_nivcsw
        self._start = time.monotonic()
        self._load_before = os.getloadavg()[0]
        return self

    def __exit__(self, *exc: object) -> None:
        self.preempted = resource.getrusage(resource.RUSAGE_SELF).ru_nivcsw - self._switches
        self.seconds = time.monotonic() - self._start
        self.load = (self._load_before, os.getloadavg()[0])

    def line(self) -> str:
        """One line for the report: preemptions per second and the 1-minute load average."""
        rate = self.preempted / self.seconds if self.seconds > 0 else 0.0
        return (f'contention: preempted {self.preempted} times in {self.seconds:.0f} s ({rate:.1f}/s);'
                f' 1-minute load average {self.load[0]:.2f} -> {self.load[1]:.2f} on'
                f' {os.cpu_count()} cores, this benchmark included')
