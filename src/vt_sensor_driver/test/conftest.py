"""Shared test fixtures: the driver node in the real-time in-process executor with a probe."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest

from vt_msgs_py.convert import taxels_to_numpy
from vt_runtime.context import SENSOR_DATA
from vt_runtime.executor import Executor
from vt_sensor_driver.driver_node import DriverNode
from vt_sensor_driver.transport import ByteSource

FAST_RECONNECT = {'reconnect_backoff_s': 0.02, 'reconnect_backoff_max_s': 0.1}


class Harness:
    """A DriverNode plus a probe subscribed to both taxel topics and /diagnostics."""

    def __init__(self, parameters: dict[str, Any], make_source: Callable[[], ByteSource] | None = None) -> None:
        #: the node clock: the system time at the start, then advancing with the steady clock. The
        #: stamp tests compare stamps with the fake device's monotonic sampling instants, and this
        #: VM's time sync adjusts the system clock by milliseconds now and then (16 ms once, in the
        #: middle of a 3 s stamp test); what they measure is the driver, not that.
        self.wall_minus_mono = time.time_ns() - time.monotonic_ns()
        self.executor = Executor(realtime=True, system_clock=lambda: time.monotonic_ns() + self.wall_minus_mono)
        params = {**FAST_RECONNECT, **parameters}
        if make_source is None:
            self.node = self.executor.spawn(DriverNode, 'driver_node', parameters=params)
        else:
            self.node = DriverNode(self.executor.create_context('driver_node', parameters=params), make_source)
        self.probe = self.executor.create_context('probe')
        self.raw: list[Any] = []
        self.normalized: list[Any] = []
        self.diagnostics: list[Any] = []
        self.receive_ns: list[int] = []
        self.probe.create_subscription('vt_msgs/msg/TaxelArray', '/vt/taxels/raw', self._on_raw, SENSOR_DATA)
        self.probe.create_subscription('vt_msgs/msg/TaxelArray', '/vt/taxels', self.normalized.append, SENSOR_DATA)
        self.probe.create_subscription('diagnostic_msgs/msg/DiagnosticArray', '/diagnostics',
                                       self.diagnostics.append, SENSOR_DATA)

    def _on_raw(self, msg: Any) -> None:
        self.raw.append(msg)
        self.receive_ns.append(self.probe.now_ns())

    def readings(self) -> list[np.ndarray]:
        return [taxels_to_numpy(m).readings for m in self.raw]

    def spin_until(self, predicate: Callable[[], bool], timeout_s: float = 3.0) -> bool:
        return self.executor.spin_until(predicate, timeout_s)

    def spin_for(self, seconds: float) -> None:
        self.executor.spin_for(seconds)

    def status(self) -> dict[str, str]:
        """Values of the last published 'sensor' status."""
        for array in reversed(self.diagnostics):
            for status in array.status:
                if status.name.endswith(': sensor'):
                    return {kv.key: kv.value for kv in status.values} | {'_level': str(status.level),
                                                                          '_message': status.message}
        raise AssertionError('no sensor status published')

    def close(self) -> None:
        self.node.shutdown()
        self.executor.shutdown()
        assert not self.executor.callback_errors, self.executor.callback_errors


@pytest.fixture
def harness() -> Iterator[Callable[..., Harness]]:
    made: list[Harness] = []

    def make(parameters: dict[str, Any], make_source: Callable[[], ByteSource] | None = None) -> Harness:
        made.append(Harness(parameters, make_source))
        return made[-1]

    yield make
    for item in made:
        item.node.reader.stop()
        item.executor.shutdown()
