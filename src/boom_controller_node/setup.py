"""ament_python package boom_controller_node (installs its params file into share/boom_controller_node/config)."""
import os

from setuptools import setup

PACKAGE = 'boom_controller_node'
CONFIG = os.path.join('..', '..', 'config')

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=[PACKAGE],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', [os.path.join(CONFIG, f) for f in ('boom_controller.yaml',)]),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'controller_node = boom_controller_node.controller_node:main',
    ]},
)
