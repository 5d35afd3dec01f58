"""The inference worker: one thread owning the :class:`~vt_policy_bridge.openpi.client.PolicyClient`.

The control loop must never block on the network, so it only :meth:`~InferenceWorker.submit`\\ s
an observation and :meth:`~InferenceWorker.poll`\\ s for the outcome on later ticks. The thread
keeps the connection up on its own: it reconnects with the client's backoff whenever the link is
down, waiting on an event (never spinning, never sleeping past :meth:`~InferenceWorker.stop`).
"""

from __future__ import annotations

import dataclasses
import logging
import queue
import threading
import time
from collections.abc import Callable
from typing import Any

from vt_msgs_py.errors import VtError
from vt_policy_bridge.errors import PolicyConnectionError, PolicyServerError
from vt_policy_bridge.observation import Observation
from vt_policy_bridge.openpi.client import InferenceResult, PolicyClient

_LOG = logging.getLogger('vt.policy.worker')


@dataclasses.dataclass(frozen=True)
class InferenceOutcome:
    """The answer to one submitted observation: a result or the error that replaced it.

    :param request_ns: node time the observation was taken (what the chunk is stitched against).
    :param arrival_ns: node time the outcome was ready.
    """

    request_ns: int
    arrival_ns: int
    result: InferenceResult | None
    error: VtError | None


class InferenceWorker:
    """Runs inference requests one at a time on a background thread.

    :param client: the (not yet connected) policy client; the worker owns it from now on.
    :param clock_ns: the node's clock, for request/arrival stamps.
    """

    def __init__(self, client: PolicyClient, clock_ns: Callable[[], int]) -> None:
        self.client = client
        self._clock_ns = clock_ns
        self._jobs: queue.Queue[tuple[Observation, int]] = queue.Queue(maxsize=1)
        self._outcomes: queue.Queue[InferenceOutcome] = queue.Queue()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._busy = threading.Event()
        self._thread: threading.Thread | None = None
        self.connect_errors = 0

    @property
    def connected(self) -> bool:
        return self.client.connected

    @property
    def busy(self) -> bool:
        """A request was submitted and its outcome is not queued yet."""
        return self._busy.is_set()

    def start(self) -> None:
        if self._thread is None:
            self._stop.clear()
            self._thread = threading.Thread(target=self._run, name='vt-policy-inference', daemon=True)
            self._thread.start()

    def stop(self, timeout_s: float = 5.0) -> None:
        """End the thread (after the request in flight, bounded by the client's timeouts)."""
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=timeout_s)
            self._thread = None
        self.client.close()

    def submit(self, observation: Observation | dict[str, Any], request_ns: int) -> bool:
        """Queue one observation; False (and nothing queued) if a request is already pending.

        A captured :class:`~vt_policy_bridge.observation.Observation` is materialized (images
        decoded and letterboxed) on the worker thread, not the caller's.
        """
        if self._busy.is_set():
            return False
        self._busy.set()
        self._jobs.put_nowait((observation, int(request_ns)))
        self._wake.set()
        return True

    def poll(self) -> InferenceOutcome | None:
        """The next finished outcome, if any (non-blocking)."""
        try:
            return self._outcomes.get_nowait()
        except queue.Empty:
            return None

    def drain(self) -> None:
        """Discard finished outcomes (a new episode must not execute the previous one's chunk)."""
        while self.poll() is not None:
            pass

    def _run(self) -> None:
        while not self._stop.is_set():
            if not self.client.connected:
                try:
                    self.client.connect()
                except PolicyConnectionError as exc:
                    self.connect_errors += 1
                    _LOG.debug('%s', exc)
            try:
                observation, request_ns = self._jobs.get_nowait()
            except queue.Empty:
                wait = self.client.backoff_remaining_s() if not self.client.connected else 0.5
                self._wake.wait(min(max(wait, 0.01), 0.5))
                self._wake.clear()
                continue
            try:
                self._outcomes.put(self._infer(observation, request_ns))
            finally:
                self._busy.clear()

    def _infer(self, observation: Observation | dict[str, Any], request_ns: int) -> InferenceOutcome:
        try:
            data = observation.materialize() if isinstance(observation, Observation) else observation
        except VtError as exc:  # e.g. an image whose encoding cannot feed a policy
            _LOG.warning('observation not usable: %s', exc)
            return InferenceOutcome(request_ns, self._clock_ns(), None, exc)
        if not self.client.connected:
            try:
                self.client.connect()
            except PolicyConnectionError as exc:
                return InferenceOutcome(request_ns, self._clock_ns(), None, exc)
        start = time.monotonic()
        try:
            result = self.client.infer(data)
        except PolicyServerError as exc:
            _LOG.warning('inference failed after %.0f ms: %s', (time.monotonic() - start) * 1000, exc)
            return InferenceOutcome(request_ns, self._clock_ns(), None, exc)
        return InferenceOutcome(request_ns, self._clock_ns(), result, None)
