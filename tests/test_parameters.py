"""Every node's parameters through the ROS parameter services, as ``ros2 param`` uses them.

For each of the seven nodes a separate rclpy client (the harness' TestNode) checks:
* started without its params file, the node declares exactly its schema's parameters with the
  schema's defaults (boom_core/config/schemas/<node>.yaml), read-only where the schema says so;
* an out-of-range value is refused (successful=False with a reason) and reads back unchanged;
* on the nodes with cross checks (controller, planner) an invalid combination is refused and reads
  back unchanged, also after an earlier valid change;
* a valid value is accepted, reads back and takes effect (seen on the node's outputs); every
  parameter of robot_description only takes effect at start (read-only): nothing to change there.
"""
import pathlib
import threading

import numpy as np
import pytest
import yaml
from boom_core.config.schema import load_schema
from boom_ros.joint_msgs import command_to_msg, joint_state_to_msg
from boom_ros.trajectory_msgs import trajectory_from_msg
from diagnostic_msgs.msg import DiagnosticArray
from harness import NodeProcess, ros_node_module  # noqa: F401
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState, Joy, PointCloud2
from std_msgs.msg import String
from trajectory_msgs.msg import MultiDOFJointTrajectory
from visualization_msgs.msg import MarkerArray

pytestmark = pytest.mark.graph

ROOT = pathlib.Path(__file__).resolve().parents[1]
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: schema node -> module of its process
MODULES = {'boom_controller': 'boom_controller_node.controller_node',
           'boom_planner': 'boom_planner_node.planner_node',
           'proximity_sensor_sim': 'proximity_sensor_sim.proximity_node',
           'hydraulic_drive_sim': 'hydraulic_drive_sim.drive_node',
           'obstacle_publisher': 'boom_teleop.obstacle_node',
           'joy_teleop': 'boom_teleop.joy_node',
           'robot_description': 'boom_bringup.description_node'}
#: parameters every rclpy node declares by itself
ROS_OWN = {'use_sim_time', 'start_type_description_service'}
#: per node: a parameter that can change at run time and a value outside its bounds
OUT_OF_RANGE = {'boom_controller': ('proximity_timeout', 50.0), 'boom_planner': ('c_ext', -1.0),
                'proximity_sensor_sim': ('noise_std', 5.0), 'hydraulic_drive_sim': ('command_timeout', 20.0),
                'obstacle_publisher': ('wait_for_subscribers', 500), 'joy_teleop': ('deadman_button', 100),
                'robot_description': ('rate', 5000.0)}   # every parameter of it is read-only


class Feeder:
    """Publishes ``msg_fn(t)`` on ``topic`` every ``period`` s from a thread until stopped."""

    def __init__(self, node, topic, msg_fn, period=0.01):
        self.node, self.topic, self.msg_fn, self.period = node, topic, msg_fn, period
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        t = 0.0
        while not self._stop.wait(self.period):
            t += self.period
            self.node.publish(self.topic, self.msg_fn(t))

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=5.0)


@pytest.fixture(scope='class')
def nodes(ros_node_module):  # noqa: F811
    """Every node started once without its params file (name remapped to params_<node>), for the
    tests of one class (they only use the parameter services; the effect tests below start one node
    at a time, so that no other node feeds its topics)."""
    procs = {}
    try:
        for node, module in MODULES.items():
            procs[node] = NodeProcess(module, name=f'params_{node}').start()
        for node in MODULES:
            ros_node_module.wait_for_nodes([f'params_{node}'], timeout=30.0)
        yield procs
    finally:
        codes = {n: p.stop() for n, p in procs.items()}
        assert all(c == 0 for c in codes.values()), {n: (c, procs[n].tail()) for n, c in codes.items() if c}


def _target(node: str) -> str:
    return f'/params_{node}'


def _set_one(client, target, name, value):
    (result,) = client.set_parameters(target, {name: value})
    return result


