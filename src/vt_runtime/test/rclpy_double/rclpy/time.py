"""rclpy/rclpy/time.py: Time(*, seconds=0, nanoseconds=0, clock_type=...) with ``nanoseconds``."""

from __future__ import annotations


class Time:
    def __init__(self, *, seconds: float = 0, nanoseconds: int = 0, clock_type: object = None) -> None:
        self._nanoseconds = int(seconds * 1_000_000_000) + int(nanoseconds)
        self.clock_type = clock_type

    @property
    def nanoseconds(self) -> int:
        return self._nanoseconds
