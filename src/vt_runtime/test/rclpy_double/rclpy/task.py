"""rclpy/rclpy/task.py: Future (done, result, exception, set_result, add_done_callback, __await__)
and Task (a coroutine stepped by the executor until it finishes)."""

from __future__ import annotations

import inspect
import threading
from collections.abc import Callable, Generator
from typing import Any


class Future:
    def __init__(self, *, executor: Any = None) -> None:
        self._lock = threading.Lock()
        self._done = False
        self._result: Any = None
        self._exception: BaseException | None = None
        self._callbacks: list[Callable[[Future], None]] = []

    def done(self) -> bool:
        return self._done

    def result(self) -> Any:
        """task.py: the result, raising the stored exception; ``None`` if not done."""
        if self._exception is not None:
            raise self._exception
        return self._result

    def exception(self) -> BaseException | None:
        return self._exception

    def set_result(self, result: Any) -> None:
        with self._lock:
            self._result, self._done = result, True
            callbacks, self._callbacks = self._callbacks, []
        for callback in callbacks:
            callback(self)

    def set_exception(self, exception: BaseException) -> None:
        with self._lock:
            self._exception, self._done = exception, True
            callbacks, self._callbacks = self._callbacks, []
        for callback in callbacks:
            callback(self)

    def add_done_callback(self, callback: Callable[[Future], None]) -> None:
        with self._lock:
            if not self._done:
                self._callbacks.append(callback)
                return
        callback(self)

    def __await__(self) -> Generator[None, None, Any]:
        while not self._done:
            yield
        return self.result()


class Task(Future):
    """task.py: ``Task(handler, args=None, kwargs=None, executor=None)``; calling it steps the coroutine."""

    def __init__(self, handler: Callable[..., Any], args: Any = None, kwargs: Any = None,
                 executor: Any = None) -> None:
        super().__init__(executor=executor)
        self._handler: Any = handler(*(args or ()), **(kwargs or {})) if inspect.iscoroutinefunction(handler) \
            else handler
        self._args, self._kwargs = args or (), kwargs or {}

    def __call__(self) -> None:
        if self._done:
            return
        if inspect.iscoroutine(self._handler):
            try:
                self._handler.send(None)
            except StopIteration as stop:
                self.set_result(stop.value)
            except Exception as exc:  # noqa: BLE001 - stored in the future, as rclpy does
                self.set_exception(exc)
            return
        try:
            self.set_result(self._handler(*self._args, **self._kwargs))
        except Exception as exc:  # noqa: BLE001 - stored in the future, as rclpy does
            self.set_exception(exc)
