"""The e-stop service's work: latch at once, then find out whether the arm really got the stop.

An operator who presses the e-stop must learn when the stop did not reach the arm (no link,
xarm_ros2's ``set_state`` not available, a non-zero ``ret``), so they stop it by hand; the latch
holds either way, so nothing the bridge sends can move the arm afterwards.
"""

from __future__ import annotations

import logging
from typing import Any

from vt_policy_bridge.errors import BackendError
from vt_policy_bridge.safety import SafetyLayer
from vt_policy_bridge.zeroing import sleep
from vt_runtime.context import Future, NodeContext

_LOG = logging.getLogger('vt.policy.estop')

#: how long the e-stop waits for the controller's answer to the stop, seconds
ANSWER_TIMEOUT_S = 1.0


async def estop(ctx: NodeContext, safety: SafetyLayer, detail: str, on_latched: Any = None) -> str:
    """Latch and stop (``on_latched()`` runs right after, e.g. to end the episode); '' once confirmed.

    :returns: why the stop is not known to have reached the arm ('' when it did).
    """
    problem = ''
    pending = None
    try:
        pending = safety.estop(detail, ctx.now_ns())
    except BackendError as exc:
        problem = f'the stop command was not sent: {exc}'
    if on_latched is not None:
        on_latched()
    if pending is not None:
        problem = await stop_answer(ctx, pending)
    if problem:
        _LOG.error('e-stop latched, but %s', problem)
    return problem


def answer_message(problem: str) -> str:
    """The e-stop service's answer text for :func:`estop`'s result."""
    if problem:
        return f'e-stop latched (no further commands), but {problem}: stop the arm by hand'
    return 'arm stopped; /vt/policy/reset re-enables it'


async def stop_answer(ctx: NodeContext, pending: Any, timeout_s: float = ANSWER_TIMEOUT_S) -> str:
    """Wait (bounded, node clock) for the future of a stop call; '' when the controller confirmed (``ret`` 0)."""
    answer = Future()
    pending.add_done_callback(answer.set_result)
    sleep(ctx, timeout_s).add_done_callback(lambda _: answer.set_result(None))
    done = await answer
    if done is None:
        return f'the controller did not answer the stop within {timeout_s:g} s'
    if done.exception() is not None:
        return f'the stop failed: {done.exception()}'
    ret = getattr(done.result(), 'ret', 0)
    return f'the controller answered the stop with ret {ret}' if ret != 0 else ''
