"""SIGTERM and SIGHUP stop a command like Ctrl-C, once, so that what it records is finished, not cut off.

What a supervisor sends: ``timeout`` signals the process and then its process group, systemd
and ``docker stop`` send SIGTERM (SIGKILL only after a grace period), a closed terminal sends
SIGHUP. The first of them raises :class:`KeyboardInterrupt` in the main thread, which the
command handles as Ctrl-C (shut the graph down, close the episode, finish the bag); every later
one is ignored, so that it cannot interrupt that shutdown.

"Once" has to hold even when two signals come within microseconds: Python resets a signal's
"tripped" flag before it calls the handler, so a signal that arrives while the handler runs,
before it has set ``SIG_IGN``, calls the handler a second time once the first has raised. On a
loaded machine (the main thread preempted inside the handler) that is what ``timeout`` produced,
and the second :class:`KeyboardInterrupt` escaped the shutdown. The handler therefore keeps its
own "already stopping" state.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator
from typing import Any

STOP_SIGNALS: tuple[signal.Signals, ...] = (signal.SIGTERM,) + (
    (signal.SIGHUP,) if hasattr(signal, 'SIGHUP') else ())


def once_as_interrupt() -> Callable[[int, Any], None]:
    """A signal handler that raises :class:`KeyboardInterrupt` the first time it runs and then only
    ignores (it sets ``SIG_IGN`` for :data:`STOP_SIGNALS` as it raises)."""
    stopping = threading.Event()

    def handler(signum: int, frame: Any) -> None:
        if stopping.is_set():
            return  # a stop signal that arrived while the first one was being handled
        stopping.set()
        for sig in STOP_SIGNALS:
            signal.signal(sig, signal.SIG_IGN)
        raise KeyboardInterrupt(f'signal {signum}')

    handler.stopping = stopping  # type: ignore[attr-defined]
    return handler


@contextlib.contextmanager
def finishing() -> Iterator[None]:
    """Within the block (a command finishing its output: closing an episode, writing a bag's summary),
    every stop signal and Ctrl-C are ignored, so that none can cut the output short; restored after.

    A command whose run ended by itself (``--duration``, the end of a bag) is not "stopping" yet, so
    without this a supervisor's SIGTERM landing in its finish would raise there.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {sig: signal.signal(sig, signal.SIG_IGN) for sig in (*STOP_SIGNALS, signal.SIGINT)}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


@contextlib.contextmanager
def stop_signals_interrupt() -> Iterator[None]:
    """Within the block, the first SIGTERM/SIGHUP raises KeyboardInterrupt (main thread only).

    On leaving, the previous handlers are restored, unless a stop signal came: then they stay
    ignored, because the command is finishing its output and is about to exit.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    handler = once_as_interrupt()
    # a signal ignored on entry stays ignored: `nohup` sets SIGHUP so, and a closed terminal must not
    # stop a recording started with it
    previous = {sig: signal.signal(sig, handler) for sig in STOP_SIGNALS if signal.getsignal(sig) != signal.SIG_IGN}
    try:
        yield
    finally:
        stopping = handler.stopping.is_set()  # type: ignore[attr-defined]
        for sig, old in previous.items():
            signal.signal(sig, signal.SIG_IGN if stopping else old)
