"""Calling a ``std_srvs/Trigger`` (the driver's tactile zero) from an ``async`` service, bounded.

The bridge re-zeroes the tactile baseline before every episode and must not act before the
driver answered, nor wait forever: :func:`call_trigger` waits for the service to appear (ROS
discovery may take a moment) and for its answer, both within one deadline on the node's clock,
using only :class:`vt_runtime.context.Future` and timers, so it runs under rclpy and in-process.
"""

from __future__ import annotations

from typing import Any

from vt_msgs_py.typestore import new_message
from vt_runtime.context import Client, Future, NodeContext


def sleep(ctx: NodeContext, seconds: float) -> Future:
    """A future completed after ``seconds`` of the node's clock (a one-shot timer)."""
    done = Future()
    timer: list[Any] = []

    def fire() -> None:
        timer[0].cancel()
        done.set_result(None)

    timer.append(ctx.create_timer(seconds, fire))
    return done


async def call_trigger(ctx: NodeContext, client: Client, timeout_s: float, what: str) -> str:
    """Call the Trigger service of ``client``; '' on success, otherwise why not (names the service).

    :param timeout_s: deadline for the service to appear and answer, seconds of the node's clock.
    :param what: how the message names the service, e.g. ``'tactile zero service'``.
    """
    name = client.srv_name
    deadline = ctx.now_ns() + int(timeout_s * 1e9)
    while not client.service_is_ready():
        if ctx.now_ns() >= deadline:
            return f'{what} {name} is not available'
        await sleep(ctx, 0.1)
    answer = Future()
    call = client.call_async(new_message('std_srvs/srv/Trigger_Request'))
    call.add_done_callback(answer.set_result)
    sleep(ctx, max(0.001, (deadline - ctx.now_ns()) / 1e9)).add_done_callback(lambda _: answer.set_result(None))
    done = await answer
    if done is None:
        client.remove_pending_request(call)  # rclpy would keep the unanswered call for good
        return f'{what} {name} did not answer within {timeout_s:g} s'
    if done.exception() is not None:
        return f'{what} {name} failed: {done.exception()}'
    result = done.result()
    if not result.success:
        return f'{what} {name} refused: {result.message}'
    return ''
