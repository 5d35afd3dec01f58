"""sensor_msgs/msg (common_interfaces jazzy: Image.msg, CameraInfo.msg, RegionOfInterest.msg, JointState.msg)."""

from _rosidl_double import message

Image = message('sensor_msgs.msg', 'Image', {
    'header': 'std_msgs/Header', 'height': 'uint32', 'width': 'uint32', 'encoding': 'string',
    'is_bigendian': 'uint8', 'step': 'uint32', 'data': 'sequence<uint8>',
})
RegionOfInterest = message('sensor_msgs.msg', 'RegionOfInterest', {
    'x_offset': 'uint32', 'y_offset': 'uint32', 'height': 'uint32', 'width': 'uint32', 'do_rectify': 'boolean',
})
CameraInfo = message('sensor_msgs.msg', 'CameraInfo', {
    'header': 'std_msgs/Header', 'height': 'uint32', 'width': 'uint32', 'distortion_model': 'string',
    'd': 'sequence<double>', 'k': 'double[9]', 'r': 'double[9]', 'p': 'double[12]',
    'binning_x': 'uint32', 'binning_y': 'uint32', 'roi': 'sensor_msgs/RegionOfInterest',
})
JointState = message('sensor_msgs.msg', 'JointState', {
    'header': 'std_msgs/Header', 'name': 'sequence<string>', 'position': 'sequence<double>',
    'velocity': 'sequence<double>', 'effort': 'sequence<double>',
})
