"""ament_python package proximity_sensor_sim."""
from setuptools import setup

PACKAGE = 'proximity_sensor_sim'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=[PACKAGE],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'proximity_node = proximity_sensor_sim.proximity_node:main',
    ]},
)
