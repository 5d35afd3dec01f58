"""Action-chunk execution at a fixed control rate: synchronous and asynchronous.

Pure timing logic, no threads and no clock of its own: the caller ticks it at the control rate
with the current time and tells it when a request went out and when a chunk came back. That
keeps one implementation for the ROS timer, the benchmark's loop and the tests.

* **sync**: execute ``steps_per_chunk`` steps of a chunk, then request the next one and hold
  until it arrives (openpi's LIBERO and DROID examples); every held tick is a waited step.
* **async**: a chunk's step ``i`` is meant for the ``i``-th control step after its observation
  (stitching by time, counted in executed control steps); the next request goes out early
  enough that it should arrive before the current chunk runs out (estimated latency plus a
  margin), and the new chunk takes over at the step for the current time, skipping the steps
  the arm executed meanwhile from the old chunk. Counting executed steps rather than wall time
  means a hold or a missed timer tick never skips an action: a chunk requested while the arm
  held starts at its first step.

One request is in flight at a time (openpi's server answers a connection's requests one after
the other, so a second one would only queue). A chunk is therefore usable from its arrival to
its end, ``horizon * period - latency``, and the next one arrives one latency later: no step
waits after the first chunk while the reply time, rounded up to whole periods, is at most half
the chunk (500 ms for 10 steps at 10 Hz). Longer replies make async wait too, but less than sync.

Within one chunk the executed index only increases, so timer jitter can never replay a step.
"""

from __future__ import annotations

import dataclasses
import enum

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
    steps_skipped: int = 0
    requests: int = 0
    failed_requests: int = 0


class ChunkExecutor:
    """Decides, per tick, which chunk step to execute and when to ask for the next chunk.

    :param mode: :class:`Mode` or ``'sync'``/``'async'``.
    :param period_s: control period, seconds (0.1 at 10 Hz).
    :param steps_per_chunk: steps executed per chunk in sync mode (<= horizon).
    :param margin_steps: async: request this many periods earlier than the latency estimate.
    :param initial_latency_s: async: latency assumed before the first chunk has been measured.
    :param latency_smoothing: weight of a new latency sample in the running estimate.
    """

    def __init__(self, mode: Mode | str, period_s: float, steps_per_chunk: int, margin_steps: float = 1.0,
                 initial_latency_s: float = 0.5, latency_smoothing: float = 0.3) -> None:
        self.mode = Mode(mode)
        self.period_ns = int(round(period_s * 1e9))
        self.steps_per_chunk = int(steps_per_chunk)
        self.margin_steps = float(margin_steps)
        self.latency_s = float(initial_latency_s)
        self._smoothing = float(latency_smoothing)
        self.stats = ChunkStats()
        self._chunk: _Chunk | None = None
        self._in_flight_since: int | None = None
        self._steps_at_request = 0
        self._executed_last_tick = False
        self._steps_total = 0
        self._seq = 0

    def reset(self) -> None:
        """Forget the current chunk and any request in flight (a new episode)."""
        self._chunk = None
        self._in_flight_since = None
        self._steps_total = 0
        self._executed_last_tick = False
        self.stats = ChunkStats()

    @property
    def in_flight(self) -> bool:
        return self._in_flight_since is not None

    # --- events from the caller ---------------------------------------------------------------------
    def request_sent(self, request_ns: int) -> None:
        """A request with an observation taken at ``request_ns`` is on its way."""
        self._in_flight_since = int(request_ns)
        # the observation was taken before this tick's step went out
        self._steps_at_request = self._steps_total - (1 if self._executed_last_tick else 0)
        self.stats.requests += 1

    def request_failed(self) -> None:
        """The request in flight will not be answered (timeout, server error, stale observation)."""
        self._in_flight_since = None
        self.stats.failed_requests += 1

    def on_chunk(self, actions: np.ndarray, request_ns: int, arrival_ns: int) -> None:
        """A chunk answering the request made at ``request_ns`` arrived at ``arrival_ns``."""
        self._in_flight_since = None
        self._seq += 1
        self.stats.chunks_received += 1
        sample = max(0.0, (arrival_ns - request_ns) / 1e9)
        self.latency_s = sample if self.stats.chunks_received == 1 else (
            (1 - self._smoothing) * self.latency_s + self._smoothing * sample)
        start = self._steps_at_request if self.mode is Mode.ASYNC else self._steps_total
        self._chunk = _Chunk(np.asarray(actions), start, self._seq)

    # --- per tick ------------------------------------------------------------------------------------
    def tick(self, now_ns: int) -> TickDecision:
        """The decision for the tick at ``now_ns`` (call once per control period)."""
        decision = self._tick_sync(now_ns) if self.mode is Mode.SYNC else self._tick_async(now_ns)
        self._executed_last_tick = decision.action is not None
        return decision

    def _tick_sync(self, now_ns: int) -> TickDecision:
        chunk = self._chunk
        if chunk is not None and chunk.next_index < min(self.steps_per_chunk, len(chunk.actions)):
            return self._execute(chunk, chunk.next_index, request=False)
        self._chunk = None
        self.stats.steps_waited += 1
        return TickDecision(None, request=not self.in_flight, waited=True)

    def _tick_async(self, now_ns: int) -> TickDecision:
        chunk = self._chunk
        if chunk is None:
            self.stats.steps_waited += 1
            return TickDecision(None, request=not self.in_flight, waited=True)
        index = max(self._steps_total - chunk.steps_at_request, chunk.next_index)
        horizon = len(chunk.actions)
        remaining_after = horizon - 1 - index
        latency_steps = self.latency_s * 1e9 / self.period_ns
        # a chunk that would arrive with (almost) nothing left to run is not worth requesting
        # while moving: then behave like sync and ask when this one runs out
        worth_it = latency_steps + 1 < horizon
        request = not self.in_flight and remaining_after <= latency_steps + self.margin_steps and (
            worth_it or index >= horizon)
        if index >= horizon:
            self.stats.steps_waited += 1
            return TickDecision(None, request=request, waited=True)
        if chunk.next_index == 0 and index > 0:
            self.stats.steps_skipped += index
        return self._execute(chunk, index, request=request)

    def _execute(self, chunk: _Chunk, index: int, request: bool) -> TickDecision:
        chunk.next_index = index + 1
        self._steps_total += 1
        self.stats.steps_executed += 1
        return TickDecision(chunk.actions[index], request=request, waited=False, chunk=chunk.seq, index=index)
