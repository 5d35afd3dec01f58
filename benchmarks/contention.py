"""What else wanted the core while a benchmark timed: printed beside its medians.

The overlay benchmarks pin themselves to one core and compare approaches by ratio. Another
process scheduled on that core does not slow every approach alike: it evicts the caches, and
an approach made of many small steps (ours) loses more per frame than one bound by full-frame
memory traffic (the naive ones), so a ratio read on a busy machine is worse than the same code
on a quiet one. Rather than leave the reader to guess, the script says how often the kernel
took the core away from it for another task, a process or a kernel thread (involuntary context
switches, ``getrusage``), how much time the hypervisor took from that core (``steal`` in
``/proc/stat``: on a virtual machine the host can run something else on the physical core,
which no process list shows) and the load average it saw, so a run disturbed by other work can
be told from a quiet one. Steal lengthens wall-clock timings (the frame benchmark); CPU-time
ones (replay) see it only as caches gone cold.
"""

from __future__ import annotations

import os
import resource
import time
from pathlib import Path

#: /proc/stat counts in USER_HZ ticks
_TICK_S = 1.0 / (os.sysconf('SC_CLK_TCK') if hasattr(os, 'sysconf') else 100)


def _steal_ticks(cpus: set[int]) -> int | None:
    """Steal time of ``cpus`` so far (ticks), or None where /proc/stat does not say (not Linux, old kernels)."""
    try:
        lines = Path('/proc/stat').read_text().splitlines()
    except OSError:
        return None
    total, seen = 0, 0
    for line in lines:
        name, *fields = line.split()
        if name.startswith('cpu') and name[3:].isdigit() and int(name[3:]) in cpus and len(fields) >= 8:
            total += int(fields[7])
            seen += 1
    return total if seen else None


class Contention:
    """Counts this process's involuntary context switches and its cores' steal time over a ``with`` block."""

    def __init__(self) -> None:
        self.preempted = 0
        self.seconds = 0.0
        self.steal_s: float | None = None
        self.load = (0.0, 0.0)

    def __enter__(self) -> Contention:
        self._cpus = os.sched_getaffinity(0) if hasattr(os, 'sched_getaffinity') else set()
        self._switches = resource.getrusage(resource.RUSAGE_SELF).ru_nivcsw
        self._steal = _steal_ticks(self._cpus)
        self._start = time.monotonic()
        self._load_before = os.getloadavg()[0]
        return self

    def __exit__(self, *exc: object) -> None:
        self.preempted = resource.getrusage(resource.RUSAGE_SELF).ru_nivcsw - self._switches
        self.seconds = time.monotonic() - self._start
        steal = _steal_ticks(self._cpus)
        self.steal_s = None if steal is None or self._steal is None else (steal - self._steal) * _TICK_S
        self.load = (self._load_before, os.getloadavg()[0])

    def line(self) -> str:
        """One line for the report: preemptions, hypervisor steal and the 1-minute load average."""
        rate = self.preempted / self.seconds if self.seconds > 0 else 0.0
        steal = 'unknown' if self.steal_s is None else f'{self.steal_s * 1e3:.0f} ms'
        return (f'contention: preempted {self.preempted} times in {self.seconds:.0f} s ({rate:.1f}/s);'
                f' hypervisor steal on this core {steal};'
                f' 1-minute load average {self.load[0]:.2f} -> {self.load[1]:.2f} on {os.cpu_count()} cores,'
                f' this benchmark included')
