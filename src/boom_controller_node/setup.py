"""ament_python package boom_controller_node."""
from setuptools import setup

PACKAGE = 'boom_controller_node'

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
        'controller_node = boom_controller_node.controller_node:main',
    ]},
)
