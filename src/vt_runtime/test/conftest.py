"""Shared fixtures: the rclpy test double on ``sys.path`` (only for the tests that ask for it)."""

from __future__ import annotations

import importlib
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace

import pytest

DOUBLE_DIR = Path(__file__).parent / 'rclpy_double'
_DOUBLE_TOP = ('rclpy', 'rcl_interfaces', 'sensor_msgs', 'std_msgs', 'builtin_interfaces', 'geometry_msgs',
               'diagnostic_msgs', 'vt_msgs', 'std_srvs', '_rosidl_double')


def _purge() -> None:
    for name in list(sys.modules):
        if name.split('.')[0] in _DOUBLE_TOP or name == 'vt_runtime.ros_adapter':
            del sys.modules[name]
    import vt_runtime

    # `from vt_runtime import ros_adapter` would otherwise return the stale submodule attribute
    vars(vt_runtime).pop('ros_adapter', None)


@pytest.fixture(scope='module')
def ros_modules() -> Iterator[SimpleNamespace]:
    """Import the double and the adapter with the double first on ``sys.path``; undo afterwards."""
    sys.path.insert(0, str(DOUBLE_DIR))
    _purge()
    import rclpy
    import rclpy.executors
    import rclpy.node
    import rclpy.parameter
    import rclpy.qos

    from vt_runtime import ros_adapter

    try:
        yield SimpleNamespace(rclpy=rclpy, adapter=ros_adapter)
    finally:
        sys.path.remove(str(DOUBLE_DIR))
        _purge()


@pytest.fixture
def ros(ros_modules: SimpleNamespace) -> Iterator[SimpleNamespace]:
    """A freshly initialised default context per test (``rclpy.init``), shut down afterwards."""
    rclpy = ros_modules.rclpy
    rclpy.init(args=['test'])
    try:
        yield ros_modules
    finally:
        rclpy.try_shutdown()


@pytest.fixture
def test_nodes_dist(tmp_path: Path) -> Iterator[str]:
    """A real installed distribution 'vt-testnodes' with two 'vt_runtime.nodes' entry points.

    Written as a dist-info folder on sys.path, which is exactly what pip leaves behind, so
    importlib.metadata finds it the way it finds the workspace packages.
    """
    site = tmp_path / 'site'
    package = site / 'vt_testnodes'
    package.mkdir(parents=True)
    (package / '__init__.py').write_text(textwrap.dedent('''
        class EchoNode:
            def __init__(self, ctx):
                self.ctx = ctx

        class FailingNode:
            """Its timer raises: the graph survives, the run reports a failure."""

            def __init__(self, ctx):
                ctx.create_timer(0.1, self.tick)

            def tick(self):
                raise RuntimeError('tick failed')

        NOT_A_CLASS = 3
        '''))
    (package / 'broken.py').write_text('raise ImportError("cv2 is missing")\n')
    info = site / 'vt_testnodes-0.1.dist-info'
    info.mkdir()
    (info / 'METADATA').write_text('Metadata-Version: 2.1\nName: vt_testnodes\nVersion: 0.1\n')
    (info / 'entry_points.txt').write_text(
        '[vt_runtime.nodes]\necho_node = vt_testnodes:EchoNode\nfailing_node = vt_testnodes:FailingNode\nbroken_node = vt_testnodes.broken:Node\n'
        'constant = vt_testnodes:NOT_A_CLASS\n')
    sys.path.insert(0, str(site))
    importlib.invalidate_caches()
    try:
        yield 'vt_testnodes'
    finally:
        sys.path.remove(str(site))
        for name in [n for n in sys.modules if n.startswith('vt_testnodes')]:
            del sys.modules[name]
        importlib.invalidate_caches()
