"""The tactile driver node: serial frames in, stamped and normalized TaxelArrays out.

Subscribes: nothing (reads the serial port on its own thread).

Publishes:

* ``/vt/taxels/raw`` (``vt_msgs/msg/TaxelArray``, ``normalized=false``, reliable): baseline-
  subtracted microtesla (counts × ``counts_to_microtesla`` when ``baseline_samples`` is 0), chip
  axes (the rig file's ``axes`` maps them to pad axes, in the overlay). Nothing before the first
  baseline is in place.
* ``/vt/taxels`` (``normalized=true``): the same divided by the scale file's per-channel scale and
  clipped to [-1, 1]; only with a ``scale_file`` (the node says so once when there is none).
* ``/diagnostics``: one status per second: connection, rate, drops, rejections by reason (CRC,
  layout, ...), resyncs, reconnects, clock offset and drift.

Services: ``/vt/zero`` (``std_srvs/srv/Trigger``): re-record the baseline; answers once the new
baseline is in force, or ``success=false`` after ``zero_timeout_s``.

Parameters: see :class:`Params` (and the package README, generated from it).

Stamps are the node's clock at receive time, corrected with the device clock
(:mod:`vt_sensor_driver.clock_sync`) so that serial/USB jitter does not reach them.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from vt_msgs_py.convert import numpy_to_taxels
from vt_msgs_py.errors import ConfigError, ConversionError
from vt_msgs_py.scale_file import load_scale
from vt_runtime.context import RELIABLE, Future, NodeContext, Parameter, SetParametersResult
from vt_runtime.diagnostics import Counters, DiagnosticsPublisher
from vt_runtime.params import declare_params, param
from vt_sensor_driver.clock_sync import ClockSync, to_node_clock
from vt_sensor_driver.driver_status import SensorStatus
from vt_sensor_driver.normalization import Normalizer
from vt_sensor_driver.protocols import PROTOCOLS, RawSample, make_parser
from vt_sensor_driver.protocols.csv_text import MAX_LINE, worst_case_line_bytes
from vt_sensor_driver.sequence import SeqEvent, SequenceTracker
from vt_sensor_driver.source import ReconnectingReader
from vt_sensor_driver.transport import ByteSource, SerialTransport

TAXEL_ARRAY = 'vt_msgs/msg/TaxelArray'
RAW_TOPIC = '/vt/taxels/raw'
NORMALIZED_TOPIC = '/vt/taxels'
ZERO_SERVICE = '/vt/zero'


@dataclasses.dataclass(frozen=True)
class Params:
    """The driver's parameters (declared on the node, rendered into the README)."""

    # the device: a serial port, a /dev/serial/by-id link or a pyserial URL
    port: str = param('/dev/ttyUSB0', 'serial device or pyserial URL (socket://host:port, loop://)',
                      read_only=True)
    # baud rate; ptys and sockets ignore it
    baud: int = param(921600, 'baud rate (921600 recommended; ignored by ptys and sockets)',
                      range=(1200, 12_000_000), read_only=True)
    # framing, docs/serial-protocol.md
    protocol: str = param('vt1', 'framing of the stream (docs/serial-protocol.md)', choices=PROTOCOLS,
                          read_only=True)
    # P: pads on this link; vt1 frames announcing another count are rejected
    pads: int = param(2, 'number of pads on this link (P)', range=(1, 4), read_only=True)
    # N: taxels per pad
    taxels_per_pad: int = param(9, 'taxels per pad (N)', range=(1, 64), read_only=True)
    # names of the pads in link order; they key the rig file's pads
    pad_names: list[str] = param(['left', 'right'], 'one name per pad, in link order (the rig file pad names)',
                                 read_only=True)
    # TF frame of each pad's taxels
    frame_ids: list[str] = param(['{pad}_pad'], 'frame id per pad, or one pattern with {pad} for all',
                                 read_only=True)
    # sensor model factor
    counts_to_microtesla: float = param(1.0, 'microtesla per raw count (per sensor model)', range=(1e-6, 1e3),
                                        read_only=True)
    # resting baseline: mean of the first K readings, and of K readings per zero request
    baseline_samples: int = param(25, 'readings averaged into the baseline at start and per zero (0: no baseline)',
                                  range=(0, 100_000), read_only=True)
    # per-channel scale from `vt-sensor stats`; without it /vt/taxels is not published
    scale_file: str = param('', 'scale YAML from vt-sensor stats; empty: /vt/taxels is not published',
                            read_only=True)
    # anyskin framing only: plausibility limit
    anyskin_limit: float = param(50000.0, 'anyskin: largest plausible absolute x, y or z, in the stream units',
                                 range=(1e-3, 1e9), read_only=True)
    # reconnect backoff: first wait, doubling up to the max
    reconnect_backoff_s: float = param(0.1, 'first wait before reopening a lost or absent device, s',
                                       range=(0.001, 60.0), read_only=True)
    reconnect_backoff_max_s: float = param(2.0, 'longest wait between reopen attempts, s', range=(0.001, 600.0),
                                           read_only=True)
    # real-time scheduling of the serial reader thread (byte-to-publish latency on a loaded PC)
    realtime_priority: int = param(0, 'SCHED_FIFO priority of the serial reader thread, 1-99 (0: normal '
                                      'scheduling; needs an rtprio limit or CAP_SYS_NICE)',
                                   range=(0, 99), read_only=True)
    # zero service deadline
    zero_timeout_s: float = param(5.0, 'the zero service fails if no new baseline is in place by then, s',
                                  range=(0.01, 600.0))


