"""``.venv/bin/boom`` runs without extra environment; a missing ROS environment is one sentence, never a traceback."""
import os
import pathlib
import subprocess
import sys

from boom_tools.cli import main, ros_environment_problem

BOOM = pathlib.Path(sys.prefix) / 'bin' / 'boom'


def _bare_env() -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ('AMENT_PREFIX_PATH', 'PYTHONPATH')}
    env['PATH'] = '/usr/bin:/bin'
    return env


def test_the_venv_boom_finds_its_own_prefix_without_ament_prefix_path():
    out = subprocess.run([str(BOOM), 'urdf'], env=_bare_env(), capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith('<?xml') and '<robot name=' in out.stdout
    run = subprocess.run([str(BOOM), 'launch', '--only', 'nope', '--no-record'], env=_bare_env(),
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 2 and "unknown node name(s) ['nope']" in run.stderr   # it got to the launch file
    assert 'Traceback' not in run.stderr


def test_without_an_ament_index_boom_says_what_to_set_in_one_sentence(monkeypatch, capsys):
    environ = {}
    problem = ros_environment_problem(environ, prefix='/nonexistent/prefix')
    assert problem.startswith('boom: AMENT_PREFIX_PATH is not set') and 'source install/setup.bash' in problem
    assert '\n' not in problem and 'AMENT_PREFIX_PATH' not in environ
    monkeypatch.delenv('AMENT_PREFIX_PATH')
    monkeypatch.setattr(sys, 'prefix', '/nonexistent/prefix')
    assert main(['launch', '--scenario', 'paper']) == 2
    err = capsys.readouterr().err
    assert err == problem + '\n'


def test_with_the_environment_set_nothing_is_changed():
    environ = {'AMENT_PREFIX_PATH': '/opt/ros/jazzy'}
    assert ros_environment_problem(environ, prefix='/nonexistent') == ''
    assert environ == {'AMENT_PREFIX_PATH': '/opt/ros/jazzy'}
