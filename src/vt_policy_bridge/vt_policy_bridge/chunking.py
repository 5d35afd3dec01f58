"""Action-chunk execution at a fixed control rate: synchronous and asynchronous.

Pure timing logic, no threads and no clock of its own: the caller ticks it at the control rate
with the current time and tells it when a request went out and when a chunk came back. That
keeps one implementation for the ROS timer, the benchmark's loop and the tests.

At most ``steps_per_chunk`` steps of a chunk are executed in either mode (the later steps of a
long chunk are the model's least certain ones: DROID executes 8 of 15).

* **sync**: execute the chunk's steps, then request the next one and hold until it arrives
  (openpi's LIBERO and DROID examples); every held tick is a waited step.
* **async**: a chunk's step ``i`` is meant for the ``i``-th control step after its observation
  (stitching by time, counted in executed control steps); the next request goes out early
  enough that it should arrive before the newest chunk (received or requested) runs out
  (estimated latency plus a margin), and a new chunk takes over at the step for the current
  time, skipping the steps the arm executed meanwhile from the old chunk. Counting executed
  steps rather than wall time means a hold or a missed timer tick never skips an action: a
  chunk requested while the arm held starts at its first step.

How many requests may be in flight is ``max_in_flight`` (the bridge's ``policy_connections``).
With one, a chunk is usable from its arrival to its end and the next one is requested only
after it arrived, so the chunk must outlast two replies: no step waits after the first chunk
while the reply, rounded up to whole periods, is at most half the chunk (500 ms for 10 steps
at 10 Hz). With several, a request goes out whenever the newest chunk (received or requested) would
otherwise run out, paced to one per ``ceil(reply_steps / max_in_flight)`` steps so they never
bunch; :func:`connections_needed` says how many remove every wait for a given latency (any
reply shorter than ``usable - 1`` periods), but only if the server computes the overlapping
requests at the same time (replicas): openpi's server runs one inference at a time, and
against a server that does, no schedule beats half the chunk (README, "Chunk execution").

Within one chunk the executed index only increases, so timer jitter can never replay a step;
a chunk whose observation is older than the one executing is discarded.
"""

from __future__ import annotations

import dataclasses
import enum
import math

import numpy as np


class Mode(enum.Enum):
    SYNC = 'sync'
    ASYNC = 'async'


@dataclasses.dataclass(frozen=True)
class TickDecision:
    """What to do this tick.

    :param action: the step to execute, or ``None`` (hold).
    :param request: capture an observation now and request a chunk.
    :param waited: an executable tick went without an action because no chunk was ready.
    :param chunk: sequence number of the chunk the action came from.
    :param index: the step's index in that chunk.
    """

    action: np.ndarray | None
    request: bool
    waited: bool
    chunk: int | None = None
    index: int | None = None


@dataclasses.dataclass
class _Chunk:
    actions: np.ndarray
    # executed steps (all chunks) before the observation of this chunk was taken
    steps_at_request: int
    seq: int
    next_index: int = 0


@dataclasses.dataclass
class ChunkStats:
    steps_executed: int = 0
    steps_waited: int = 0
    chunks_received: int = 0
    chunks_discarded: int = 0
    steps_skipped: int = 0
    requests: int = 0
    failed_requests: int = 0


def reply_steps(latency_s: float, period_s: float) -> int:
    """Periods from a request's tick to the first tick that can use its reply (it lands just after one)."""
    return math.floor(latency_s / period_s + 1e-9) + 1


def connections_needed(latency_s: float, period_s: float, usable_steps: int) -> int | None:
    """Requests that must overlap for async to never wait after the first chunk; ``None``: none suffice.

    A reply is usable ``r = reply_steps(latency)`` periods after its request, so a chunk of ``u``
    usable steps bridges ``u - r`` steps, the most by which requests may be spaced, and
    ``ceil(r / (u - r))`` must be in flight at once. ``None`` when ``r >= u``: every chunk would
    arrive spent. Only a server that computes the overlapping requests in parallel delivers
    this; one that answers one at a time (openpi's) makes more connections worse, not better.

    :param latency_s: reply time (round trip), seconds.
    :param period_s: control period, seconds.
    :param usable_steps: steps executed per chunk (``min(horizon, steps_per_chunk)``).
    """
    steps = reply_steps(latency_s, period_s)
    if steps >= usable_steps:
        return None
    return math.ceil(steps / (usable_steps - steps))


