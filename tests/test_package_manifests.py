"""The colcon packages are real ROS 2 Jazzy packages: what they import is what their package.xml declares.

For each package this reads every ``import`` of its module directory, ``launch/`` and ``test/``,
and checks that each third-party module is either an ``exec_depend`` (``test_depend`` for the
tests) under its rosdep key or, where rosdep has no key, named in a package.xml comment as a
pip dependency; and that the ament_python layout is complete (format 3, resource marker,
``setup.cfg`` sending scripts to ``lib/<pkg>``, ``py.typed``, a console script for every node
registered under ``vt_runtime.nodes``). ``vt_msgs`` is checked against its CMakeLists.txt.

The check covers the packages whose manifests this workspace's foundation owns; the others are
checked by the same helpers in their own time (see :data:`PACKAGES`).
"""

from __future__ import annotations

import ast
import configparser
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / 'src'
PACKAGES = ('vt_msgs_py', 'vt_runtime', 'vt_sensor_driver')

#: top-level module -> rosdep key (ROS packages are their own key)
ROSDEP = {
    'numpy': 'python3-numpy', 'cv2': 'python3-opencv', 'yaml': 'python3-yaml', 'serial': 'python3-serial',
    'tqdm': 'python3-tqdm', 'msgpack': 'python3-msgpack', 'websockets': 'python3-websockets',
    'PIL': 'python3-pil', 'imageio': 'python3-imageio', 'pinocchio': 'pinocchio', 'pytest': 'python3-pytest',
    'hypothesis': 'python3-hypothesis', 'rclpy': 'rclpy', 'rcl_interfaces': 'rcl_interfaces', 'launch': 'launch',
    'launch_ros': 'launch_ros',
}
#: top-level module -> PyPI distribution, for what rosdep has no key for
PIP = {'rosbags': 'rosbags', 'mcap': 'mcap', 'mcap_ros2': 'mcap-ros2-support', 'zstandard': 'zstandard', 'lz4': 'lz4',
       'isal': 'isal'}


def imported_modules(folder: Path) -> set[str]:
    """Top-level names of absolute imports in the .py files under ``folder`` (not the rclpy test double)."""
    names: set[str] = set()
    for path in folder.rglob('*.py'):
        if 'rclpy_double' in path.parts or 'launch_double' in path.parts:
            continue
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names.update(alias.name.split('.')[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                names.add(node.module.split('.')[0])
    return {n for n in names if n not in sys.stdlib_module_names and n != '__future__'}


def manifest(package: str) -> tuple[ET.Element, str]:
    path = SRC / package / 'package.xml'
    return ET.parse(path).getroot(), path.read_text()


def depends(root: ET.Element, *tags: str) -> set[str]:
    return {e.text.strip() for tag in tags for e in root.iter(tag) if e.text}


def pip_comments(text: str) -> str:
    return ' '.join(re.findall(r'<!--(.*?)-->', text, re.DOTALL))


def missing_declarations(package: str, folder: Path, tags: tuple[str, ...]) -> list[str]:
    root, text = manifest(package)
    declared = depends(root, *tags, 'depend')
    comments = pip_comments(text)
    missing = []
    for module in sorted(imported_modules(folder)):
        if module == package or module.startswith('_'):
            continue
        if module.startswith('vt_') or module.endswith(('_msgs', '_srvs', '_interfaces')) or module in ROSDEP:
            key = ROSDEP.get(module, module)
            if key not in declared:
                missing.append(f'{module}: <{tags[0]}>{key}</{tags[0]}>')
        elif module in PIP:
            if not re.search(rf'\b{re.escape(PIP[module])}\b', comments):
                missing.append(f'{module}: a comment naming the pip dependency {PIP[module]}')
        else:
            missing.append(f'{module}: not known to this test (add it to ROSDEP or PIP)')
    return missing


@pytest.mark.parametrize('package', PACKAGES)
def test_every_runtime_import_is_declared(package: str) -> None:
    folders = [SRC / package / package] + ([SRC / package / 'launch'] if (SRC / package / 'launch').is_dir() else [])
    missing = [m for folder in folders for m in missing_declarations(package, folder, ('exec_depend',))]
    assert not missing, f'{package}/package.xml lacks: {missing}'


@pytest.mark.parametrize('package', PACKAGES)
def test_every_test_import_is_declared(package: str) -> None:
    missing = missing_declarations(package, SRC / package / 'test', ('test_depend', 'exec_depend'))
    assert not missing, f'{package}/package.xml lacks: {missing}'


@pytest.mark.parametrize('package', PACKAGES)
def test_ament_python_layout(package: str) -> None:
    root, _ = manifest(package)
    folder = SRC / package
    assert root.get('format') == '3' and root.findtext('name') == package
    assert root.findtext('export/build_type') == 'ament_python'
    assert (folder / 'resource' / package).is_file() and (folder / package / 'py.typed').is_file()
    cfg = configparser.ConfigParser()
    cfg.read(folder / 'setup.cfg')
    assert cfg['develop']['script_dir'] == f'$base/lib/{package}'
    assert cfg['install']['install_scripts'] == f'$base/lib/{package}'
    assert (folder / 'README.md').is_file()
    setup = (folder / 'setup.py').read_text()
    scripts = dict(re.findall(r"'([\w-]+) = ([\w.]+):main'", setup))
    nodes = dict(re.findall(r"'(\w+) = ([\w.]+):[A-Z]\w*'", setup))
    for node, module in nodes.items():
        assert scripts.get(node) == module, f'{package}: node {node} has no console script {node} = {module}:main'
    readme = (folder / 'README.md').read_text()
    for script in scripts:  # under colcon every node and tool is `ros2 run <pkg> <script>`
        assert f'ros2 run {package} {script}' in readme, f'{package}/README.md lacks `ros2 run {package} {script}`'


def test_interface_package_generates_what_it_ships() -> None:
    root, _ = manifest('vt_msgs')
    assert root.get('format') == '3' and root.findtext('export/build_type') == 'ament_cmake'
    assert 'rosidl_interface_packages' in {e.text for e in root.iter('member_of_group')}
    cmake = (SRC / 'vt_msgs' / 'CMakeLists.txt').read_text()
    shipped = sorted(str(p.relative_to(SRC / 'vt_msgs')) for p in (SRC / 'vt_msgs').glob('*/*.*') if p.suffix in
                     ('.msg', '.srv'))
    assert shipped and all(f'"{name}"' in cmake for name in shipped), shipped
    dependencies = re.search(r'DEPENDENCIES ([\w ]+)', cmake)
    assert dependencies is not None
    for dependency in dependencies.group(1).split():
        assert dependency in depends(root, 'depend', 'build_depend') and f'find_package({dependency} REQUIRED)' in cmake
    # vt_msgs_py carries the same definitions, byte for byte (what a bag written without ROS embeds)
    for name in shipped:
        assert (SRC / 'vt_msgs_py' / 'vt_msgs_py' / name).read_bytes() == (SRC / 'vt_msgs' / name).read_bytes()
