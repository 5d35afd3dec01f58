"""ament_python package vt_dataset; also installs with plain pip (editable) on a machine without ROS."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'vt_dataset'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Visible Touch maintainers',
    maintainer_email='maintainers@visible-touch.dev',
    description='Dataset tools: demonstration recording, post-hoc overlay export to LeRobot v2.1 / npz, '
                'demonstration acceptance, task statistics and sensor characterization.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'vt-dataset = vt_dataset.cli.main:main',
            'episode_recorder = vt_dataset.episode_recorder_node:main',
        ],
        'vt_runtime.nodes': ['episode_recorder = vt_dataset.episode_recorder_node:EpisodeRecorderNode'],
    },
)
