"""One parameter schema per node: the loader, the typed views built from it, the shipped params files,
and no second copy of a default anywhere in the code.

Oracles: the schema files themselves (read with yaml, not through the loader, where the loader is
under test), the AST of every source module.
"""
import ast
import math
import pathlib

import pytest
import yaml
from boom_core.config.schema import (
    Comparison,
    ParamError,
    SchemaError,
    load_schema,
    node_values,
    parse_schema,
    schema_nodes,
)

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCHEMA_DIR = ROOT / 'src' / 'boom_core' / 'boom_core' / 'config' / 'schemas'
NODES = ('boom_controller', 'boom_planner', 'proximity_sensor_sim', 'hydraulic_drive_sim', 'obstacle_publisher',
         'joy_teleop', 'robot_description')


def test_every_node_has_one_schema_and_it_loads():
    assert set(schema_nodes()) == set(NODES)
    for node in NODES:
        raw = yaml.safe_load((SCHEMA_DIR / f'{node}.yaml').read_text())
        schema = load_schema(node)
        assert schema.names == tuple(raw[node])
        for name, entry in raw[node].items():
            assert schema.default(name) == entry['default_value'], (node, name)
            assert schema.params[name].description == entry['description']
        assert schema.resolve({}) == schema.defaults()


def _param(**entry):
    return {'n': {'x': {'type': 'double', 'default_value': 1.0, 'description': 'x', **entry}}}


@pytest.mark.parametrize('doc, words', [
    (_param(type='float'), ['type', 'float']),
    (_param(validation={'bounds<>': [2.0, 3.0]}), ['default_value', 'minimum']),
    (_param(validation={'between<>': [0.0, 3.0]}), ['between<>']),
    (_param(validation={'fixed_size<>': [2]}), ['fixed_size<>', 'double']),
    (_param(default_value='one'), ['default_value', 'number']),
    (_param(units='m'), ['unknown keys', 'units']),
    ({**_param(), 'cross_checks': [{'rule': 'x < y'}]}, ['y', 'not a numeric parameter']),
    ({**_param(), 'cross_checks': [{'rule': 'x < 0.5'}]}, ['defaults break the rule']),
    ({**_param(), 'cross_checks': [{'rule': 'x << 2'}]}, ['TERM OP TERM']),
])
def test_a_malformed_schema_is_refused_naming_the_problem(doc, words):
    with pytest.raises(SchemaError) as err:
        parse_schema(doc, 'test.yaml')
    for w in words:
        assert w in str(err.value)


def test_cross_check_comparisons_follow_their_operator_and_factor():
    values = {'a': 0.4, 'b': 0.2}
    for text, expected in (('a < b', False), ('a >= 2.0 * b', True), ('a > 2 * b', False), ('a != b', True),
                           ('b <= 0.2', True), ('0.3 < a', True), ('a == 0.4', True)):
        assert Comparison.parse(text).holds(values) is expected, text


def test_resolve_checks_types_sizes_bounds_and_cross_checks():
    schema = load_schema('boom_controller')
    with pytest.raises(ParamError, match=r'kp: expected 6 values'):
        schema.resolve({'kp': [1.0] * 5})
    with pytest.raises(ParamError, match=r'kd\[3\]: must be finite'):
        schema.resolve({'kd': [1.0, 1.0, 1.0, math.nan, 1.0, 1.0]})
    with pytest.raises(ParamError, match='use_link_radius: expected a bool'):
        schema.resolve({'use_link_radius': 1})
    with pytest.raises(ParamError, match='max_iterations: expected an integer'):
        schema.resolve({'max_iterations': 3.0})
    with pytest.raises(ParamError, match='stop_distance = 0.5 must be < slow_distance = 0.4'):
        schema.resolve({'stop_distance': 0.5})
    assert schema.resolve({'slow_distance': 0.0, 'stop_distance': 0.5})['stop_distance'] == 0.5   # unless
    with pytest.raises(ParamError, match='unknown parameter'):
        schema.resolve({'gain': 1.0})
    assert schema.resolve({'rate': 200})['rate'] == 200.0


def test_a_change_is_checked_against_the_current_values_without_modifying_them():
    schema = load_schema('boom_planner')
    current = schema.defaults()
    changed, reason = schema.check_change(current, {'safety_margin': 2.0})
    assert changed == {} and 'd0' in reason
    changed, reason = schema.check_change({**current, 'd0': 3.0}, {'safety_margin': 2.0})
    assert changed == {'safety_margin': 2.0} and reason is None
    assert current == schema.defaults()


# ------------------------------------------------------------------ the typed views

