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
import logging
import signal
import threading
from collections.abc import Callable, Iterator
from typing import Any

STOP_SIGNALS: tuple[signal.Signals, ...] = (signal.SIGTERM,) + (
    (signal.SIGHUP,) if hasattr(signal, 'SIGHUP') else ())
#: Ctrl-C presses during a finish that abandon it
ABANDON_AFTER_PRESSES = 3
_LOG = logging.getLogger('vt.stop_signals')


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
    stop signals are ignored and Ctrl-C is only counted, so that none cuts the output short by accident;
    restored after. The :data:`ABANDON_AFTER_PRESSES`-th Ctrl-C abandons the finish (a disk that never
    takes the last chunk must not leave a user no way out but SIGKILL).

    A command whose run ended by itself (``--duration``, the end of a bag) is not "stopping" yet, so
    without this a supervisor's SIGTERM landing in its finish would raise there.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    presses = [0]

    def on_ctrl_c(signum: int, frame: Any) -> None:
        presses[0] += 1
        if presses[0] >= ABANDON_AFTER_PRESSES:
            signal.signal(signal.SIGINT, signal.default_int_handler)
            raise KeyboardInterrupt('finish abandoned')
        _LOG.warning('finishing the recording; Ctrl-C %d more time(s) abandons it (the file then lacks its '
                     'summary)', ABANDON_AFTER_PRESSES - presses[0])

    previous = {sig: signal.signal(sig, signal.SIG_IGN) for sig in STOP_SIGNALS}
    previous[signal.SIGINT] = signal.signal(signal.SIGINT, on_ctrl_c)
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
