"""Every node package is a real ament_python package registered in the ament index."""
import ast
import configparser
import os
import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGES = sorted(p.name for p in (ROOT / 'src').iterdir() if (p / 'package.xml').exists())
EXPECTED = {'boom_core', 'boom_ros', 'boom_planner_node', 'boom_controller_node', 'proximity_sensor_sim',
            'hydraulic_drive_sim', 'boom_teleop', 'boom_tools'}


def test_the_layout_has_every_package_of_the_design():
    assert EXPECTED <= set(PACKAGES)


@pytest.mark.parametrize('pkg', PACKAGES)
def test_package_has_ament_python_skeleton(pkg):
    d = ROOT / 'src' / pkg
    xml = (d / 'package.xml').read_text()
    assert f'<name>{pkg}</name>' in xml and '<build_type>ament_python</build_type>' in xml
    assert (d / 'resource' / pkg).exists()
    cfg = configparser.ConfigParser()
    cfg.read(d / 'setup.cfg')
    assert cfg['install']['install_scripts'] == f'$base/lib/{pkg}'
    assert cfg['develop']['script_dir'] == f'$base/lib/{pkg}'
    assert (d / pkg / '__init__.py').exists()


@pytest.mark.parametrize('pkg', PACKAGES)
def test_installed_package_is_found_in_the_ament_index(pkg):
    from ament_index_python.packages import get_package_prefix, get_package_share_directory
    assert os.environ.get('AMENT_PREFIX_PATH')
    prefix = pathlib.Path(get_package_prefix(pkg))
    assert (pathlib.Path(get_package_share_directory(pkg)) / 'package.xml').exists()
    setup_py = (ROOT / 'src' / pkg / 'setup.py').read_text()
    for exe in re.findall(r"'([A-Za-z0-9_]+)\s*=\s*[A-Za-z0-9_.]+:[A-Za-z0-9_]+'", setup_py):
        assert (prefix / 'lib' / pkg / exe).exists(), f'{pkg}/{exe} is not under lib/{pkg} (ros2 run)'


def test_installed_boom_core_ships_the_robot_description():
    from ament_index_python.packages import get_package_share_directory
    share = pathlib.Path(get_package_share_directory('boom_core'))
    assert (share / 'config' / 'boom.yaml').exists()


def _imports(path):
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name.split('.')[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module.split('.')[0]


def test_boom_core_imports_no_ros():
    offenders = []
    for path in (ROOT / 'src' / 'boom_core' / 'boom_core').rglob('*.py'):
        for mod in _imports(path):
            if mod.startswith('rclpy') or mod.endswith('_msgs') or mod in {'rosidl_runtime_py', 'std_srvs'}:
                offenders.append(f'{path.name}: {mod}')
    assert not offenders, offenders



#: boom_core's subpackages, lowest first: a module may import only from its own or a lower layer
CORE_LAYERS = ('config', 'geometry', 'robot', 'world', 'planning', 'control', 'plant', 'simulation')


def _core_imports(path: pathlib.Path):
    """Dotted boom_core modules imported by ``path`` (absolute and relative imports)."""
    tree = ast.parse(path.read_text(encoding='utf-8'))
    package = path.relative_to(ROOT / 'src' / 'boom_core').with_suffix('').parts[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names if a.name.startswith('boom_core'))
        elif isinstance(node, ast.ImportFrom) and node.level:
            base = package[:len(package) - node.level + 1]
            yield '.'.join((*base, *([node.module] if node.module else [])))
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith('boom_core'):
            yield node.module


def test_no_boom_core_import_runs_upward():
    """robot never imports planning, planning never imports control, ... (CORE_LAYERS order)."""
    core = ROOT / 'src' / 'boom_core' / 'boom_core'
    found = sorted(p.name for p in core.iterdir() if p.is_dir() and (p / '__init__.py').exists())
    assert found == sorted(CORE_LAYERS), f'boom_core subpackages {found} != CORE_LAYERS {sorted(CORE_LAYERS)}'
    rank = {name: i for i, name in enumerate(CORE_LAYERS)}
    offenders = []
    for path in core.rglob('*.py'):
        parts = path.relative_to(core).parts
        own = rank.get(parts[0], -1) if len(parts) > 1 else -1
        for mod in _core_imports(path):
            target = mod.split('.')[1] if mod.count('.') else None
            if target in rank and rank[target] > own:
                offenders.append(f'{path.relative_to(core)} imports {mod}')
    assert not offenders, offenders
