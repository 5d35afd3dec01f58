"""ament_python package vt_pad_mold; also installs with plain pip (editable) on a machine without ROS.

The CAD kernel is the optional extra ``cad`` (``pip install 'vt_pad_mold[cad]'``): the package
imports, loads and checks pad files without it and only needs it to build geometry.
"""

from glob import glob

from setuptools import find_packages, setup

package_name = 'vt_pad_mold'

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
    extras_require={'cad': ['manifold3d>=3.0', 'trimesh>=4.0']},
    zip_safe=True,
    maintainer='Visible Touch maintainers',
    maintainer_email='maintainers@visible-touch.dev',
    description='Parametric CAD-to-mold pipeline for the magnetic tactile pad: casting molds, PCB spacer, '
                'preview and casting sheet from the rig file\'s sensor layout.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': ['vt-mold = vt_pad_mold.cli:main'],
    },
)
