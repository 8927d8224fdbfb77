"""boom_controller node as a process: command rate, stale and invalid inputs, bad parameters, exit codes."""
import math
import pathlib
import threading

import numpy as np
import pytest
from boom_core.world.proximity import no_obstacles
from boom_core.robot.kinematics import Kinematics
from boom_core.robot.model import JOINT_NAMES, load_model
from boom_ros.joint_msgs import command_from_msg, joint_state_to_msg
from boom_ros.proximity_msgs import proximity_to_msg
from harness import NodeProcess, launch_nodes, launch_nodes_module, ros_node_module  # noqa: F401
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import JointState, PointCloud2
from diagnostic_msgs.msg import DiagnosticArray
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

pytestmark = pytest.mark.graph

PARAMS_FILE = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'boom_controller.yaml'
MODULE = 'boom_controller_node.controller_node'
PERIOD = 0.01  # [s] test-side publishing period of /joint_states and /proximity (timeouts: 0.1 s)
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class Feeder:
    """Publishes /joint_states (home, at rest) and /proximity (nothing in range) every PERIOD s
    from a thread until stopped; ``joint_msg`` can be replaced (e.g. by a NaN state)."""

    def __init__(self, node, model):
        self.node = node
        kin = Kinematics(model)
        kin.update(model.q_home)
        self.points = kin.sensor_points()
        self.free = no_obstacles(len(model.sensors))
        self.q = np.array(model.q_home)
        self.joint_msg = None
        self.garbage = None         # a message published after each valid joint state (a foreign node)
        self.send_joints = True
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        t = 0.0
        while not self._stop.wait(PERIOD):
            t += PERIOD
            if self.send_joints:
                self.node.publish('/joint_states', self.joint_msg or joint_state_to_msg(t, self.q, np.zeros(12)))
                if self.garbage is not None:
                    self.node.publish('/joint_states', self.garbage)
            self.node.publish('/proximity', proximity_to_msg(t, self.points, self.free))

    def start(self):
        self._thread.start()
        return self

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=5.0)


@pytest.fixture(scope='module')
def graph(launch_nodes_module, ros_node_module):  # noqa: F811
    model = load_model()
    proc = launch_nodes_module(MODULE, params_file=PARAMS_FILE)
    node = ros_node_module
    node.wait_for_subscribers('/joint_states', timeout=20.0)
    node.wait_for_subscribers('/proximity', timeout=20.0)
    node.publisher('/joint_states', JointState)
    node.publisher('/proximity', PointCloud2)
    cmd = node.subscribe('/drive/command', JointTrajectory, qos=10)
    status = node.subscribe('/boom_controller/status', String, qos=LATCHED)
    feeder = Feeder(node, model).start()
    yield {'proc': proc, 'node': node, 'cmd': cmd, 'status': status, 'feeder': feeder, 'model': model}
    feeder.stop()


def wait_status(graph, name, timeout=10.0):
    graph['status'].wait(lambda items: bool(items) and items[-1].msg.data == name, timeout)


def assert_finite_in_limits(model, msg):
    s = command_from_msg(msg)
    for x in (s.q, s.qd, s.qdd):
        assert np.all(np.isfinite(x))
    assert np.all(s.q >= model.q_min) and np.all(s.q <= model.q_max)
    assert np.all(np.abs(s.qd) <= model.qd_max + 1e-12) and np.all(np.abs(s.qdd) <= model.qdd_max + 1e-12)


def test_drive_commands_flow_at_about_the_loop_rate_and_hold_without_a_trajectory(graph):
    wait_status(graph, 'HOLD', timeout=20.0)
    cmd = graph['cmd']
    start = len(cmd.items)
    items = cmd.wait(start + 400, timeout=20.0)[start:]
    span = items[-1].t - items[0].t
    rate = (len(items) - 1) / span
    # 500 Hz nominal; the test machine is shared (2 cores), so allow a loaded scheduler
    assert rate > 250.0, f'{rate:.0f} Hz'
    assert all(list(r.msg.joint_names) == list(JOINT_NAMES) and len(r.msg.points) == 1 for r in items)
    for r in items:
        assert_finite_in_limits(graph['model'], r.msg)
    # at rest at home and holding: the command stays there
    last = command_from_msg(items[-1].msg)
    np.testing.assert_allclose(last.q, graph['model'].q_home, atol=1e-3)


