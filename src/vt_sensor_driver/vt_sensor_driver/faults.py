"""What a noisy UART, a loose cable, a brown-out or wrong firmware do to a link: :class:`Faults`.

The fault description of :class:`~vt_sensor_driver.fake_device.FakeDevice` (which re-exports it),
kept apart from the pty machinery so that each stays one concern.
"""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True, kw_only=True)
class Faults:
    """Fault injection; probabilities are per frame (at most one corruption per frame).

    Keyword-only: a field added later cannot shift a caller's positional values into the wrong faults.

    :param garbage: probability of a burst of random bytes before a frame.
    :param garbage_max_bytes: bursts are 1..this many bytes.
    :param bit_flips: probability that one random bit of a frame is flipped.
    :param drop_bytes: probability that 1..4 random bytes of a frame are left out.
    :param truncate: probability that a frame is cut short (the rest is never sent).
    :param disconnect_every_s: close the pty this often, seconds (``None``: never).
    :param reconnect_after_s: open a new pty this long after a disconnect, seconds.
    :param clock_drift_ppm: the device clock runs this many ppm fast (negative: slow).
    :param clock_scale: device microseconds per real microsecond, on top of the drift: 0.001 is
        firmware sending ``millis()`` as ``device_time_us``, 0 a stalled timer (constant time).
    :param reset_on_reconnect: after a disconnect, restart seq and device time at 0 (a reboot).
    :param latency_jitter_s: write each frame a random 0..this many seconds after sampling it (USB
        polling and host buffering: what the device-time stamps take out), seconds.
    """

    garbage: float = 0.0
    garbage_max_bytes: int = 48
    bit_flips: float = 0.0
    drop_bytes: float = 0.0
    truncate: float = 0.0
    disconnect_every_s: float | None = None
    reconnect_after_s: float = 0.5
    clock_drift_ppm: float = 0.0
    clock_scale: float = 1.0
    reset_on_reconnect: bool = False
    latency_jitter_s: float = 0.0

    def __post_init__(self) -> None:
        for name in ('garbage', 'bit_flips', 'drop_bytes', 'truncate'):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f'{name} must be a probability in [0, 1], got {value}')
        if self.bit_flips + self.drop_bytes + self.truncate > 1.0:
            raise ValueError('bit_flips + drop_bytes + truncate must not exceed 1 (one corruption per frame)')
        if self.garbage_max_bytes < 1:
            raise ValueError(f'garbage_max_bytes must be >= 1, got {self.garbage_max_bytes}')
        if self.disconnect_every_s is not None and self.disconnect_every_s <= 0:
            raise ValueError(f'disconnect_every_s must be positive, got {self.disconnect_every_s}')
        if not 0.0 <= self.latency_jitter_s < 1.0:
            raise ValueError(f'latency_jitter_s must be in [0, 1) s, got {self.latency_jitter_s}')
        for name in ('clock_scale', 'reconnect_after_s'):
            if getattr(self, name) < 0:
                raise ValueError(f'{name} must be >= 0, got {getattr(self, name)}')
