"""ament_python package vt_sim; also installs with plain pip (editable) on a machine without ROS."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'vt_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['py.typed', 'data/*.yaml']},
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
    description='The simulated Visible Touch rig in MuJoCo: xArm7, gripper, tactile pads, cameras and an object, the embedded default of the demo.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'vt-sim = vt_sim.cli:main',
            'sim_node = vt_sim.sim_node:main',
        ],
        'vt_runtime.nodes': [
            'sim_node = vt_sim.sim_node:SimNode',
            'scripted_policy = vt_sim.scripted_policy_node:ScriptedPolicyNode',
            'demo_episode = vt_sim.demo_episode:DemoEpisodeNode',
        ],
        'vt_policy_bridge.backends': [
            'sim = vt_sim.bridge_backend:SimBackend',
        ],
    },
)
