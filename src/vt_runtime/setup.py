"""ament_python package vt_runtime; also installs with plain pip (editable) on a machine without ROS."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'vt_runtime'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['py.typed']},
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
    description='The Visible Touch node seam: NodeContext, its rclpy adapter, a deterministic in-process executor, graph files and MCAP record/replay.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'vt-graph = vt_runtime.cli.graph_cli:main',
            'topic_monitor = vt_runtime.topic_monitor:main',
        ],
        'vt_runtime.nodes': [
            'topic_monitor = vt_runtime.topic_monitor:TopicMonitorNode',
        ],
    },
)
