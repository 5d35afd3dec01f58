"""ament_python package vt_overlay; also installs with plain pip (editable) on a machine without ROS."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'vt_overlay'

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
    description='Projects per-taxel contact readings into camera images as arrows (every Visible Touch variant) with Pinocchio forward kinematics.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'vt-overlay = vt_overlay.cli:main',
            'overlay_node = vt_overlay.overlay_node:main',
        ],
        'vt_runtime.nodes': [
            'overlay_node = vt_overlay.overlay_node:OverlayNode',
        ],
    },
)