class ChunkExecutor:
    """Decides, per tick, which chunk step to execute and when to ask for the next chunk.

    :param mode: :class:`Mode` or ``'sync'``/``'async'``.
    :param period_s: control period, seconds (0.1 at 10 Hz).
    :param steps_per_chunk: steps executed per chunk at most (<= horizon), both modes.
    :param margin_steps: async: request this many periods earlier than the latency estimate.
    :param initial_latency_s: async: latency assumed before the first chunk has been measured.
    :param latency_smoothing: weight of a new latency sample in the running estimate.
    :param max_in_flight: async: requests that may be outstanding at once (sync: always 1).
    """

    def __init__(self, mode: Mode | str, period_s: float, steps_per_chunk: int, margin_steps: float = 1.0,
                 initial_latency_s: float = 0.5, latency_smoothing: float = 0.3, max_in_flight: int = 1) -> None:
        self.mode = Mode(mode)
        self.period_ns = int(round(period_s * 1e9))
        self.steps_per_chunk = int(steps_per_chunk)
        self.margin_steps = float(margin_steps)
        self.latency_s = float(initial_latency_s)
        self._smoothing = float(latency_smoothing)
        self.max_in_flight = 1 if self.mode is Mode.SYNC else max(1, int(max_in_flight))
        self.stats = ChunkStats()
        self._chunk: _Chunk | None = None
        # request_ns -> executed steps before its observation, oldest first
        self._pending: dict[int, int] = {}
        self._executed_last_tick = False
        self._steps_total = 0
        self._seq = 0

    def reset(self) -> None:
        """Forget the current chunk and any request in flight (a new episode)."""
        self._chunk = None
        self._pending.clear()
        self._steps_total = 0
        self._executed_last_tick = False
        self.stats = ChunkStats()

    @property
    def in_flight(self) -> bool:
        return bool(self._pending)

    @property
    def in_flight_count(self) -> int:
        return len(self._pending)

    def usable(self, chunk_length: int) -> int:
        """Steps executed of a chunk of ``chunk_length`` steps."""
        return min(int(chunk_length), self.steps_per_chunk)

    # --- events from the caller ---------------------------------------------------------------------
    def request_sent(self, request_ns: int) -> None:
        """A request with an observation taken at ``request_ns`` is on its way."""
        # the observation was taken before this tick's step went out
        self._pending[int(request_ns)] = self._steps_total - (1 if self._executed_last_tick else 0)
        self.stats.requests += 1

    def request_failed(self, request_ns: int | None = None) -> None:
        """The request made at ``request_ns`` (default: the oldest) will not be answered."""
        if request_ns is None:
            request_ns = next(iter(self._pending), None)
        if request_ns is not None:
            self._pending.pop(int(request_ns), None)
        self.stats.failed_requests += 1

    def on_chunk(self, actions: np.ndarray, request_ns: int, arrival_ns: int) -> bool:
        """A chunk answering the request made at ``request_ns`` arrived at ``arrival_ns``.

        :return: False when it was discarded: its request is unknown (answered after a reset) or
            its observation is older than that of the chunk executing (overtaken by a later one).
        """
        start = self._pending.pop(int(request_ns), None)
        if start is None:
            self.stats.chunks_discarded += 1
            return False
        self.stats.chunks_received += 1
        sample = max(0.0, (arrival_ns - request_ns) / 1e9)
        self.latency_s = sample if self.stats.chunks_received == 1 else (
            (1 - self._smoothing) * self.latency_s + self._smoothing * sample)
        if self.mode is Mode.SYNC:
            start = self._steps_total
        elif self._chunk is not None and start < self._chunk.steps_at_request:
            self.stats.chunks_discarded += 1
            return False
        self._seq += 1
        self._chunk = _Chunk(np.asarray(actions), start, self._seq)
        return True

    # --- per tick ------------------------------------------------------------------------------------
    def tick(self, now_ns: int) -> TickDecision:
        """The decision for the tick at ``now_ns`` (call once per control period)."""
        decision = self._tick_sync(now_ns) if self.mode is Mode.SYNC else self._tick_async(now_ns)
        self._executed_last_tick = decision.action is not None
        return decision

    def _tick_sync(self, now_ns: int) -> TickDecision:
        chunk = self._chunk
        if chunk is not None and chunk.next_index < self.usable(len(chunk.actions)):
            return self._execute(chunk, chunk.next_index, request=False)
        self._chunk = None
        self.stats.steps_waited += 1
        return TickDecision(None, request=not self.in_flight, waited=True)

    def _tick_async(self, now_ns: int) -> TickDecision:
        chunk = self._chunk
        if chunk is None:
            self.stats.steps_waited += 1
            return TickDecision(None, request=not self.in_flight, waited=True)
        usable = self.usable(len(chunk.actions))
        index = max(self._steps_total - chunk.steps_at_request, chunk.next_index)
        # the executed-step count at which the newest chunk (received or requested) runs out
        newest_end = max([self._steps_total + usable - index] + [s + usable for s in self._pending.values()])
        remaining_after = newest_end - 1 - self._steps_total
        latency_steps = self.latency_s * 1e9 / self.period_ns
        # a chunk that would arrive with (almost) nothing left to run is not worth requesting
        # while moving: then behave like sync and ask when this one runs out
        worth_it = latency_steps + 1 < usable
        request = len(self._pending) < self.max_in_flight and remaining_after <= latency_steps + self.margin_steps and (
            worth_it or (index >= usable and not self._pending)) and self._paced(chunk, latency_steps)
        if index >= usable:
            self.stats.steps_waited += 1
            return TickDecision(None, request=request, waited=True)
        if chunk.next_index == 0 and index > 0:
            self.stats.steps_skipped += index
        return self._execute(chunk, index, request=request)

    def _paced(self, chunk: _Chunk, latency_steps: float) -> bool:
        """With several requests allowed: not sooner after the newest one than the pool can sustain.

        ``max_in_flight`` requests, each answered ``reply_steps`` periods later, sustain one
        request every ``ceil(reply_steps / max_in_flight)`` steps; asking more often would bunch
        them and leave no connection free when the next one is due.
        """
        if self.max_in_flight == 1:
            return True
        newest = max(self._pending.values(), default=chunk.steps_at_request)
        spacing = math.ceil((math.floor(latency_steps + 1e-9) + 1) / self.max_in_flight)
        return self._steps_total - newest >= spacing

    def _execute(self, chunk: _Chunk, index: int, request: bool) -> TickDecision:
        chunk.next_index = index + 1
        self._steps_total += 1
        self.stats.steps_executed += 1
        return TickDecision(chunk.actions[index], request=request, waited=False, chunk=chunk.seq, index=index)
