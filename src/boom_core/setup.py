"""ament_python package boom_core (installs the robot and scenario config into share/)."""
import glob
import os

from setuptools import setup

PACKAGE = 'boom_core'
SUBPACKAGES = ('config', 'geometry', 'robot', 'world', 'planning', 'control', 'control.terms', 'plant', 'simulation')
HERE = os.path.dirname(os.path.abspath(__file__))
CONFIG = os.path.relpath(os.path.join(HERE, '..', '..', 'config'), HERE)


def _config_files(sub):
    return [f for f in glob.glob(os.path.join(CONFIG, sub, '*')) if os.path.isfile(f)]


setup(
    name=PACKAGE,
    version='0.1.0',
    packages=[PACKAGE] + [f'{PACKAGE}.{sub}' for sub in SUBPACKAGES],
    package_data={PACKAGE + '.config': ['schemas/*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', _config_files('')),
        ('share/' + PACKAGE + '/config/scenarios', _config_files('scenarios')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    description='Pure-Python core of the boom motion-control stack (no ROS imports).',
    license='Apache-2.0',
)
