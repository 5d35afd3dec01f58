"""rclpy/rclpy/logging.py: get_logger(name) -> RcutilsLogger."""

from rclpy.impl.rcutils_logger import RcutilsLogger


def get_logger(name: str) -> RcutilsLogger:
    return RcutilsLogger(name)
