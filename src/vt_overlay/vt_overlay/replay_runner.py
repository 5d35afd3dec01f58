"""Running replay jobs: in this process for one input, across worker processes for several.

Workers report progress (messages read) through a queue; the parent drives one tqdm bar over
the total message count of every input, so a long batch shows one honest ETA.
"""

from __future__ import annotations

import multiprocessing
import queue
from collections.abc import Sequence
from typing import Any

from tqdm import tqdm

from vt_msgs_py.bag import bag_info
from vt_overlay.replay import ReplayJob, ReplayStats, replay_job

_progress_queue: Any = None


def _init_worker(progress: Any) -> None:
    global _progress_queue
    _progress_queue = progress


def _report(count: int) -> None:
    if _progress_queue is not None and count:
        _progress_queue.put(count)


def _run_in_worker(job: ReplayJob) -> ReplayStats:
    return replay_job(job, _report)


def run_replay(jobs: Sequence[ReplayJob], processes: int = 1, show_progress: bool = True) -> list[ReplayStats]:
    """Run every job; ``processes`` > 1 spreads inputs over that many worker processes.

    :return: the stats in job order.
    :raises VtError: the first job that failed (the others still finish).
    """
    total = sum(bag_info(job.input).message_count for job in jobs)
    bar = tqdm(total=total, unit='msg', desc='replay', disable=not show_progress, leave=False)
    try:
        if processes <= 1 or len(jobs) == 1:
            return [replay_job(job, bar.update) for job in jobs]
        context = multiprocessing.get_context('spawn')
        progress = context.Queue()
        with context.Pool(min(processes, len(jobs)), initializer=_init_worker, initargs=(progress,)) as pool:
            pending = pool.map_async(_run_in_worker, list(jobs))
            while not pending.ready():
                try:
                    bar.update(progress.get(timeout=0.1))
                except queue.Empty:
                    continue
            while True:
                try:
                    bar.update(progress.get_nowait())
                except queue.Empty:
                    break
            return pending.get()
    finally:
        bar.close()
