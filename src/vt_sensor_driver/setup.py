"""ament_python package vt_sensor_driver; also installs with plain pip (editable) on a machine without ROS."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'vt_sensor_driver'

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
    description='Driver for ESP32 magnetic tactile pads over serial (vt1, csv, anyskin) publishing per-taxel TaxelArray readings.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'vt-sensor = vt_sensor_driver.cli:main',
            'driver_node = vt_sensor_driver.driver_node:main',
        ],
        'vt_runtime.nodes': [
            'driver_node = vt_sensor_driver.driver_node:DriverNode',
        ],
    },
)
