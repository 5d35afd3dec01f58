"""Baseline, re-zero futures, scale and clipping."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from vt_sensor_driver.errors import ZeroAbortedError
from vt_sensor_driver.normalization import Normalizer

SHAPE = (2, 3, 3)


def test_baseline_from_the_first_samples_then_subtracted() -> None:
    norm = Normalizer(SHAPE, counts_to_microtesla=0.5, baseline_samples=4)
    results = [norm.process(np.full(SHAPE, float(v))) for v in (10, 20, 30, 40)]
    assert [r[0] is None for r in results] == [True, True, True, False]  # nothing before the baseline exists
    assert np.allclose(norm.baseline(), 12.5)  # mean of 5, 10, 15, 20 uT
    raw, normalized = norm.process(np.full(SHAPE, 100.0))
    assert np.allclose(raw, 50.0 - 12.5) and normalized is None


def test_zero_baseline_samples_passes_counts_times_factor() -> None:
    norm = Normalizer(SHAPE, 0.25, 0)
    raw, _ = norm.process(np.full(SHAPE, 8.0))
    assert np.allclose(raw, 2.0)
    with pytest.raises(ValueError, match='baseline_samples is 0'):
        norm.request_zero()


def test_scale_and_clip() -> None:
    scale = np.full(SHAPE, 10.0)
    scale[0, 0, 0] = 1.0
    norm = Normalizer(SHAPE, 1.0, 1, scale)
    norm.process(np.zeros(SHAPE))
    raw, normalized = norm.process(np.full(SHAPE, 5.0))
    assert np.allclose(raw, 5.0)
    assert normalized[0, 0, 0] == 1.0  # 5 / 1 clipped
    assert np.allclose(normalized.ravel()[1:], 0.5)
    _, normalized = norm.process(np.full(SHAPE, -50.0))
    assert np.all(normalized == -1.0)


def test_rejects_bad_scale() -> None:
    with pytest.raises(ValueError, match='positive'):
        Normalizer(SHAPE, 1.0, 1, np.zeros(SHAPE))
    with pytest.raises(ValueError, match='shape'):
        Normalizer(SHAPE, 1.0, 1, np.ones((2, 3)))


def test_zero_completes_when_the_new_baseline_is_in_force() -> None:
    norm = Normalizer(SHAPE, 1.0, 3)
    for _ in range(3):
        norm.process(np.full(SHAPE, 1.0))
    future = norm.request_zero()
    second = norm.request_zero()  # shares the collection
    raw, _ = norm.process(np.full(SHAPE, 7.0))
    assert not future.done() and np.allclose(raw, 6.0)  # old baseline still in force meanwhile
    norm.process(np.full(SHAPE, 7.0))
    assert not future.done()
    raw, _ = norm.process(np.full(SHAPE, 7.0))
    assert future.done() and second.done()
    assert np.allclose(future.result(), 7.0)
    assert np.allclose(raw, 0.0)  # the sample that completed it is already zeroed
    assert norm.baselines_taken == 2


def test_withdrawn_zero_keeps_the_old_baseline() -> None:
    norm = Normalizer(SHAPE, 1.0, 2)
    norm.process(np.zeros(SHAPE))
    norm.process(np.zeros(SHAPE))
    future = norm.request_zero()
    norm.process(np.full(SHAPE, 9.0))
    norm.withdraw(future)
    assert not norm.collecting
    for _ in range(5):
        raw, _ = norm.process(np.full(SHAPE, 9.0))
    assert np.allclose(raw, 9.0) and not future.done()


def test_cancel_pending_fails_waiters() -> None:
    norm = Normalizer(SHAPE, 1.0, 2)
    future = norm.request_zero()
    norm.cancel_pending('shutting down')
    with pytest.raises(ZeroAbortedError, match='shutting down'):
        future.result()


def test_concurrent_process_and_zero() -> None:
    norm = Normalizer(SHAPE, 1.0, 5)
    stop = threading.Event()

    def feed() -> None:
        while not stop.is_set():
            norm.process(np.full(SHAPE, 3.0))

    thread = threading.Thread(target=feed)
    thread.start()
    try:
        futures = [norm.request_zero() for _ in range(20)]
        for future in futures:
            while not future.done():
                pass
            assert np.allclose(future.result(), 3.0)
    finally:
        stop.set()
        thread.join()