def test_the_typed_views_take_their_defaults_from_the_schemas(model):
    from boom_core.control.params import ControllerParams
    from boom_core.planning.band import BandParams
    from boom_core.planning.planner import TCP_LIMIT_NAMES, PlannerParams
    from boom_core.simulation.lockstep import SimConfig
    ctl = load_schema('boom_controller')
    assert ControllerParams.defaults().to_dict() == ctl.defaults(ControllerParams.names())
    pln = load_schema('boom_planner')
    planner = PlannerParams.from_dict({}, model)
    for name in PlannerParams.names():
        want = model.tcp_limits[name] if name in TCP_LIMIT_NAMES else pln.default(name)
        assert getattr(planner, name) == want, name
    band = BandParams.from_dict({})
    assert {n: getattr(band, n) for n in BandParams.names()} == pln.defaults(BandParams.names())
    sim = SimConfig.from_nodes()
    assert (sim.controller_rate, sim.planner_rate, sim.proximity_rate, sim.joint_state_rate, sim.obstacle_rate,
            sim.sensing_range, sim.joint_line_nodes) == (
        ctl.default('rate'), pln.default('rate'), load_schema('proximity_sensor_sim').default('rate'),
        load_schema('hydraulic_drive_sim').default('rate'), load_schema('obstacle_publisher').default('rate'),
        load_schema('proximity_sensor_sim').default('sensing_range'), pln.default('joint_line_nodes'))


def test_the_lockstep_runs_the_values_the_nodes_run_with_their_params_files(model):
    from boom_core.control.params import ControllerParams
    from boom_core.simulation.lockstep import PARAMS_FILES, default_sim_setup
    setup = default_sim_setup(model)
    ctl = node_values('boom_controller', PARAMS_FILES['boom_controller'])
    got = setup['controller_params'].to_dict()
    assert got == {k: ctl[k] for k in ControllerParams.names()}
    pln = node_values('boom_planner', PARAMS_FILES['boom_planner'])
    assert setup['planner_params'].safety_margin == pln['safety_margin']
    assert setup['planner_params'].spline_kind == pln['spline_kind']
    obs = node_values('obstacle_publisher', PARAMS_FILES['obstacle_publisher'])
    assert setup['config'].obstacle_rate == obs['rate']


def test_invalid_view_values_are_refused_with_the_views_error(model):
    from boom_core.control.params import ControllerConfigError, ControllerParams
    from boom_core.planning.band import BandError, BandParams
    from boom_core.planning.planner import PlannerError, PlannerParams
    with pytest.raises(ControllerConfigError, match='repulsion_min_distance'):
        ControllerParams.from_dict({'repulsion_min_distance': 5.0})
    with pytest.raises(ControllerConfigError, match='rate'):     # a node parameter, not the control law's
        ControllerParams.from_dict({'rate': 100.0})
    with pytest.raises(PlannerError, match='vel'):
        PlannerParams.from_dict({}, None)                        # 0 = the robot's limit needs a robot
    with pytest.raises(BandError, match='BandParams.alpha'):
        BandParams.from_dict({'alpha': 0.0})


# ------------------------------------------------------------------ the shipped params files

PARAMS_FILES = {'boom_controller.yaml': ['boom_controller'], 'boom_planner.yaml': ['boom_planner'],
                'proximity_sensor_sim.yaml': ['proximity_sensor_sim'],
                'hydraulic_drive_sim.yaml': ['hydraulic_drive_sim'],
                'boom_teleop.yaml': ['joy_teleop', 'obstacle_publisher'], 'robot_description.yaml': ['robot_description']}


def test_the_shipped_params_files_set_only_values_other_than_the_defaults_each_with_a_reason():
    """config/<file>.yaml: every value is valid, differs from the schema default and its line says why
    (``# why: ...``); nothing else is repeated there."""
    for name, node_names in PARAMS_FILES.items():
        path = ROOT / 'config' / name
        text = path.read_text()
        doc = yaml.safe_load(text)
        for node in node_names:
            schema = load_schema(node)
            values = doc[node]['ros__parameters'] or {}
            schema.resolve(values)
            for key, value in values.items():
                assert value != schema.default(key), f'{name}: {node}.{key} repeats the schema default {value!r}'
                line = next(ln for ln in text.splitlines() if ln.strip().startswith(f'{key}:'))
                assert '# why:' in line, (f'{name}: {node}.{key} = {value!r} differs from the default '
                                          f'{schema.default(key)!r} without a "# why:" comment')


# ------------------------------------------------------------------ no second copy of a default

