"""ament_python package proximity_sensor_sim (installs its params file into share/proximity_sensor_sim/config)."""
import os

from setuptools import setup

PACKAGE = 'proximity_sensor_sim'
CONFIG = os.path.join('..', '..', 'config')

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=[PACKAGE],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', [os.path.join(CONFIG, f) for f in ('proximity_sensor_sim.yaml',)]),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'proximity_node = proximity_sensor_sim.proximity_node:main',
    ]},
)