class TestDeclaredParameters:
    """The six nodes, started once, queried and changed through their parameter services."""

    @pytest.mark.parametrize('node', list(MODULES))
    def test_started_without_its_params_file_a_node_declares_exactly_its_schema_defaults(self, nodes, ros_node_module, node):  # noqa: F811
        schema = load_schema(node)
        names = set(ros_node_module.list_parameters(_target(node))) - ROS_OWN
        assert names == set(schema.names), f'declared but not in the schema: {sorted(names - set(schema.names))}; ' \
                                           f'in the schema but not declared: {sorted(set(schema.names) - names)}'
        values = ros_node_module.get_parameters(_target(node), schema.names)
        assert values == schema.defaults()
        described = ros_node_module.describe_parameters(_target(node), schema.names)
        assert {n for n, d in described.items() if d.read_only} == {n for n, s in schema.params.items() if s.read_only}


    @pytest.mark.parametrize('node', list(MODULES))
    def test_an_out_of_range_value_is_refused_and_reads_back_unchanged(self, nodes, ros_node_module, node):  # noqa: F811
        name, bad = OUT_OF_RANGE[node]
        before = ros_node_module.get_parameters(_target(node), [name])[name]
        result = _set_one(ros_node_module, _target(node), name, bad)
        assert not result.successful and result.reason, result
        assert ros_node_module.get_parameters(_target(node), [name])[name] == before
        assert nodes[node].running


    def test_controller_refuses_an_invalid_distance_combination_also_after_a_valid_change(self, nodes, ros_node_module):  # noqa: F811
        target, names = _target('boom_controller'), ['slow_distance', 'stop_distance', 'repulsion_min_distance']
        defaults = load_schema('boom_controller').defaults(names)
        bad = _set_one(ros_node_module, target, 'stop_distance', defaults['slow_distance'] + 0.1)
        assert not bad.successful and 'slow_distance' in bad.reason
        bad = _set_one(ros_node_module, target, 'repulsion_min_distance', 3.0)       # influence_distance 2.0
        assert not bad.successful and 'influence_distance' in bad.reason
        assert ros_node_module.get_parameters(target, names) == defaults
        assert _set_one(ros_node_module, target, 'slow_distance', 1.0).successful     # valid: widens the zone
        bad = _set_one(ros_node_module, target, 'stop_distance', 1.2)
        assert not bad.successful and 'stop_distance' in bad.reason and 'slow_distance = 1.0' in bad.reason
        assert ros_node_module.get_parameters(target, names) == {**defaults, 'slow_distance': 1.0}
        assert _set_one(ros_node_module, target, 'slow_distance', defaults['slow_distance']).successful


    def test_planner_refuses_a_margin_beyond_d0_also_after_a_valid_change(self, nodes, ros_node_module):  # noqa: F811
        """The bug of issue 12: safety_margin 2.0 >= d0 was reported successful and then used."""
        target, names = _target('boom_planner'), ['safety_margin', 'd0', 'min_spacing', 'max_spacing']
        defaults = load_schema('boom_planner').defaults(names)
        bad = _set_one(ros_node_module, target, 'safety_margin', 2.0)
        assert not bad.successful and 'd0' in bad.reason
        bad = _set_one(ros_node_module, target, 'max_spacing', 0.3)
        assert not bad.successful and 'min_spacing' in bad.reason
        assert ros_node_module.get_parameters(target, names) == defaults
        assert _set_one(ros_node_module, target, 'safety_margin', 0.6).successful
        bad = _set_one(ros_node_module, target, 'd0', 0.5)
        assert not bad.successful and 'safety_margin = 0.6' in bad.reason
        assert ros_node_module.get_parameters(target, names) == {**defaults, 'safety_margin': 0.6}


# ------------------------------------------------------------------ valid changes take effect

