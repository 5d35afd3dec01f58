"""ament_python package vt_msgs_py; also installs with plain pip (editable) on a machine without ROS."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'vt_msgs_py'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['py.typed', 'msg/*.msg', 'srv/*.srv']},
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
    description='Visible Touch messages without ROS: TaxelArray definition, Jazzy types (rosbags typestore), numpy converters and MCAP I/O in rosbag2 layout.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [],
        'vt_runtime.nodes': [],
    },
)
