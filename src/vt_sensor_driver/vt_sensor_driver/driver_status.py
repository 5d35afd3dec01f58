"""The driver's ``/diagnostics`` status: every loss counted and visible, once a second.

AnySkin/ReSkin wrappers publish bare arrays and say nothing when frames go missing; here the
status names the connection state and carries every counter a firmware or cabling problem
moves (keys listed in the package README). The level is ERROR while the device is not
connected, WARN when samples are not flowing, the device clock is implausible (stamps fell back to
receive times), no baseline is in force yet, or frames were lost or rejected since the previous
status, OK otherwise.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from vt_sensor_driver.driver_node import DriverNode

#: Keys of the ``sensor`` status, in order (``rejected.<reason>`` keys follow for each reason seen).
STATUS_KEYS = (
    'connected', 'port', 'protocol', 'rate_hz', 'published', 'dropped', 'crc_failures', 'rejected',
    'resyncs', 'bytes_discarded', 'reconnects', 'failed_attempts', 'device_resets', 'clock_offset_s',
    'clock_drift_ppm', 'clock_resets', 'clock_implausible', 'stamp_source', 'latency_ms', 'saturated', 'before_baseline', 'baseline',
    'normalized', 'callback_errors', 'reader_scheduling',
)


class SensorStatus:
    """Builds the ``sensor`` status; remembers the loss count of the previous one."""

    def __init__(self) -> None:
        self._lost = 0

    def __call__(self, node: DriverNode, clock_offset_ns: int | None) -> tuple[str, str, dict[str, Any]]:
        """Return ``(level, message, values)`` for the ``sensor`` status of ``node``.

        :param clock_offset_ns: node time minus device time of the last sample, nanoseconds
            (``None`` when the framing has no device clock).
        """
        lost_before = self._lost
        level, message, values = _status(node, clock_offset_ns, lost_before)
        self._lost = values['dropped'] + values['rejected'] + values['resyncs']
        return level, message, values


def _status(node: DriverNode, clock_offset_ns: int | None, lost_before: int) -> tuple[str, str, dict[str, Any]]:
    reader, parser, counters, normalizer = node.reader, node.parser, node.counters, node.normalizer
    stats = parser.stats.snapshot()
    rate = counters.rate('published')
    if normalizer.collecting:
        baseline = 'in force, re-zeroing' if normalizer.has_baseline else 'collecting'
    else:
        baseline = 'in force' if normalizer.has_baseline else 'none'
    values: dict[str, Any] = {
        'connected': reader.connected,
        'port': node.params.port,
        'protocol': node.params.protocol,
        'rate_hz': round(rate, 2),
        'published': counters.count('published'),
        'dropped': counters.count('dropped'),
        'crc_failures': parser.stats.rejected.get('crc', 0),
        'rejected': stats['rejected'],
        'resyncs': stats['resyncs'],
        'bytes_discarded': stats['bytes_discarded'],
        'reconnects': reader.reconnects,
        'failed_attempts': reader.failed_attempts,
        'device_resets': node.sequence.resets,
        # a string: 6 significant digits of a float would hide the drift of an epoch-sized offset
        'clock_offset_s': 'n/a' if clock_offset_ns is None else f'{clock_offset_ns / 1e9:.6f}',
        'clock_drift_ppm': round(node.clock.drift_ppm, 2),
        'clock_resets': node.clock.resets,
        'clock_implausible': node.clock.implausible_count,
        'stamp_source': ('receive time (no device clock)' if clock_offset_ns is None
                         else 'receive time (device clock implausible)' if node.clock.implausible else 'device time'),
        'latency_ms': round(node.clock.latency_ns / 1e6, 3),
        'saturated': counters.count('saturated'),
        'before_baseline': counters.count('before_baseline'),
        'baseline': baseline,
        'normalized': node.normalizer.scale is not None,
        'callback_errors': reader.callback_errors,
        'reader_scheduling': (f'SCHED_FIFO {reader.realtime_priority}' if reader.realtime
                              else 'normal (realtime_priority refused)' if reader.realtime_refused else 'normal'),
    }
    for key, value in stats.items():
        if key.startswith('rejected.'):
            values[key] = value
    lost_now = values['dropped'] + values['rejected'] + values['resyncs']
    if not reader.connected:
        return 'ERROR', f'disconnected: {reader.last_error or "not yet connected"}', values
    if rate == 0.0:
        return 'WARN', 'connected, but no samples', values
    if clock_offset_ns is not None and node.clock.implausible:  # persistent: above the transient warnings
        return 'WARN', (f'device clock implausible: it advanced {node.clock.implausible_rate:.3g} s per host'
                        ' second; stamps are receive times'), values
    if not normalizer.has_baseline:
        return 'WARN', 'collecting the first baseline', values
    if lost_now > lost_before:
        return 'WARN', f'{lost_now - lost_before} losses (drops, rejections, resyncs) in the last period', values
    offset = '' if clock_offset_ns is None else ', device clock tracked'
    return 'OK', f'{rate:.1f} Hz{offset}', values
