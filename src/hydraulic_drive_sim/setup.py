"""ament_python package hydraulic_drive_sim (installs its params file into share/hydraulic_drive_sim/config)."""
import os

from setuptools import setup

PACKAGE = 'hydraulic_drive_sim'
CONFIG = os.path.join('..', '..', 'config')

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=[PACKAGE],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', [os.path.join(CONFIG, f) for f in ('hydraulic_drive_sim.yaml',)]),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'drive_node = hydraulic_drive_sim.drive_node:main',
    ]},
)