@pytest.fixture
def alone(ros_node_module):  # noqa: F811
    """Start one node (name params_<node>_alone) for a test; stopped, exit code 0, at its end."""
    procs = []

    def start(node, **kwargs):
        procs.append(NodeProcess(MODULES[node], name=f'params_{node}_alone', **kwargs).start())
        ros_node_module.wait_for_nodes([f'params_{node}_alone'], timeout=30.0)
        return f'/params_{node}_alone'
    yield start
    for p in procs:
        assert p.stop() == 0, p.tail()


def test_controller_require_sensors_false_takes_effect(alone, ros_node_module, model):  # noqa: F811
    """Joint states but no /proximity: STALE_INPUT; with require_sensors false the controller holds (HOLD)."""
    target = alone('boom_controller')
    status = ros_node_module.subscribe(f'{target}/status', String, qos=LATCHED)
    ros_node_module.publisher('/joint_states', JointState)
    feeder = Feeder(ros_node_module, '/joint_states', lambda t: joint_state_to_msg(t, model.q_home, np.zeros(12)))
    try:
        status.wait(lambda items: bool(items) and items[-1].msg.data == 'STALE_INPUT', timeout=20.0)
        assert _set_one(ros_node_module, target, 'require_sensors', False).successful
        assert ros_node_module.get_parameters(target, ['require_sensors']) == {'require_sensors': False}
        status.wait(lambda items: items[-1].msg.data == 'HOLD', timeout=10.0)
    finally:
        feeder.stop()


def test_proximity_sensing_range_takes_effect(alone, ros_node_module, model):  # noqa: F811
    """Nothing in range: every sensor reports distance = sensing_range, before and after the change."""
    from boom_ros.proximity_msgs import proximity_from_msg
    target = alone('proximity_sensor_sim')
    prox = ros_node_module.subscribe('/proximity', PointCloud2, qos=10)
    ros_node_module.publisher('/joint_states', JointState)
    feeder = Feeder(ros_node_module, '/joint_states', lambda t: joint_state_to_msg(t, model.q_home, np.zeros(12)))
    n = len(model.sensors)
    default = load_schema('proximity_sensor_sim').default('sensing_range')

    def ranges(items):
        return [float(proximity_from_msg(r.msg, n).distance.max()) for r in items]
    try:
        prox.wait(lambda items: bool(items) and ranges(items[-1:]) == [default], timeout=20.0)
        assert _set_one(ros_node_module, target, 'sensing_range', 3.5).successful
        assert ros_node_module.get_parameters(target, ['sensing_range']) == {'sensing_range': 3.5}
        prox.wait(lambda items: ranges(items[-1:]) == [3.5], timeout=10.0)
    finally:
        feeder.stop()


def test_drive_command_timeout_takes_effect(alone, ros_node_module, model):  # noqa: F811
    """One command, then none: the drive extrapolates it for extrapolation_horizon (0.05 s), then
    brakes and holds (LATE); with the default command_timeout (0.1 s) it reports TIMEOUT right after,
    with 5 s it still reports LATE on the next /diagnostics, more than 0.5 s later."""
    import time
    target = alone('hydraulic_drive_sim')
    status = ros_node_module.subscribe(f'{target}/status', String, qos=LATCHED)
    diag = ros_node_module.subscribe('/diagnostics', DiagnosticArray, qos=10)

    def command():      # stamped now: the drive ages a command from its stamp
        return command_to_msg(time.time(), model.q_home, np.zeros(12), np.zeros(12))
    ros_node_module.publish('/drive/command', command(), qos=10, wait_for_subscribers=1, timeout=20.0)
    status.wait(lambda items: any(r.msg.data == 'TIMEOUT' for r in items), timeout=10.0)
    assert _set_one(ros_node_module, target, 'command_timeout', 5.0).successful
    assert ros_node_module.get_parameters(target, ['command_timeout']) == {'command_timeout': 5.0}
    start = len(status.items)
    ros_node_module.publish('/drive/command', command(), qos=10)
    t_cmd = status.wait(lambda items: any(r.msg.data in ('RUNNING', 'LATE') for r in items[start:]), timeout=10.0)[-1].t

    def late_later(items):
        return any(r.t > t_cmd + 0.5 and s.name == f'{target}' and s.message.startswith('LATE')
                   for r in items for s in r.msg.status)
    diag.wait(late_later, timeout=10.0)
    assert 'TIMEOUT' not in [r.msg.data for r in status.items[start:]]