#: every parameter name of every schema
PARAM_NAMES = frozenset(n for node in NODES for n in load_schema(node).names)
#: (module, name): literal defaults of a *different* thing that shares a parameter's name
UNRELATED = {
    ('boom_core/robot/model.py', 'source'): 'the file a robot description was read from',
    ('boom_core/world/scenario.py', 'source'): 'the file a scenario was read from',
    ('boom_core/plant/kinematic.py', 'source'): 'the file the drive values were read from',
    ('boom_core/plant/hydraulics.py', 'source'): 'the file the hydraulic values were read from',
    ('boom_ros/node_utils.py', 'rt_priority'): "FixedRateLoop's off value (0: normal scheduling); the nodes pass "
                                               'their parameter',
    ('boom_core/simulation/runlog.py', 'scenario'): 'the name of the scenario a run log records',
    ('boom_core/planning/band.py', 'max_iterations'): "relax()'s own iteration budget (the planner passes "
                                                      'iterations_per_update), not the SNS iterations',
    ('boom_core/control/redundancy.py', 'damping_max'): 'the math functions\' off value (0: no damping); '
                                                        'the controller passes its parameter',
    ('boom_teleop/joy_node.py', 'frame_id'): 'the Joy header frame, not the obstacle markers\' frame',
    ('proximity_sensor_sim/markers.py', 'frame_id'): 'the sensor markers\' frame, not the obstacle markers\'',
    ('boom_tools/view.py', 'rate'): "the Foxglove relay's own frame rate (a CLI option), not a node's rate",
    ('boom_tools/foxglove_export.py', 'rate'): 'the frame rate of an exported recording (a CLI option)',
    ('boom_tools/replay.py', 'rate'): 'the replay speed factor (a CLI option)',
    ('boom_tools/replay.py', 'wait_for_subscribers'): "the replay's own start condition (a CLI option)",
    ('boom_tools/launcher.py', 'scenario'): "the launch file's scenario argument, not the planner's parameter",
}


def _literal(node) -> bool:
    """A constant other than None (a number, string, bool), or a list / tuple of constants."""
    if isinstance(node, ast.UnaryOp):
        node = node.operand
    if isinstance(node, ast.Constant):
        return node.value is not None
    return isinstance(node, (ast.List, ast.Tuple)) and all(_literal(e) for e in node.elts)


def _default_copies(path: pathlib.Path):
    """(line, what, name) of every literal default of a parameter-named field, argument, dict.get fallback
    or declare_parameter call in ``path``, and of every ``Param(...)`` table row."""
    tree = ast.parse(path.read_text(encoding='utf-8'))
    for node in ast.walk(tree):
        if isinstance(node, ast.ClassDef):
            for st in node.body:
                if (isinstance(st, ast.AnnAssign) and isinstance(st.target, ast.Name) and st.target.id in PARAM_NAMES
                        and st.value is not None and _literal(st.value)):
                    yield st.lineno, f'field of {node.name}', st.target.id
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            args = node.args.posonlyargs + node.args.args
            pairs = list(zip(args[len(args) - len(node.args.defaults):], node.args.defaults))
            pairs += [(a, d) for a, d in zip(node.args.kwonlyargs, node.args.kw_defaults) if d is not None]
            for arg, default in pairs:
                if arg.arg in PARAM_NAMES and _literal(default):
                    yield node.lineno, f'argument of {node.name}()', arg.arg
        elif isinstance(node, ast.Call):
            func = node.func
            if (isinstance(func, ast.Attribute) and func.attr in ('get', 'setdefault', 'declare_parameter')
                    and len(node.args) >= 2 and isinstance(node.args[0], ast.Constant)
                    and node.args[0].value in PARAM_NAMES and _literal(node.args[1])):
                yield node.lineno, f'.{func.attr}() fallback', node.args[0].value
            if isinstance(func, ast.Name) and func.id == 'Param':
                yield node.lineno, 'Param table row', ''


def test_no_module_carries_its_own_copy_of_a_parameter_default():
    """The schemas are the only place of a default: no dataclass field, function argument, dict.get
    fallback or declare_parameter call in any package gives a parameter's name a literal default
    (None, "take it from the schema", is allowed), and no Param table is left. The schema package is
    the source itself; UNRELATED lists the names that stand for something else there."""
    packages = ('boom_core', 'boom_ros', 'boom_controller_node', 'boom_planner_node', 'proximity_sensor_sim',
                'hydraulic_drive_sim', 'boom_teleop', 'boom_bringup', 'boom_tools')
    found = []
    for pkg in packages:
        base = ROOT / 'src' / pkg
        for path in sorted((base / pkg).rglob('*.py')):
            rel = path.relative_to(base).as_posix()
            if rel.startswith('boom_core/config/'):
                continue
            for line, what, name in _default_copies(path):
                if (rel, name) not in UNRELATED:
                    found.append(f'{rel}:{line}: {what} {name!r}')
    assert not found, 'defaults outside the schemas:\n' + '\n'.join(found)


def test_the_scan_finds_each_kind_of_copy(tmp_path):
    """The scanner itself (so that the test above can fail): one copy of each kind is found."""
    path = tmp_path / 'copies.py'
    path.write_text('from dataclasses import dataclass\n\n'
                    '@dataclass\nclass P:\n    kp: float = 4.0\n\n'
                    'def f(rate=500.0, *, seed=0, d0=None):\n    return values.get("safety_margin", 0.5)\n\n'
                    'ROWS = (Param("x", 1.0, "doc"),)\n'
                    'node.declare_parameter("drift_time", 1.0)\n')
    kinds = sorted((what.split()[0], name) for _, what, name in _default_copies(path))
    assert kinds == sorted([('field', 'kp'), ('argument', 'rate'), ('argument', 'seed'), ('.get()', 'safety_margin'),
                            ('Param', ''), ('.declare_parameter()', 'drift_time')])
    assert {"kp", "rate", "safety_margin", "drift_time"} <= PARAM_NAMES
