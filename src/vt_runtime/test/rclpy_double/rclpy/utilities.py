"""rclpy/rclpy/utilities.py: get_default_context, ok, shutdown, try_shutdown, remove_ros_args."""

from __future__ import annotations

import sys
import threading
from collections.abc import Sequence

from rclpy.context import Context

_default_context: Context | None = None
_lock = threading.Lock()


def get_default_context(*, shutting_down: bool = False) -> Context:
    global _default_context
    with _lock:
        if _default_context is None:
            _default_context = Context()
        if shutting_down:
            old, _default_context = _default_context, None
            return old
        return _default_context


def ok(*, context: Context | None = None) -> bool:
    return (get_default_context() if context is None else context).ok()


def shutdown(*, context: Context | None = None) -> None:
    (get_default_context(shutting_down=True) if context is None else context).shutdown()


def try_shutdown(*, context: Context | None = None) -> None:
    """utilities.py: shut down the context if it is still initialized (no error otherwise)."""
    if context is None:
        get_default_context(shutting_down=True).try_shutdown()
    else:
        context.try_shutdown()


def remove_ros_args(args: Sequence[str] | None = None) -> list[str]:
    """utilities.py -> rcl_remove_ros_arguments: drop every ``--ros-args ... [--]`` section."""
    args = sys.argv if args is None else args
    out: list[str] = []
    inside = False
    for arg in args:
        if arg == '--ros-args':
            inside = True
        elif inside and arg == '--':
            inside = False
        elif not inside:
            out.append(arg)
    return out


def ros_arguments(args: Sequence[str]) -> tuple[list[str], dict[str, str]]:
    """Double-only helper: the ``-r from:=to`` rules and ``-p name:=value`` texts in ``args``."""
    remaps: list[str] = []
    params: dict[str, str] = {}
    inside = False
    items = list(args)
    index = 0
    while index < len(items):
        arg = items[index]
        if arg == '--ros-args':
            inside = True
        elif inside and arg == '--':
            inside = False
        elif inside and arg in ('-r', '--remap') and index + 1 < len(items):
            remaps.append(items[index + 1])
            index += 1
        elif inside and arg in ('-p', '--param') and index + 1 < len(items):
            name, _, value = items[index + 1].partition(':=')
            params[name] = value
            index += 1
        index += 1
    return remaps, params