def test_nan_joint_state_is_invalid_input_and_never_published(graph):
    wait_status(graph, 'HOLD', timeout=20.0)
    bad = JointState(name=list(JOINT_NAMES), position=[math.nan] + [0.0] * 11, velocity=[0.0] * 12)
    graph['feeder'].joint_msg = bad
    try:
        wait_status(graph, 'INVALID_INPUT')
        start = len(graph['cmd'].items)
        for r in graph['cmd'].wait(start + 50)[start:]:
            assert_finite_in_limits(graph['model'], r.msg)
    finally:
        graph['feeder'].joint_msg = None
    wait_status(graph, 'HOLD')


def test_garbage_between_valid_joint_states_is_refused_and_counted_without_a_brake(graph):
    """A foreign node publishes a NaN joint state after each valid one: each is refused and counted,
    the valid stream stays in use, the status stays HOLD (no brake per refused message)."""
    wait_status(graph, 'HOLD', timeout=20.0)
    status = graph['status']
    diag = graph['node'].subscribe('/diagnostics', DiagnosticArray)
    before = _joint_refused(diag.wait(lambda items: any(_joint_refused(r.msg) is not None for r in items),
                                      timeout=10.0)[-1].msg)
    graph['feeder'].garbage = JointState(name=list(JOINT_NAMES), position=[math.nan] + [0.0] * 11,
                                         velocity=[0.0] * 12)
    try:
        start = len(status.items)
        cmd = graph['cmd']
        n = len(cmd.items)
        cmd.wait(n + 250, timeout=30.0)           # >= 0.5 s of steps with garbage arriving every 10 ms
    finally:
        graph['feeder'].garbage = None
    # a brake per refused message flipped the status at the garbage's 100 Hz; a loaded machine may
    # stall the feeder past the 0.1 s timeout once or twice (a legitimate STALE / INVALID brake)
    braked = [r.msg.data for r in status.items[start:] if r.msg.data != 'HOLD']
    assert len(braked) <= 2, braked
    diag.wait(lambda items: (_joint_refused(items[-1].msg) or 0) >= before + 25, timeout=10.0)


def _joint_refused(msg) -> int | None:
    """The controller's ``joint_refused`` count in a /diagnostics array (None if it is not the controller's)."""
    for st in msg.status:
        if st.name.endswith('boom_controller'):
            for kv in st.values:
                if kv.key == 'joint_refused':
                    return int(kv.value)
    return None


def test_missing_joint_states_are_stale_input_and_commands_stay_finite(graph):
    wait_status(graph, 'HOLD', timeout=20.0)
    graph['feeder'].send_joints = False
    try:
        wait_status(graph, 'STALE_INPUT')
        start = len(graph['cmd'].items)
        for r in graph['cmd'].wait(start + 50)[start:]:
            assert_finite_in_limits(graph['model'], r.msg)
    finally:
        graph['feeder'].send_joints = True
    wait_status(graph, 'HOLD')


@pytest.mark.parametrize('param, value, reason', [
    ('repulsion_gain', -1.0, 'repulsion_gain'),
    ('kp', [4.0, 4.0, 4.0, 4.0, 4.0], 'kp'),
    ('joy_axes', [0, 1, 2], 'joy_axes'),
])
def test_a_bad_parameter_is_refused_with_the_reason_and_exit_1(launch_nodes, param, value, reason):  # noqa: F811
    proc = launch_nodes(MODULE, params_file=PARAMS_FILE, params={param: value}, expected_returncodes=(1,))
    assert proc.wait_for_exit(timeout=30.0) == 1
    assert reason in proc.output


def test_sigint_stops_the_node_with_exit_code_0(launch_nodes):  # noqa: F811
    proc = launch_nodes(MODULE, params_file=PARAMS_FILE)
    proc.wait_for_output('controller running', timeout=30.0)
    assert proc.stop() == 0
