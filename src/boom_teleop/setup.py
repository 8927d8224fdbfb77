"""ament_python package boom_teleop (installs its params file into share/boom_teleop/config)."""
import os

from setuptools import setup

PACKAGE = 'boom_teleop'
CONFIG = os.path.join('..', '..', 'config')

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=[PACKAGE],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', [os.path.join(CONFIG, f) for f in ('boom_teleop.yaml',)]),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'joy_teleop = boom_teleop.joy_node:main',
        'obstacle_publisher = boom_teleop.obstacle_node:main',
    ]},
)
