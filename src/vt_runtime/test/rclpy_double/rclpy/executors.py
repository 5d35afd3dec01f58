"""rclpy/rclpy/executors.py (Jazzy; docs.ros.org/en/jazzy/p/rclpy/rclpy.executors.html):
Executor(*, context=None), SingleThreadedExecutor(*, context=None),
MultiThreadedExecutor(num_threads=None, *, context=None), ExternalShutdownException.

``spin()`` runs until the context is shut down, which rclpy reports by raising
``ExternalShutdownException`` from the wait (executors.py ``_wait_for_ready_callbacks``).
Callbacks that are coroutine functions are awaited (``await_or_execute``); unfinished ones
are resumed on later spins, as rclpy's Tasks are. An entity runs only when its callback group
can execute, and its group is held until its callback has finished -- a coroutine's, until the
coroutine returns (``_make_handler``; see :mod:`rclpy.callback_groups`). Work runs on the
spinning thread (the double's MultiThreadedExecutor does not start threads; it only records
``num_threads``).
"""

from __future__ import annotations

import inspect
import threading
import time
from typing import Any

from rclpy.context import Context
from rclpy.task import Future, Task
from rclpy.utilities import get_default_context


class ExternalShutdownException(Exception):  # noqa: N818 - rclpy's own name
    """Context has been shutdown."""


class ShutdownException(Exception):  # noqa: N818 - rclpy's own name
    """Signal that executor was shut down."""


class Executor:
    def __init__(self, *, context: Context | None = None) -> None:
        self._context = get_default_context() if context is None else context
        self._nodes: list[Any] = []
        self._tasks: list[Task] = []
        self._is_shutdown = False
        self._wake_event = threading.Event()
        self.callback_errors: list[BaseException] = []

    @property
    def context(self) -> Context:
        return self._context

    def add_node(self, node: Any) -> bool:
        if node in self._nodes:
            return False
        self._nodes.append(node)
        node.executor = self
        for entity in [*node.subscriptions_, *node.guards_, *node.clients_]:
            entity._wake = self._wake_event.set
        return True

    def remove_node(self, node: Any) -> None:
        if node in self._nodes:
            self._nodes.remove(node)

    def get_nodes(self) -> list[Any]:
        return list(self._nodes)

    def create_task(self, callback: Any, *args: Any, **kwargs: Any) -> Task:
        """executors.py: run ``callback`` (a callable or coroutine function) during spin; a Future."""
        task = Task(callback, args, kwargs, executor=self)
        self._tasks.append(task)
        self._wake_event.set()
        return task

    def wake(self) -> None:
        self._wake_event.set()

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        self._is_shutdown = True
        self._nodes = []
        return True

    def _run(self, entity: Any, callback: Any, *args: Any) -> Any:
        """Run ``entity``'s callback inside its callback group (held until a coroutine finishes)."""
        group = entity.callback_group
        if not group.beginning_execution(entity):
            raise AssertionError('the double took an entity whose group cannot execute')
        if inspect.iscoroutinefunction(callback):
            task = Task(callback, args)
            task.add_done_callback(lambda _: group.ending_execution(entity))
            task()
            if not task.done():
                self._tasks.append(task)
            return task
        try:
            return callback(*args)
        finally:
            group.ending_execution(entity)

    def _next_work(self) -> Any:
        for node in list(self._nodes):
            for entity in [*node.subscriptions_, *node.guards_, *node.clients_]:
                entity._wake = self._wake_event.set
            free = lambda entity: entity.callback_group.can_execute(entity)  # noqa: E731
            for sub in list(node.subscriptions_):
                if sub._queue and free(sub):
                    return lambda s=sub: self._run(s, s.callback, s._queue.popleft())
            for guard in list(node.guards_):
                if free(guard) and guard._take():
                    return lambda g=guard: self._run(g, g.callback)
            for service in list(node.services_):
                if service._requests and free(service):
                    return lambda s=service: self._serve(s)
            for client in list(node.clients_):
                if client._responses and free(client):
                    return lambda c=client: self._run(c, self._take_response, c)
            for timer in list(node.timers_):
                if free(timer) and timer._due():
                    timer._advance()
                    return lambda t=timer: self._run(t, t.callback)
        self._tasks = [task for task in self._tasks if not task.done()]
        if self._tasks:
            task = self._tasks.pop(0)
            self._tasks.append(task)  # round robin: a task waiting on a future does not starve the others
            return task
        return None

    @staticmethod
    def _take_response(client: Any) -> None:
        future, answer = client._responses.popleft()
        if all(pending is not future for pending in client._pending_requests.values()):
            return  # removed by the caller: rclpy drops the response
        if answer.exception() is not None:
            future.set_exception(answer.exception())
        else:
            future.set_result(answer.result())

    def _serve(self, service: Any) -> None:
        request, future = service._requests.popleft()
        result = self._run(service, service.callback, request, service.srv_type.Response())
        if isinstance(result, Future):
            result.add_done_callback(lambda done: future.set_result(done.result()))
        else:
            future.set_result(result)

    def spin_once(self, timeout_sec: float | None = None) -> None:
        if not self._context.ok():
            raise ExternalShutdownException()
        deadline = None if timeout_sec is None or timeout_sec < 0 else time.monotonic() + timeout_sec
        while True:
            work = self._next_work()
            if work is not None:
                work()
                return
            if not self._context.ok():
                raise ExternalShutdownException()
            remaining = 0.01 if deadline is None else min(0.01, deadline - time.monotonic())
            if remaining <= 0:
                return
            self._wake_event.wait(remaining)
            self._wake_event.clear()

    def spin(self) -> None:
        while self._context.ok() and not self._is_shutdown:
            self.spin_once()

    def spin_until_future_complete(self, future: Future, timeout_sec: float | None = None) -> None:
        deadline = None if timeout_sec is None else time.monotonic() + timeout_sec
        while self._context.ok() and not future.done():
            if deadline is not None and time.monotonic() > deadline:
                return
            self.spin_once(timeout_sec=0.01)


class SingleThreadedExecutor(Executor):
    def __init__(self, *, context: Context | None = None) -> None:
        super().__init__(context=context)


class MultiThreadedExecutor(Executor):
    def __init__(self, num_threads: int | None = None, *, context: Context | None = None) -> None:
        super().__init__(context=context)
        self.num_threads = num_threads
