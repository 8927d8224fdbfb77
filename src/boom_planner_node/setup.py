"""ament_python package boom_planner_node (installs its params file into share/boom_planner_node/config)."""
import os

from setuptools import setup

PACKAGE = 'boom_planner_node'
CONFIG = os.path.join('..', '..', 'config')

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=[PACKAGE],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', [os.path.join(CONFIG, f) for f in ('boom_planner.yaml',)]),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'planner_node = boom_planner_node.planner_node:main',
    ]},
)
