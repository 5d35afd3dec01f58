"""geometry_msgs/msg (common_interfaces: Vector3.msg, Wrench.msg, WrenchStamped.msg)."""

from _rosidl_double import message

Vector3 = message('geometry_msgs.msg', 'Vector3', {'x': 'double', 'y': 'double', 'z': 'double'})
Wrench = message('geometry_msgs.msg', 'Wrench', {'force': 'geometry_msgs/Vector3', 'torque': 'geometry_msgs/Vector3'})
WrenchStamped = message('geometry_msgs.msg', 'WrenchStamped', {
    'header': 'std_msgs/Header', 'wrench': 'geometry_msgs/Wrench',
})
