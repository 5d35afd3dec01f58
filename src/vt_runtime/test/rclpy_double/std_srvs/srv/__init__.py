"""std_srvs/srv/Trigger (common_interfaces: request empty, response bool success + string message)."""

from _rosidl_double import service

Trigger = service('std_srvs.srv', 'Trigger', {}, {'success': 'boolean', 'message': 'string'})
