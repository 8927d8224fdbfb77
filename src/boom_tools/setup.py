"""ament_python package boom_tools."""
from setuptools import setup

PACKAGE = 'boom_tools'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=[PACKAGE, PACKAGE + '.faults'],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'boom = boom_tools.cli:main',
        'boom_view = boom_tools.view:main',
    ]},
)
