"""The strict launch-file reader (boom_tools.launch_file) and the project's ROS 2 launch file.

``launch`` / ``launch_ros`` are not installable here, so the reader is held against the Jazzy
frontend's tags and attributes (the parse methods of launch_ros.actions.Node,
launch.actions.ExecuteProcess, launch.Action and DeclareLaunchArgument, listed below) and every
node of src/boom_bringup/launch/boom.launch.yaml against the ament index.
"""
import pathlib

import pytest
import yaml
from boom_tools import launch_file as lf
from boom_tools.launch_file import (
    LaunchFileError,
    ParamFile,
    ParamValue,
    missing_executables,
    parse_launch_arguments,
    read_launch_file,
)

ROOT = pathlib.Path(__file__).resolve().parents[1]
LAUNCH = ROOT / 'src' / 'boom_bringup' / 'launch' / 'boom.launch.yaml'
#: attributes the Jazzy YAML frontend reads for `node` (Node.parse + ExecuteProcess.parse + Action.parse)
FRONTEND_NODE = {'pkg', 'exec', 'name', 'namespace', 'exec_name', 'args', 'ros_args', 'param', 'remap',
                 'node-name', 'cwd', 'on_exit', 'launch-prefix', 'output', 'respawn', 'respawn_delay',
                 'respawn_max_retries', 'sigterm_timeout', 'sigkill_timeout', 'shell', 'emulate_tty', 'env',
                 'if', 'unless'}
#: attributes of `arg` (DeclareLaunchArgument.parse + Action.parse)
FRONTEND_ARG = {'name', 'default', 'description', 'choice', 'if', 'unless'}


def _write(tmp_path, entities, name='t.launch.yaml'):
    path = tmp_path / name
    path.write_text(yaml.safe_dump({'launch': entities}, sort_keys=False))
    return path


def _node(**attrs):
    return {'node': {'pkg': 'boom_teleop', 'exec': 'joy_teleop', **attrs}}


def test_the_reader_accepts_only_attributes_the_jazzy_frontend_defines():
    assert set(lf._NODE_ATTRS) <= FRONTEND_NODE
    assert set(lf._ARG_ATTRS) <= FRONTEND_ARG


def test_every_node_of_the_project_launch_file_is_in_the_ament_index():
    desc = read_launch_file(LAUNCH)
    pairs = desc.all_nodes()
    assert ('boom_tools', 'boom_view') in pairs            # conditional nodes are checked too
    assert missing_executables(pairs) == []
    for node in desc.evaluate({'view': 'true'}):
        for p in node.params:
            if isinstance(p, ParamFile):
                assert pathlib.Path(p.path).is_file(), p.path
                assert node.name in yaml.safe_load(pathlib.Path(p.path).read_text()), (node.name, p.path)


def test_missing_packages_and_executables_are_named():
    problems = missing_executables([('boom_teleop', 'no_such_exe'), ('no_such_pkg', 'x'), ('boom_teleop', 'joy_teleop')])
    assert len(problems) == 2
    assert 'no_such_exe' in problems[0] and "'no_such_pkg' is not in the ament index" in problems[1]


@pytest.mark.parametrize('entities, message', [
    ([{'group': []}], "tag 'group' is a launch frontend tag that boom launch does not implement"),
    ([{'nodes': {}}], "unknown tag 'nodes'"),
    ([_node(machine='x')], r"attribute\(s\) \['machine'\] not implemented"),
    ([_node(shell=True)], r"attribute\(s\) \['shell'\] not implemented"),
    ([_node(respawn=True)], r'respawn: expected a string \(quote it\), got bool'),
    ([_node(respawn_delay=1)], r'respawn_delay: expected a float or a string, got int'),
    ([_node(on_exit='restart')], 'only `shutdown` is supported'),
    ([_node(on_exit='shutdown', respawn='true')], 'respawn together with on_exit: shutdown'),
    ([{'node': {'pkg': 'boom_teleop'}}], 'attribute `exec` is required'),
    ([_node(param=[{'name': 'a'}])], 'a named param needs `value`'),
    ([_node(param=[{'name': 'a', 'param': [{'name': 'b', 'value': 1}]}])], 'nested params are not implemented'),
    ([_node(param=[{'value': 1}])], 'a param needs `from`'),
    ([_node(param=[{'name': 'a', 'value': {'x': 1}}])], 'expected a scalar or a list'),
    ([_node(remap=[{'from': 'a'}])], r"attribute\(s\) \['to'\] required"),
    ([_node(**{'if': 'a', 'unless': 'b'})], '`if` and `unless` cannot be used together'),
    ([{'arg': {'default': 'x'}}], 'attribute `name` is required'),
    ([{'arg': {'name': 'a'}}, {'arg': {'name': 'a'}}], r"launch argument\(s\) \['a'\] declared twice"),
])
def test_entities_the_reader_does_not_implement_are_refused_with_the_reason(tmp_path, entities, message):
    with pytest.raises(LaunchFileError, match=message):
        read_launch_file(_write(tmp_path, entities))


def test_a_file_without_the_launch_list_is_refused(tmp_path):
    for doc in ({'nodes': []}, [1, 2], {'launch': {}}):
        path = tmp_path / 'x.yaml'
        path.write_text(yaml.safe_dump(doc))
        with pytest.raises(LaunchFileError, match='single key `launch`'):
            read_launch_file(path)


