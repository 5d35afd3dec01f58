"""Running replay jobs: in this process for one input, across worker processes for several.

Workers report progress (messages read) through a queue; the parent drives one tqdm bar over
the total message count of every input, so a long batch shows one honest ETA.
"""

from __future__ import annotations

import ctypes
import logging
import multiprocessing
import queue
import sys
from collections.abc import Callable, Sequence
from typing import Any

from tqdm import tqdm

from vt_msgs_py.bag import bag_info
from vt_msgs_py.errors import VtError
from vt_overlay.replay import ReplayJob, ReplayStats, replay_job

_progress_queue: Any = None
_log = logging.getLogger(__name__)
#: glibc mallopt parameters: M_TRIM_THRESHOLD, M_MMAP_THRESHOLD
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
KEEP_BYTES = 256 << 20


def steady_allocator() -> bool:
    """Keep freed frame-sized buffers in this process's heap (glibc): no page faults per frame.

    Replay allocates and frees buffers of a frame's size many times per frame (decompressed
    chunks, message bytes, the writer's chunk buffers). glibc hands such blocks to ``mmap`` and
    back to the OS on free, so every frame faults its pages in again: measured 200-900 minor
    faults per 640x480 frame, 10-30 % of the replay's CPU time, and most of its run-to-run
    spread. Raising the mmap and trim thresholds keeps the memory (bounded by the largest
    working set) instead. Returns whether the setting took (False off glibc).
    """
    if not sys.platform.startswith('linux'):
        return False
    try:
        libc = ctypes.CDLL(None)
        ok = bool(libc.mallopt(_M_MMAP_THRESHOLD, 32 << 20)) and bool(libc.mallopt(_M_TRIM_THRESHOLD, KEEP_BYTES))
    except (OSError, AttributeError) as exc:  # not glibc: nothing to tune, and nothing wrong
        _log.debug('allocator left as it is: %s', exc)
        return False
    return ok


def _init_worker(progress: Any) -> None:
    global _progress_queue
    _progress_queue = progress
    steady_allocator()


def _report(count: int) -> None:
    if _progress_queue is not None and count:
        _progress_queue.put(count)


def _run_in_worker(job: ReplayJob) -> ReplayStats:
    return replay_job(job, _report)


class ReplayBatchError(VtError):
    """Some inputs of a batch failed (each one was logged); the others finished.

    :ivar failures: the errors, in job order.
    :ivar stats: the stats of the inputs that finished, in job order.
    """

    def __init__(self, failures: list[VtError], stats: list[ReplayStats], total: int) -> None:
        self.failures, self.stats = failures, stats
        super().__init__(f'{len(failures)} of {total} inputs failed; the first: {failures[0]}')


def run_replay(jobs: Sequence[ReplayJob], processes: int = 1, show_progress: bool = True) -> list[ReplayStats]:
    """Run every job; ``processes`` > 1 spreads inputs over that many worker processes.

    An input that fails (a bad recording, one the rig does not fit) does not stop the batch:
    each failure is logged (in job order) and the other inputs finish.

    :return: the stats in job order.
    :raises VtError: the error of a single job.
    :raises ReplayBatchError: some jobs of several failed (it holds the others' stats).
    """
    steady_allocator()
    total = sum(bag_info(job.input).message_count for job in jobs)
    bar = tqdm(total=total, unit='msg', desc='replay', disable=not show_progress, leave=False)
    failures: list[VtError] = []

    def failed(exc: VtError) -> None:
        if len(jobs) > 1:  # a single input's failure is the caller's to report
            _log.error('%s', exc)
        failures.append(exc)

    try:
        if processes <= 1 or len(jobs) == 1:
            results: list[ReplayStats] = []
            for job in jobs:
                try:
                    results.append(replay_job(job, bar.update))
                except VtError as exc:
                    failed(exc)
        else:
            results = _run_in_pool(jobs, processes, bar, failed)
    finally:
        bar.close()
    if failures:
        if len(jobs) == 1:
            raise failures[0]
        raise ReplayBatchError(failures, results, len(jobs))
    return results


def _run_in_pool(jobs: Sequence[ReplayJob], processes: int, bar: tqdm,
                 failed: Callable[[VtError], None]) -> list[ReplayStats]:
    context = multiprocessing.get_context('spawn')
    progress = context.Queue()
    with context.Pool(min(processes, len(jobs)), initializer=_init_worker, initargs=(progress,)) as pool:
        pending = [pool.apply_async(_run_in_worker, (job,)) for job in jobs]
        results: list[ReplayStats] = []
        for result in pending:
            while not result.ready():
                try:
                    bar.update(progress.get(timeout=0.1))
                except queue.Empty:
                    continue
            try:
                results.append(result.get())
            except VtError as exc:
                failed(exc)
        while True:
            try:
                bar.update(progress.get_nowait())
            except queue.Empty:
                break
        return results
