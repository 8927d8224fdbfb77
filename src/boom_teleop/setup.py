"""ament_python package boom_teleop."""
from setuptools import setup

PACKAGE = 'boom_teleop'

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
        'joy_teleop = boom_teleop.joy_node:main',
        'obstacle_publisher = boom_teleop.obstacle_node:main',
    ]},
)
