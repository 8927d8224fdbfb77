"""ament_python package boom_bringup (installs the launch file and the description node's params)."""
import glob
import os

from setuptools import setup

PACKAGE = 'boom_bringup'
CONFIG = os.path.join('..', '..', 'config')

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=[PACKAGE],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/launch', glob.glob('launch/*.launch.yaml')),
        ('share/' + PACKAGE + '/config', [os.path.join(CONFIG, 'robot_description.yaml')]),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'robot_description = boom_bringup.description_node:main',
    ]},
)
