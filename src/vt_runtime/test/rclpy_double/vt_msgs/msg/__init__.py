"""vt_msgs/msg/TaxelArray as rosidl would generate it from src/vt_msgs/msg/TaxelArray.msg."""

from _rosidl_double import message

TaxelArray = message('vt_msgs.msg', 'TaxelArray', {
    'header': 'std_msgs/Header', 'pads': 'sequence<string>', 'taxels_per_pad': 'uint32',
    'normalized': 'boolean', 'taxels': 'sequence<geometry_msgs/WrenchStamped>',
})
