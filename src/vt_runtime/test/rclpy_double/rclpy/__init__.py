"""Test double of rclpy (ROS 2 Jazzy): exactly the subset ``vt_runtime.ros_adapter`` uses.

Every public name keeps Jazzy's signature; each definition cites the file it mirrors in
ros2/rclpy (``rclpy/rclpy/...``; node.py read at commit 32e4eae6, the Jazzy line with
``create_timer(..., autostart=True)`` and ``enable_logger_service``). Behaviour that the
adapter relies on (parameter descriptors, read-only and range checks, QoS matching, the
spin/shutdown sequence) follows those sources; transport is an in-process queue, so the
double exercises the adapter's calls, not a DDS graph.
"""

from __future__ import annotations

from rclpy.context import Context
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import get_default_context, ok, shutdown, try_shutdown  # noqa: F401


# rclpy/rclpy/__init__.py: init(*, args=None, context=None, domain_id=None,
#     signal_handler_options=None) -> None   (Jazzy returns None; rolling returns a context manager)
def init(
    *,
    args: list[str] | None = None,
    context: Context | None = None,
    domain_id: int | None = None,
    signal_handler_options: SignalHandlerOptions | None = None,
) -> None:
    context = get_default_context() if context is None else context
    context.init(args, domain_id=domain_id)
    context.signal_handler_options = signal_handler_options
