"""Every package.xml declares what its package imports; colcon builds a copy of the tree into the layout
that ``ros2 run`` and ``ros2 launch`` use.

Imports are read from the package's modules (AST, absolute imports, first dotted part); the standard
library and the package itself are skipped. A ROS package is declared by its name, a Python library
by its rosdep key (:data:`ROSDEP_KEYS`); the libraries that have no rosdep key (:data:`PIP_ONLY`) must
not be declared (``rosdep install`` would fail on an unknown key) and must be named in docs/ros.md,
which says how a ROS user installs them.
"""
import ast
import os
import pathlib
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGES = sorted(p.name for p in (ROOT / 'src').iterdir() if (p / 'package.xml').exists())
#: import name -> rosdep key
ROSDEP_KEYS = {'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
               'matplotlib': 'python3-matplotlib', 'pinocchio': 'pinocchio',
               'hypothesis': 'python3-hypothesis'}
#: import name -> PyPI distribution, for the libraries without a rosdep key
PIP_ONLY = {'fcl': 'python-fcl', 'mcap': 'mcap', 'foxglove': 'foxglove-sdk'}
DEPEND_TAGS = ('depend', 'exec_depend', 'build_export_depend')


def _imports(pkg: str) -> set[str]:
    mods = set()
    for path in (ROOT / 'src' / pkg / pkg).rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
            if isinstance(node, ast.Import):
                mods |= {a.name.split('.')[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                mods.add(node.module.split('.')[0])
    return {m for m in mods if m not in sys.stdlib_module_names and m != pkg}


def _declared(pkg: str) -> set[str]:
    root = ET.parse(ROOT / 'src' / pkg / 'package.xml').getroot()
    return {e.text.strip() for tag in DEPEND_TAGS for e in root.iter(tag)}


@pytest.mark.parametrize('pkg', PACKAGES)
def test_package_xml_declares_every_import(pkg):
    declared = _declared(pkg)
    missing = sorted(m for m in _imports(pkg) if m not in PIP_ONLY and ROSDEP_KEYS.get(m, m) not in declared)
    assert not missing, f'{pkg}/package.xml lacks {[ROSDEP_KEYS.get(m, m) for m in missing]}'
    assert not declared & set(PIP_ONLY.values()) | declared & set(PIP_ONLY), 'no rosdep key exists for these'


def test_workspace_dependencies_are_declared_so_colcon_orders_the_packages():
    for pkg in PACKAGES:
        for dep in _imports(pkg) & set(PACKAGES):
            assert dep in _declared(pkg), f'{pkg} imports {dep}: no {dep} -> {pkg} edge in colcon graph'


def test_libraries_without_a_rosdep_key_are_documented_with_their_install_command():
    text = (ROOT / 'docs' / 'ros.md').read_text(encoding='utf-8')
    for module, dist in PIP_ONLY.items():
        assert dist in text, f'docs/ros.md does not say how to install {dist} (import {module})'
    used = set().union(*(_imports(p) for p in PACKAGES))
    assert set(PIP_ONLY) <= used, 'PIP_ONLY lists a library no package imports'


@pytest.mark.skipif(shutil.which('colcon', path=os.pathsep.join([str(pathlib.Path(sys.executable).parent),
                                                                   os.environ.get('PATH', '')])) is None,
                    reason='colcon is not installed (pip install colcon-core colcon-ros)')
@pytest.mark.graph
def test_colcon_builds_a_copy_of_the_tree_where_ros2_run_and_ros2_launch_look(tmp_path):
    ws = tmp_path / 'ws'
    for part in ('src', 'config'):
        shutil.copytree(ROOT / part, ws / part, ignore=shutil.ignore_patterns('__pycache__', '*.egg-info', 'build'))
    colcon = shutil.which('colcon', path=f'{pathlib.Path(sys.executable).parent}{os.pathsep}{os.environ["PATH"]}')
    env = {**os.environ, 'PYTHONPATH': ''}
    graph = subprocess.run([colcon, 'graph'], cwd=ws, env=env, capture_output=True, text=True, timeout=120)
    assert graph.returncode == 0, graph.stderr
    order = [line.split()[0] for line in graph.stdout.splitlines() if line.strip()]
    assert set(order) == set(PACKAGES)
    assert order.index('boom_core') < order.index('boom_ros') < order.index('boom_tools') < order.index('boom_bringup')
    build = subprocess.run([colcon, 'build', '--merge-install', '--event-handlers', 'console_direct-'],
                           cwd=ws, env=env, capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    install = ws / 'install'
    for pkg in PACKAGES:
        assert (install / 'share' / 'ament_index' / 'resource_index' / 'packages' / pkg).is_file(), pkg
        assert (install / 'share' / pkg / 'package.xml').is_file(), pkg
    from boom_tools.launch_file import ParamFile, read_launch_file
    launch = install / 'share' / 'boom_bringup' / 'launch' / 'boom.launch.yaml'
    assert launch.is_file()
    # the installed launch file resolved against the installed ament index: executables and params files
    env_prefix = os.environ.get('AMENT_PREFIX_PATH')
    os.environ['AMENT_PREFIX_PATH'] = str(install)
    try:
        desc = read_launch_file(launch)
        for pkg, exe in desc.all_nodes():
            path = install / 'lib' / pkg / exe
            assert path.is_file() and os.access(path, os.X_OK), f'ros2 run {pkg} {exe}: no {path}'
        for node in desc.evaluate({'view': 'true'}):
            for p in node.params:
                if isinstance(p, ParamFile):
                    assert pathlib.Path(p.path).is_file() and str(install) in p.path, p.path
        scenario = install / 'share' / 'boom_core' / 'config' / 'scenarios' / 'paper.yaml'
        assert scenario.is_file()
    finally:
        os.environ['AMENT_PREFIX_PATH'] = env_prefix or ''