def test_obstacle_publisher_frame_id_takes_effect(alone, ros_node_module):  # noqa: F811
    target = alone('obstacle_publisher')
    arrays = ros_node_module.subscribe('/obstacles', MarkerArray, qos=LATCHED)
    arrays.wait(1, timeout=20.0)
    assert _set_one(ros_node_module, target, 'frame_id', 'map').successful
    assert ros_node_module.get_parameters(target, ['frame_id']) == {'frame_id': 'map'}
    arrays.wait(lambda items: items[-1].msg.markers[0].header.frame_id == 'map', timeout=10.0)   # 2 Hz republish


@pytest.fixture
def joy_timeline(tmp_path):
    path = tmp_path / 'joy.yaml'
    path.write_text(yaml.safe_dump({'joy_timeline': [
        {'t': 0.0, 'axes': [0.5, 0.0, 0.0, 0.0, 0.0, 0.0], 'buttons': [0, 0, 0, 0, 1, 0, 0, 0]},
        {'t': 300.0, 'axes': [0.5, 0.0, 0.0, 0.0, 0.0, 0.0], 'buttons': [0, 0, 0, 0, 1, 0, 0, 0]}]}))
    return path


def test_joy_deadman_button_takes_effect(alone, ros_node_module, joy_timeline):  # noqa: F811
    """The timeline holds button 4 with axis 0 at 0.5: passed with deadman_button 4 (default), zeroed
    with deadman_button 2 (not held)."""
    target = alone('joy_teleop', params={'timeline_file': str(joy_timeline)})
    joy = ros_node_module.subscribe('/joy', Joy, qos=10)
    joy.wait(lambda items: bool(items) and items[-1].msg.axes[0] == 0.5, timeout=20.0)
    assert _set_one(ros_node_module, target, 'deadman_button', 2).successful
    assert ros_node_module.get_parameters(target, ['deadman_button']) == {'deadman_button': 2}
    joy.wait(lambda items: items[-1].msg.axes[0] == 0.0, timeout=10.0)


def test_planner_sample_dt_takes_effect_on_the_next_task(alone, ros_node_module, tiny_scenario):  # noqa: F811
    """Set while the planner waits for its controller: the first trajectory is sampled at most 0.05 s
    apart (schema default 0.1 s)."""
    from boom_core.world.obstacles import ObstacleSet
    from boom_ros.obstacle_msgs import obstacles_to_marker_array
    from builtin_interfaces.msg import Time
    me = ros_node_module.node.get_name()
    traj = ros_node_module.subscribe('/tcp/trajectory', MultiDOFJointTrajectory, qos=LATCHED)
    target = alone('boom_planner', params={'scenario': str(tiny_scenario[0]), 'wait_for_controller': me})
    assert _set_one(ros_node_module, target, 'sample_dt', 0.05).successful
    assert ros_node_module.get_parameters(target, ['sample_dt']) == {'sample_dt': 0.05}
    ros_node_module.publish(f'/{me}/status', String(data='HOLD'), qos=LATCHED)
    ros_node_module.publish('/obstacles', obstacles_to_marker_array(ObstacleSet(), Time()), qos=LATCHED,
                            wait_for_subscribers=1, timeout=20.0)
    first = trajectory_from_msg(traj.wait(1, timeout=30.0)[0].msg)
    steps = np.diff(first.times)
    # samples at most sample_dt apart (the time law's duration split evenly): with the default 0.1 s
    # they would be ~0.1 s apart
    assert first.n > 3 and np.all(steps <= 0.05 + 1e-9) and steps.max() > 0.04
