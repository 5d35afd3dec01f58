"""Robot backends behind one interface, chosen by name.

Built in: ``dry_run``, ``xarm_sdk``, ``xarm_ros2``. Other packages add theirs through the entry
point group ``vt_policy_bridge.backends`` (``sim = vt_sim.bridge_backend:SimBackend``), so the
simulated rig plugs in without this package importing MuJoCo.
"""

from __future__ import annotations

from importlib import import_module
from importlib.metadata import entry_points

from vt_msgs_py.errors import ConfigError
from vt_policy_bridge.backends.base import BackendOptions, RobotBackend, RobotState

_BUILT_IN = {
    'dry_run': 'vt_policy_bridge.backends.dry_run:DryRunBackend',
    'xarm_sdk': 'vt_policy_bridge.backends.xarm_sdk:XArmSdkBackend',
    'xarm_ros2': 'vt_policy_bridge.backends.xarm_ros2:XArmRos2Backend',
}
ENTRY_POINT_GROUP = 'vt_policy_bridge.backends'


def available_backends() -> list[str]:
    """Built-in names plus those registered by other packages."""
    return sorted(set(_BUILT_IN) | {ep.name for ep in entry_points(group=ENTRY_POINT_GROUP)})


def backend_class(name: str) -> type[RobotBackend]:
    """The class registered as ``name``.

    :raises ConfigError: for an unknown name (listing the known ones), e.g. ``sim`` before vt_sim
        registers its backend.
    """
    target = _BUILT_IN.get(name)
    if target is None:
        for ep in entry_points(group=ENTRY_POINT_GROUP):
            if ep.name == name:
                return ep.load()
        raise ConfigError('backend', 'backend', f'{name!r} is not one of {", ".join(available_backends())}'
                          + (' (the sim backend comes with vt_sim)' if name == 'sim' else ''))
    module, _, attr = target.partition(':')
    return getattr(import_module(module), attr)


def make_backend(name: str, options: BackendOptions) -> RobotBackend:
    """Construct (not connect) the backend called ``name``."""
    return backend_class(name)(options)


__all__ = ['BackendOptions', 'RobotBackend', 'RobotState', 'available_backends', 'backend_class', 'make_backend']
