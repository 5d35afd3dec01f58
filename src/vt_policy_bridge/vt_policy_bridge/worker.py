"""Inference workers: each a thread owning one :class:`~vt_policy_bridge.openpi.client.PolicyClient`.

The control loop must never block on the network, so it only :meth:`~InferenceWorker.submit`\\ s
an observation and :meth:`~InferenceWorker.poll`\\ s for the outcome on later ticks. The thread
keeps the connection up on its own: it reconnects with the client's backoff whenever the link is
down, waiting on an event (never spinning, never sleeping past :meth:`~InferenceWorker.stop`).

:class:`WorkerPool` runs several (the bridge's ``policy_connections``), one connection each, for
async execution against servers that compute requests in parallel; it has the worker's
interface, so the episode does not care how many there are.
"""

from __future__ import annotations

import collections
import dataclasses
import logging
import queue
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

from vt_msgs_py.errors import VtError
from vt_policy_bridge.errors import PolicyConnectionError, PolicyServerError
from vt_policy_bridge.failure_log import FailureStreak
from vt_policy_bridge.observation import Observation
from vt_policy_bridge.openpi.client import ClientStats, InferenceResult, PolicyClient

_LOG = logging.getLogger('vt.policy.worker')


@dataclasses.dataclass(frozen=True)
class InferenceOutcome:
    """The answer to one submitted observation: a result or the error that replaced it.

    :param request_ns: node time the observation was taken (what the chunk is stitched against).
    :param arrival_ns: node time the outcome was ready.
    :param connection: index of the worker (connection) that produced it.
    """

    request_ns: int
    arrival_ns: int
    result: InferenceResult | None
    error: VtError | None
    connection: int = 0


class InferenceWorker:
    """Runs inference requests one at a time on a background thread.

    :param client: the (not yet connected) policy client; the worker owns it from now on.
    :param clock_ns: the node's clock, for request/arrival stamps.
    :param index: this worker's connection number, stamped on its outcomes.
    """

    def __init__(self, client: PolicyClient, clock_ns: Callable[[], int], index: int = 0) -> None:
        self.client = client
        self.index = int(index)
        self._clock_ns = clock_ns
        self._jobs: queue.Queue[tuple[Observation, int]] = queue.Queue(maxsize=1)
        # finished outcomes, oldest first (deque appends and pops are atomic; peek needs no lock)
        self._outcomes: collections.deque[InferenceOutcome] = collections.deque()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._busy = threading.Event()
        self._thread: threading.Thread | None = None
        self.connect_errors = 0
        # a server failing every request, or observations that never fit it, fail at the control rate
        self._unusable = FailureStreak(_LOG, 'observation')
        self._failing = FailureStreak(_LOG, 'inference')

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
        self._unusable.close()
        self._failing.close()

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
            return self._outcomes.popleft()
        except IndexError:
            return None

    def peek(self) -> InferenceOutcome | None:
        """The next finished outcome without taking it (non-blocking)."""
        try:
            return self._outcomes[0]
        except IndexError:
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
                self._outcomes.append(self._infer(observation, request_ns))
            finally:
                self._busy.clear()

    def _infer(self, observation: Observation | dict[str, Any], request_ns: int) -> InferenceOutcome:
        try:
            data = observation.materialize() if isinstance(observation, Observation) else observation
        except VtError as exc:  # e.g. an image whose encoding cannot feed a policy
            self._unusable.failed(time.monotonic(), f'not usable: {exc}')
            return InferenceOutcome(request_ns, self._clock_ns(), None, exc, self.index)
        self._unusable.succeeded(time.monotonic())
        if not self.client.connected:
            try:
                self.client.connect()
            except PolicyConnectionError as exc:
                return InferenceOutcome(request_ns, self._clock_ns(), None, exc, self.index)
        start = time.monotonic()
        try:
            result = self.client.infer(data)
        except PolicyServerError as exc:
            now = time.monotonic()
            self._failing.failed(now, f'after {(now - start) * 1000:.0f} ms: {exc}', type(exc).__name__)
            return InferenceOutcome(request_ns, self._clock_ns(), None, exc, self.index)
        self._failing.succeeded(time.monotonic())
        return InferenceOutcome(request_ns, self._clock_ns(), result, None, self.index)


class WorkerPool:
    """Several :class:`InferenceWorker`\\ s (one connection each) behind the worker's interface.

    :meth:`submit` hands the observation to an idle worker (a connected one first) and returns
    False when all are busy; :meth:`poll` collects outcomes from all of them.

    :param clients: one (not yet connected) client per connection.
    :param clock_ns: the node's clock, for request/arrival stamps.
    """

    def __init__(self, clients: Sequence[PolicyClient], clock_ns: Callable[[], int]) -> None:
        if not clients:
            raise ValueError('a worker pool needs at least one client')
        self.workers = [InferenceWorker(client, clock_ns, i) for i, client in enumerate(clients)]

    @property
    def size(self) -> int:
        return len(self.workers)

    @property
    def client(self) -> PolicyClient:
        """The first connection's client (its configuration names the primary server)."""
        return self.workers[0].client

    @property
    def connected(self) -> bool:
        """At least one connection is up."""
        return any(w.connected for w in self.workers)

    @property
    def connected_count(self) -> int:
        return sum(w.connected for w in self.workers)

    @property
    def busy(self) -> bool:
        """Every connection has a request outstanding."""
        return all(w.busy for w in self.workers)

    @property
    def connect_errors(self) -> int:
        return sum(w.connect_errors for w in self.workers)

    def start(self) -> None:
        for worker in self.workers:
            worker.start()

    def stop(self, timeout_s: float = 5.0) -> None:
        for worker in self.workers:
            worker.stop(timeout_s)

    def submit(self, observation: Observation | dict[str, Any], request_ns: int) -> bool:
        """Queue on an idle worker, a connected one first; False if every worker is busy."""
        idle = sorted((w for w in self.workers if not w.busy), key=lambda w: not w.connected)
        return bool(idle) and idle[0].submit(observation, request_ns)

    def poll(self) -> InferenceOutcome | None:
        """The earliest-arrived finished outcome of any worker, if any (non-blocking)."""
        ready = [(w, outcome) for w in self.workers if (outcome := w.peek()) is not None]
        if not ready:
            return None
        worker, _ = min(ready, key=lambda item: item[1].arrival_ns)
        return worker.poll()

    def drain(self) -> None:
        for worker in self.workers:
            worker.drain()

    def stats(self) -> ClientStats:
        """The clients' counters summed; ``last_*`` from the connection that answered last."""
        total = ClientStats()
        for worker in self.workers:
            stats = worker.client.stats
            for name in ('connects', 'connect_failures', 'requests', 'replies', 'timeouts', 'server_errors',
                         'disconnects'):
                setattr(total, name, getattr(total, name) + getattr(stats, name))
        answered = [w.client.stats for w in self.workers if w.client.stats.last_reply_s is not None]
        latest = max(answered, key=lambda st: st.last_reply_s, default=None)
        if latest is not None:
            total.last_round_trip_s, total.last_infer_ms = latest.last_round_trip_s, latest.last_infer_ms
        total.last_error = next((w.client.stats.last_error for w in self.workers if w.client.stats.last_error), '')
        return total