@pytest.mark.parametrize('entities, values, message', [
    ([_node(name='$(command ls)')], {}, r'substitution \$\(command ...\) is not implemented'),
    ([_node(name='$(var nope)')], {}, r"no launch argument 'nope' declared before this point"),
    ([_node(name='$(var a)'), {'arg': {'name': 'a', 'default': 'x'}}], {}, 'declared before this point'),
    ([{'arg': {'name': 'a', 'default': 'x'}}], {'b': '1'}, r"unknown launch argument\(s\) \['b'\]"),
    ([{'arg': {'name': 'a'}}], {}, "launch argument 'a' is required"),
    ([{'arg': {'name': 'a', 'default': 'x', 'choice': [{'value': 'x'}, {'value': 'y'}]}}], {'a': 'z'},
     r"'z' is not one of \['x', 'y'\]"),
    ([_node(**{'if': 'maybe'})], {}, "'maybe' is not a boolean"),
    ([_node(name='bad-name')], {}, 'is not a valid node name'),
    ([_node(name='$(var a')], {}, 'unbalanced substitution'),
    ([_node(name='$(env BOOM_SURELY_UNSET_VARIABLE)')], {}, 'environment variable not set'),
    ([_node(respawn_delay='-1.0')], {}, 'respawn_delay: must be >= 0'),
    ([_node(name='a', exec_name='x'), _node(name='b', exec_name='x')], {}, r"several nodes are labelled \['x'\]"),
])
def test_evaluation_errors_name_the_cause(tmp_path, entities, values, message):
    desc = read_launch_file(_write(tmp_path, entities))
    with pytest.raises(LaunchFileError, match=message):
        desc.evaluate(values)


def test_substitutions_conditions_and_the_command_follow_launch_ros(tmp_path, monkeypatch):
    from ament_index_python.packages import get_package_share_directory
    monkeypatch.setenv('BOOM_TEST_ENV', 'from_env')
    path = _write(tmp_path, [
        {'arg': {'name': 'pkg', 'default': 'boom_teleop'}},
        {'arg': {'name': 'gui', 'default': 'false'}},
        {'node': {'pkg': '$(var pkg)', 'exec': 'joy_teleop', 'name': 'joy', 'namespace': 'ns',
                  'args': '--flag "two words"', 'ros_args': '--log-level debug',
                  'param': [{'from': '$(find-pkg-share $(var pkg))/config/boom_teleop.yaml'},
                            {'name': 'rate', 'value': '20'}, {'name': 'source', 'value': 'timeline'},
                            {'name': 'flag', 'value': 'true'}, {'name': 'where', 'value': '$(dirname)'},
                            {'name': 'env', 'value': '$(env BOOM_TEST_ENV)-$(env BOOM_SURELY_UNSET_VARIABLE dflt)'},
                            {'name': 'list', 'value': [1.0, 2.0]}],
                  'remap': [{'from': '/joy', 'to': '/joy2'}], 'env': [{'name': 'X', 'value': '1'}],
                  'respawn': '$(var gui)', 'sigterm_timeout': '3.5'}},
        {'node': {'if': '$(var gui)', 'pkg': 'boom_tools', 'exec': 'boom_view'}},
        {'node': {'unless': '$(var gui)', 'pkg': 'boom_bringup', 'exec': 'robot_description'}},
    ])
    nodes = read_launch_file(path).evaluate({})
    assert [n.executable for n in nodes] == ['joy_teleop', 'robot_description']
    joy = nodes[0]
    share = get_package_share_directory('boom_teleop')
    assert joy.params == (ParamFile(f'{share}/config/boom_teleop.yaml'), ParamValue('rate', 20),
                          ParamValue('source', 'timeline'), ParamValue('flag', True),
                          ParamValue('where', str(tmp_path.resolve())), ParamValue('env', 'from_env-dflt'),
                          ParamValue('list', [1.0, 2.0]))
    assert (joy.respawn, joy.sigterm_timeout, joy.env, joy.label) == (False, 3.5, (('X', '1'),), 'joy')
    assert joy.ros_command_tail() == [
        '--flag', 'two words', '--ros-args', '--log-level', 'debug',
        '--ros-args', '-r', '__node:=joy', '-r', '__ns:=/ns', '--params-file', f'{share}/config/boom_teleop.yaml',
        '-p', 'rate:=20', '-p', 'source:=timeline', '-p', 'flag:=true', '-p', f'where:={tmp_path.resolve()}',
        '-p', 'env:=from_env-dflt', '-p', 'list:=[1.0, 2.0]', '-r', '/joy:=/joy2']
    with_gui = read_launch_file(path).evaluate({'gui': 'true'})
    assert [n.executable for n in with_gui] == ['joy_teleop', 'boom_view'] and with_gui[0].respawn


def test_launch_arguments_on_the_command_line_use_the_ros2_launch_form():
    assert parse_launch_arguments(['scenario:=paper', 'view:=']) == {'scenario': 'paper', 'view': ''}
    for bad in ('scenario=paper', ':=x', 'a b:=c'):
        with pytest.raises(ValueError, match='expected NAME:=VALUE'):
            parse_launch_arguments([bad])