def resolve_frame_ids(pad_names: list[str], frame_ids: list[str]) -> list[str]:
    """Expand ``frame_ids`` (one per pad, or one ``{pad}`` pattern) for ``pad_names``.

    :raises ConfigError: naming ``frame_ids`` when the count fits neither form.
    """
    if len(frame_ids) == 1 and '{pad}' in frame_ids[0]:
        return [frame_ids[0].replace('{pad}', name) for name in pad_names]
    if len(frame_ids) != len(pad_names):
        raise ConfigError('driver_node parameters', 'frame_ids',
                          f'{frame_ids} has {len(frame_ids)} entries for {len(pad_names)} pads {pad_names}'
                          " (give one per pad, or one pattern such as '{pad}_pad')")
    return list(frame_ids)


class DriverNode:
    """Serial tactile pads -> ``/vt/taxels/raw`` and ``/vt/taxels`` (see the module docstring).

    :param ctx: the node context (rclpy adapter or in-process executor).
    :param make_source: builds the byte source for each connection attempt; default a
        :class:`~vt_sensor_driver.transport.SerialTransport` on ``port`` (tests pass a
        :class:`~vt_sensor_driver.transport.ByteFeed`).
    :raises ConfigError: for parameters that do not fit together or a bad scale file.
    """

    def __init__(self, ctx: NodeContext, make_source: Callable[[], ByteSource] | None = None) -> None:
        self._ctx = ctx
        self._log = ctx.get_logger()
        self.params = p = declare_params(ctx, Params)
        self._zero_timeout_s = p.zero_timeout_s
        ctx.add_on_set_parameters_callback(self._on_set_parameters)
        if len(p.pad_names) != p.pads:
            raise ConfigError(f'node {ctx.name!r} parameters', 'pad_names',
                              f'{p.pad_names} has {len(p.pad_names)} names but pads is {p.pads}')
        repeated = sorted({name for name in p.pad_names if p.pad_names.count(name) > 1})
        if repeated or not all(p.pad_names):
            # pads are keyed by name downstream (scale file, rig file, overlay): a repeat would
            # silently give one pad's scale and frame to another
            raise ConfigError(f'node {ctx.name!r} parameters', 'pad_names',
                              f'{p.pad_names}: names must be distinct and non-empty'
                              + (f' ({", ".join(repeated)} repeated)' if repeated else ''))
        if p.protocol == 'csv' and worst_case_line_bytes(p.pads, p.taxels_per_pad) > MAX_LINE:
            self._log.warning(
                f'protocol csv with {p.pads} x {p.taxels_per_pad} taxels: a line of int16 counts can be'
                f' {worst_case_line_bytes(p.pads, p.taxels_per_pad)} bytes, over the {MAX_LINE}-byte line'
                ' limit of docs/serial-protocol.md; longer lines are rejected (rejected.line_too_long).'
                ' Use vt1 for this layout, or split the pads over links.')
        self.frame_ids = resolve_frame_ids(p.pad_names, p.frame_ids)
        shape = (p.pads, p.taxels_per_pad, 3)
        scale = None
        if p.scale_file:
            _, scale = load_scale(p.scale_file, p.pad_names, p.taxels_per_pad)
        self.normalizer = Normalizer(shape, p.counts_to_microtesla, p.baseline_samples, scale)
        self.parser = make_parser(p.protocol, p.pads, p.taxels_per_pad, p.anyskin_limit,
                                  log_callback=lambda line: self._log.debug(f'device: {line}'))
        self.sequence = SequenceTracker()
        self.clock = ClockSync()
        self.counters = Counters(ctx.now_ns)
        self._last_stamp_ns = 0
        self._last_offset_ns: int | None = None
        self._lock = threading.Lock()  # reader thread vs. diagnostics snapshot of the counters

        self._raw_pub = ctx.create_publisher(TAXEL_ARRAY, RAW_TOPIC, RELIABLE)
        self._norm_pub = ctx.create_publisher(TAXEL_ARRAY, NORMALIZED_TOPIC, RELIABLE) if scale is not None else None
        if self._norm_pub is None:
            self._log.warning(
                f'no scale_file: {ctx.resolve_topic_name(NORMALIZED_TOPIC)} (normalized) will NOT be published;'
                ' only the raw topic is. Compute one with `vt-sensor stats BAG... -o scale.yaml`'
                ' and set scale_file.', once=True)
        self._zero_srv = ctx.create_service('std_srvs/srv/Trigger', ZERO_SERVICE, self._on_zero)
        self._status = SensorStatus()
        self._status_timer = ctx.create_timer(1.0, self._update_status)  # before the publisher's timer
        self._diagnostics = DiagnosticsPublisher(ctx, hardware_id=p.port, period_s=1.0)
        self._log.info(
            f'reading {p.protocol} ({p.pads} x {p.taxels_per_pad} taxels) from {p.port};'
            f' publishing {ctx.resolve_topic_name(RAW_TOPIC)}'
            + (f' and {ctx.resolve_topic_name(NORMALIZED_TOPIC)}' if self._norm_pub else '')
            + f'; zero service {ctx.resolve_topic_name(ZERO_SERVICE)}')
        self.reader = ReconnectingReader(
            make_source or (lambda: SerialTransport(p.port, p.baud)),
            on_chunk=self._on_chunk,
            on_state=self._on_state,
            backoff_s=p.reconnect_backoff_s,
            backoff_max_s=max(p.reconnect_backoff_s, p.reconnect_backoff_max_s),
            realtime_priority=p.realtime_priority,
        )
        self.reader.start()

    # --- reader thread -------------------------------------------------------------------------
    def _on_state(self, connected: bool, reason: str) -> None:
        if connected:
            self.parser.reset()  # bytes from before the reconnect belong to no frame of this stream
        else:
            self._log.warning(f'sensor disconnected: {reason}', throttle_duration_sec=5.0)

    def _on_chunk(self, data: bytes, receive_mono_ns: int) -> None:
        node_now, mono_now = self._ctx.now_ns(), time.monotonic_ns()
        for sample in self.parser.feed(data):
            self._handle(sample, receive_mono_ns, mono_now, node_now)

    def _handle(self, sample: RawSample, receive_mono_ns: int, mono_now: int, node_now: int) -> None:
        if sample.seq is not None:
            event, lost = self.sequence.update(sample.seq)
            if event is SeqEvent.RESET:
                self.clock.reset()
                # throttled: a counter that does not advance (stuck firmware) resets at every frame
                self._log.warning(f'device reset: seq jumped to {sample.seq}; clock estimate restarted'
                                  f' ({self.sequence.resets} so far)', throttle_duration_sec=5.0)
            elif lost:
                self.counters.increment('dropped', lost)
        if sample.saturated:
            self.counters.increment('saturated')
        if sample.device_time_us is not None:
            implausible_before = self.clock.implausible
            sampled_mono = self.clock.map(sample.device_time_us, receive_mono_ns)
            if self.clock.implausible != implausible_before:
                self._log_clock_state()
        else:
            sampled_mono = receive_mono_ns
        stamp = to_node_clock(sampled_mono, mono_now, node_now)
        with self._lock:
            stamp = max(stamp, self._last_stamp_ns)  # stamps never run backwards (clock restarts)
            self._last_stamp_ns = stamp
            if sample.device_time_us is not None:  # unwrapped: continuous across the uint32 wrap
                self._last_offset_ns = stamp - self.clock.device_ns
        raw, normalized = self.normalizer.process(sample.readings)
        if raw is None:
            self.counters.increment('before_baseline')
            return
        try:
            self._raw_pub.publish(numpy_to_taxels(raw, self.params.pad_names, False, stamp, self.frame_ids))
            if normalized is not None and self._norm_pub is not None:
                self._norm_pub.publish(numpy_to_taxels(normalized, self.params.pad_names, True, stamp, self.frame_ids))
            self.counters.increment('published')
        except ConversionError as error:  # a non-finite csv value slipping through would be a parser bug
            self.counters.increment('conversion_errors')
            self._log.error(f'sample at byte {sample.offset} not published: {error}', throttle_duration_sec=5.0)

    def _log_clock_state(self) -> None:
        if self.clock.implausible:
            self._log.warning(
                f'device clock implausible: it advanced {self.clock.implausible_rate:.3g} s per host second'
                ' (a stalled timer, or millis() sent as device_time_us?); stamping with receive times'
                ' until it keeps pace with the host again', throttle_duration_sec=10.0)
        else:
            self._log.info('device clock keeps pace with the host again; stamping with device time')

    # --- executor thread -----------------------------------------------------------------------
    def _on_set_parameters(self, changes: list[Parameter]) -> SetParametersResult:
        for change in changes:
            if change.name == 'zero_timeout_s':
                self._zero_timeout_s = float(change.value)
        return SetParametersResult(True)

    async def _on_zero(self, request: Any, response: Any) -> Any:
        """Re-record the baseline; answer when it is in force (or fail after ``zero_timeout_s``)."""
        try:
            future = self.normalizer.request_zero()
        except ValueError as error:
            response.success, response.message = False, str(error)
            return response
        done = Future()
        # The baseline completes on the reader thread; finishing `done` on the executor thread
        # wakes a waiting rclpy executor at once (its guard condition) instead of at its next timer.
        future.add_done_callback(lambda f: self._ctx.call_soon_threadsafe(lambda: done.set_result(True)))
        timeout = self._zero_timeout_s
        timer = self._ctx.create_timer(timeout, lambda: done.set_result(False))
        try:
            in_time = await done
        finally:
            timer.cancel()
        if in_time and future.exception() is None:
            baseline = future.result()
            response.success = True
            response.message = (f'new baseline from {self.params.baseline_samples} samples in force'
                                f' (mean |baseline| {float(np.mean(np.abs(baseline))):.3g} uT)')
        elif in_time:  # the request was abandoned (the node is shutting down)
            response.success = False
            response.message = f'zero aborted: {future.exception()}; the previous baseline stays in force'
        else:
            self.normalizer.withdraw(future)
            state = 'connected' if self.reader.connected else f'disconnected ({self.reader.last_error})'
            response.success = False
            response.message = (f'no new baseline within {timeout:g} s: the sensor is {state};'
                                ' the previous baseline stays in force')
        self._log.info(f'zero: {response.message}')
        return response

    def _update_status(self) -> None:
        with self._lock:
            offset_ns = self._last_offset_ns
        level, message, values = self._status(self, offset_ns)
        self._diagnostics.update('sensor', level, message, values)

    def shutdown(self) -> None:
        """Stop the reader thread and fail pending zero requests."""
        self.reader.stop()
        self.normalizer.cancel_pending('driver node shutting down')
        self._status_timer.cancel()
        self._diagnostics.cancel()


def main(args: list[str] | None = None) -> int:
    """``ros2 run vt_sensor_driver driver_node`` (rclpy is imported only here); the exit status."""
    from vt_runtime.ros_adapter import spin_node

    return spin_node(DriverNode, 'driver_node', args)
