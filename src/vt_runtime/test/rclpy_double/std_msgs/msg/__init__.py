"""std_msgs/msg (common_interfaces, std_msgs/msg/Header.msg, String.msg)."""

from _rosidl_double import message

Header = message('std_msgs.msg', 'Header', {'stamp': 'builtin_interfaces/Time', 'frame_id': 'string'})
String = message('std_msgs.msg', 'String', {'data': 'string'})
