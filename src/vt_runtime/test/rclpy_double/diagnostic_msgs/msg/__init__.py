"""diagnostic_msgs/msg (common_interfaces: DiagnosticArray.msg, DiagnosticStatus.msg with byte level, KeyValue.msg).

``byte`` is rosidl's ``octet``: the Python value is ``bytes`` of length 1, and the constants
are bytes too (``OK = b'\\x00'``), as rosidl_generator_py's ``constant_value_to_py`` renders them.
"""

from _rosidl_double import message

KeyValue = message('diagnostic_msgs.msg', 'KeyValue', {'key': 'string', 'value': 'string'})
DiagnosticStatus = message('diagnostic_msgs.msg', 'DiagnosticStatus', {
    'level': 'octet', 'name': 'string', 'message': 'string', 'hardware_id': 'string',
    'values': 'sequence<diagnostic_msgs/KeyValue>',
}, constants={'OK': b'\x00', 'WARN': b'\x01', 'ERROR': b'\x02', 'STALE': b'\x03'})
DiagnosticArray = message('diagnostic_msgs.msg', 'DiagnosticArray', {
    'header': 'std_msgs/Header', 'status': 'sequence<diagnostic_msgs/DiagnosticStatus>',
})
