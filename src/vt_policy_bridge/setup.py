"""ament_python package vt_policy_bridge; also installs with plain pip (editable) on a machine without ROS."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'vt_policy_bridge'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['py.typed', 'config/*.yaml', 'config/schemas/*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/launch', glob('launch/*.py')),
        ('share/' + package_name + '/config', glob('config/*')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Visible Touch maintainers',
    maintainer_email='maintainers@visible-touch.dev',
    description='Bridges overlaid images and robot state to a pi0.5 policy server (openpi websocket protocol) and executes its action chunks safely on an xArm7.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'vt-policy = vt_policy_bridge.cli:main',
            'bridge_node = vt_policy_bridge.bridge_node:main',
            'eval_session = vt_policy_bridge.evaluation.session_node:main',
        ],
        'vt_runtime.nodes': [
            'bridge_node = vt_policy_bridge.bridge_node:BridgeNode',
            'eval_session = vt_policy_bridge.evaluation.session_node:EvalSessionNode',
        ],
    },
)
