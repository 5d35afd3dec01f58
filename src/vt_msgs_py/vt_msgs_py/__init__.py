"""Visible Touch messages without ROS: definitions, types, numpy converters and MCAP I/O."""

from vt_msgs_py.errors import BagError, ConfigError, ConversionError, VtError

__all__ = ['BagError', 'ConfigError', 'ConversionError', 'VtError']
