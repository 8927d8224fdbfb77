"""ament_python package hydraulic_drive_sim."""
from setuptools import setup

PACKAGE = 'hydraulic_drive_sim'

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
        'drive_node = hydraulic_drive_sim.drive_node:main',
    ]},
)
