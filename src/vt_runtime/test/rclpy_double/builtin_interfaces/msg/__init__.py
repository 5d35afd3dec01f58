"""builtin_interfaces/msg (rcl_interfaces repo, builtin_interfaces/msg/Time.msg: int32 sec, uint32 nanosec)."""

from _rosidl_double import message

Time = message('builtin_interfaces.msg', 'Time', {'sec': 'int32', 'nanosec': 'uint32'})
