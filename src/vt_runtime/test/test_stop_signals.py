"""The stop-signal handler: the first SIGTERM/SIGHUP interrupts, every later one is ignored."""

from __future__ import annotations

import os
import signal

import pytest

from vt_runtime.stop_signals import STOP_SIGNALS, finishing, once_as_interrupt, stop_signals_interrupt


def test_a_second_call_of_the_handler_does_not_interrupt_the_shutdown() -> None:
    """Python calls a handler again for a signal that came while it ran (before it set SIG_IGN): on a
    loaded machine `timeout`'s second SIGTERM did, and its KeyboardInterrupt cut the bag's finish."""
    with stop_signals_interrupt():
        handler = signal.getsignal(signal.SIGTERM)
        assert callable(handler)
        with pytest.raises(KeyboardInterrupt, match='signal 15'):
            handler(signal.SIGTERM, None)
        assert handler(signal.SIGTERM, None) is None  # the race's second call
        assert handler(signal.SIGHUP, None) is None
        assert all(signal.getsignal(sig) == signal.SIG_IGN for sig in STOP_SIGNALS)
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_IGN  # stopping: stays ignored until exit
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGHUP, signal.SIG_DFL)


def test_real_signals_interrupt_once_and_handlers_come_back_when_none_came() -> None:
    with stop_signals_interrupt():
        pass
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL
    interrupts = 0
    with stop_signals_interrupt():
        for _ in range(3):
            try:
                os.kill(os.getpid(), signal.SIGTERM)
                signal.sigtimedwait([], 0)  # let Python run the handler here
            except KeyboardInterrupt:
                interrupts += 1
    assert interrupts == 1
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGHUP, signal.SIG_DFL)


def test_each_block_has_its_own_once() -> None:
    first, second = once_as_interrupt(), once_as_interrupt()
    with pytest.raises(KeyboardInterrupt):
        first(signal.SIGTERM, None)
    with pytest.raises(KeyboardInterrupt):  # a command run again in one process (tests) stops again
        second(signal.SIGTERM, None)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGHUP, signal.SIG_DFL)


def test_a_signal_ignored_on_entry_stays_ignored() -> None:
    """`nohup` starts the command with SIGHUP ignored: closing the terminal must not stop the recording."""
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    try:
        with stop_signals_interrupt():
            assert signal.getsignal(signal.SIGHUP) == signal.SIG_IGN
            assert callable(signal.getsignal(signal.SIGTERM))
            os.kill(os.getpid(), signal.SIGHUP)  # ignored: no KeyboardInterrupt
        assert signal.getsignal(signal.SIGHUP) == signal.SIG_IGN
    finally:
        signal.signal(signal.SIGHUP, signal.SIG_DFL)
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL


def test_nothing_interrupts_a_finish_but_a_third_ctrl_c() -> None:
    """A run that ended by itself is not stopping yet: a SIGTERM (or Ctrl-C) during its bag's finish
    used to raise there and leave the bag without its summary. A user who insists (a disk that never
    takes the last chunk) gets out with the third Ctrl-C."""
    with stop_signals_interrupt():
        with finishing():
            for sig in (signal.SIGTERM, signal.SIGHUP, signal.SIGINT, signal.SIGINT):
                os.kill(os.getpid(), sig)  # ignored or counted, all of them
            assert all(signal.getsignal(s) == signal.SIG_IGN for s in STOP_SIGNALS)
            with pytest.raises(KeyboardInterrupt, match='finish abandoned'):
                os.kill(os.getpid(), signal.SIGINT)
        assert callable(signal.getsignal(signal.SIGTERM))  # the once-handler is back for the rest
        assert signal.getsignal(signal.SIGINT) == signal.default_int_handler
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL
