"""ament_python build for steertune_ros."""
from glob import glob

from setuptools import find_packages, setup

package_name = 'steertune_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*', 'bench']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.dbc')),
        ('share/' + package_name + '/config/vehicles', glob('config/vehicles/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='steertune_ros maintainers',
    maintainer_email='steertune@example.com',
    description='Standstill auto-tuning of error-based ADRC for articulated steering.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'can_bridge = steertune_ros.nodes.can_bridge:main',
            'ramp_experiment = steertune_ros.nodes.ramp_experiment:main',
            'step_experiment = steertune_ros.nodes.step_experiment:main',
            'tuner = steertune_ros.nodes.tuner:main',
            'controller = steertune_ros.nodes.controller:main',
            'recorder = steertune_ros.nodes.recorder:main',
            'sim_vehicle = steertune_ros.nodes.sim_vehicle:main',
            'sim_bus = steertune_ros.canbus.sim_bus:main',
            'autotune = steertune_ros.autotune:main',
            'replay = steertune_ros.replay.replay:main',
            'inspect = steertune_ros.replay.inspect_bag:main',
        ],
    },
)
