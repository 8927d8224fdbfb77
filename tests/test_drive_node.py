"""hydraulic_drive_sim node as a process: topics, refusal, timeout, stop/resume, exit codes."""
import pathlib
import threading
import time

import numpy as np
import pytest
from boom_core.robot.model import JOINT_NAMES
from boom_ros.joint_msgs import command_to_msg
from diagnostic_msgs.msg import DiagnosticArray
from harness import launch_nodes, launch_nodes_module, ros_node_module  # noqa: F401
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger

pytestmark = pytest.mark.graph

PARAMS_FILE = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'hydraulic_drive_sim.yaml'
MODULE = 'hydraulic_drive_sim.drive_node'
NODE = '/hydraulic_drive_sim'
N = len(JOINT_NAMES)
PERIOD = 0.02  # [s] test-side command period (well inside the 0.1 s timeout)
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


@pytest.fixture(scope='module')
def drive(launch_nodes_module, ros_node_module):  # noqa: F811
    """The node under test plus the test-side subscriptions."""
    proc = launch_nodes_module(MODULE, params_file=PARAMS_FILE)
    node = ros_node_module
    js = node.subscribe('/joint_states', JointState, qos=10)
    status = node.subscribe(f'{NODE}/status', String, qos=LATCHED)
    diag = node.subscribe('/diagnostics', DiagnosticArray, qos=10)
    pressures = node.subscribe('/drive/pressures', Float64MultiArray, qos=10)
    js.wait(1, timeout=20.0)
    node.publisher('/drive/command', type(command_to_msg(0.0, np.zeros(N), np.zeros(N), np.zeros(N))))
    node._poll('drive subscribes /drive/command',
               lambda: node.publisher('/drive/command', None).get_subscription_count(),
               lambda c: c >= 1, 10.0)
    return {'proc': proc, 'node': node, 'js': js, 'status': status, 'diag': diag, 'pressures': pressures}


def latest(collector):
    return collector.items[-1].msg if collector.items else None


def q_of(msg):
    return np.array(msg.position)


def publish_until(drive, msg_factory, until, timeout=10.0):
    """Publish ``msg_factory()`` every PERIOD s until ``until()`` holds."""
    pub = drive['node'].publisher('/drive/command', None)
    deadline = time.monotonic() + timeout
    tick = threading.Event()
    while not until():
        if time.monotonic() > deadline:
            raise AssertionError(f'condition not met within {timeout} s; last state '
                                 f'{latest(drive["status"]).data}, q {q_of(latest(drive["js"]))}')
        pub.publish(msg_factory())
        tick.wait(PERIOD)


def wait_status(drive, value, timeout=5.0):
    drive['status'].wait(lambda items: bool(items) and items[-1].msg.data == value, timeout)


def call(drive, service):
    node = drive['node'].node
    client = node.create_client(Trigger, f'{NODE}/{service}')
    assert client.wait_for_service(timeout_sec=10.0)
    done = threading.Event()
    future = client.call_async(Trigger.Request())
    future.add_done_callback(lambda _f: done.set())
    assert done.wait(10.0), f'{service}: no response'
    node.destroy_client(client)
    return future.result()


def command(q, qd=None):
    z = np.zeros(N)
    return command_to_msg(time.time(), q, z if qd is None else qd, z)


def target_near_home(model):
    delta = np.where([n.startswith('s') for n in JOINT_NAMES], 0.05, 0.1)
    target = np.asarray(model.q_home) + delta
    assert model.within_limits(target)
    return target, delta


#: a held actuator: the dynamic plant (the default) holds on trapped oil and creeps by its modelled
#: leakage (beta5 at the holding pressures of home: 1.3e-4 rad/s), the kinematic one not at all
CREEP = 5e-4       # [m/s | rad/s] bound of the creep
HELD_QD = 1e-3     # [m/s | rad/s] a held actuator's velocity (a moving one: > 0.05)
#: valves closed on a moving boom: the luffing modes ring on the trapped oil (~1.4 Hz, lightly damped:
#: docs/dynamics.md), a few cm at most about the position where the valves closed
RING = 0.05        # [m | rad]
#: joint states (at 250 Hz) until a moving boom has stopped after the valves closed (spool lag, the
#: brush motor coasting through its port reliefs: 0.22 rad at full speed)
BRAKE = 125


def stamp_of(msg):
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def test_joint_states_are_published_in_eq1_order_at_home_and_hold_initially(drive, model):
    items = drive['js'].wait(10)
    msg = items[-1].msg
    assert list(msg.name) == list(JOINT_NAMES)
    age = stamp_of(msg) - stamp_of(items[0].msg) + 30.0    # the node started at most 30 s before
    np.testing.assert_allclose(q_of(msg), model.q_home, rtol=0, atol=CREEP * age)
    assert np.abs(msg.velocity).max() < HELD_QD
    # the default (dynamic) plant publishes its actuator forces and the 24 chamber pressures
    assert len(msg.effort) == N and np.all(np.isfinite(msg.effort)) and np.abs(msg.effort).max() > 1e3
    pressures = drive['pressures'].wait(1, timeout=10.0)[-1].msg
    assert [d.label for d in pressures.layout.dim] == ['actuator', 'chamber']
    assert len(pressures.data) == 2 * N and np.all(np.isfinite(pressures.data))
    assert 0.0 < min(pressures.data) and max(pressures.data) < 3.5e7
    stamps = [r.msg.header.stamp.sec + 1e-9 * r.msg.header.stamp.nanosec for r in items]
    steps = np.diff(stamps)
    assert np.all(steps > 0.0)
    assert 0.002 <= float(np.median(steps)) <= 0.010, 'about 250 Hz on the 1 ms grid'
    drive['status'].wait(1)
    assert latest(drive['status']).data in ('HOLD', 'TIMEOUT')


def test_commands_move_the_joints_to_the_target_then_timeout_holds_position(drive, model):
    target, delta = target_near_home(model)
    start = q_of(latest(drive['js']))
    publish_until(drive, lambda: command(target),
                  lambda: np.all(np.abs(q_of(latest(drive['js'])) - target) < 0.2 * delta), 15.0)
    assert latest(drive['status']).data == 'RUNNING'
    assert np.all(np.abs(q_of(latest(drive['js'])) - target) < np.abs(start - target))
    wait_status(drive, 'TIMEOUT', 2.0)
    drive['js'].wait(len(drive['js'].items) + BRAKE)
    closed = q_of(latest(drive['js']))
    n = len(drive['js'].items)
    for r in drive['js'].wait(n + 250)[n:]:               # 1 s with the valves closed: held (ringing)
        assert np.abs(q_of(r.msg) - closed).max() < RING


def test_nan_or_misnamed_command_is_refused_hold_follows_and_state_stays_finite(drive, model):
    target, _ = target_near_home(model)
    publish_until(drive, lambda: command(target), lambda: latest(drive['status']).data == 'RUNNING')
    bad = command(target)
    bad.points[0].positions[3] = float('nan')
    pub = drive['node'].publisher('/drive/command', None)
    pub.publish(bad)
    wait_status(drive, 'HOLD', 2.0)
    renamed = command(target)
    renamed.joint_names[0] = 'cylinder1'
    pub.publish(renamed)

    def refused_reported(items):
        for r in items:
            for st in r.msg.status:
                values = {kv.key: kv.value for kv in st.values}
                if (st.name == NODE and 'command refused' in st.message
                        and int(values.get('commands_refused', 0)) >= 2):
                    return True
        return False
    drive['diag'].wait(refused_reported, 5.0)
    n = len(drive['js'].items)
    for r in drive['js'].wait(n + 20)[-40:]:
        assert np.all(np.isfinite(r.msg.position)) and np.all(np.isfinite(r.msg.velocity))
        assert model.within_limits(np.array(r.msg.position))
    assert latest(drive['status']).data == 'HOLD'


def test_stop_service_holds_against_commands_and_resume_waits_for_a_fresh_command(drive, model):
    far = np.asarray(model.q_home) + 0.5 * (np.asarray(model.q_max) - model.q_home)
    publish_until(drive, lambda: command(far),
                  lambda: np.any(np.abs(np.array(latest(drive['js']).velocity)) > 0.05))
    reply = call(drive, 'stop')
    assert reply.success
    wait_status(drive, 'STOPPED', 2.0)
    # the controller keeps commanding: the drives still hold (the boom rings about where it stopped)
    stopped_at = len(drive['js'].items)
    publish_until(drive, lambda: command(far), lambda: len(drive['js'].items) > stopped_at + BRAKE)
    held_q = q_of(latest(drive['js']))
    n = len(drive['js'].items)
    publish_until(drive, lambda: command(far), lambda: len(drive['js'].items) > n + 250, 5.0)
    # held, not following the command: within the ringing of where it stopped, or (the brush motor
    # still coasting down under load) a tenth of the way to the commanded position at most
    bound = np.maximum(RING, 0.1 * np.abs(far - held_q))
    for r in drive['js'].items[n:]:
        assert np.all(np.abs(q_of(r.msg) - held_q) < bound), (np.abs(q_of(r.msg) - held_q), bound)
    assert call(drive, 'resume').success
    wait_status(drive, 'HOLD', 2.0)
    publish_until(drive, lambda: command(far), lambda: latest(drive['status']).data == 'RUNNING')
    publish_until(drive, lambda: command(far),
                  lambda: np.any(np.abs(q_of(latest(drive['js'])) - held_q) > 2 * RING))


def test_sigint_exits_0_within_the_grace_period(launch_nodes, ros_node_module):  # noqa: F811
    proc = launch_nodes(MODULE, name='drive_sigint', params_file=PARAMS_FILE)
    proc.wait_for_output(r'drives ready')
    assert proc.stop() == 0
    assert proc.stop_result.escalation == 'SIGINT', 'exited before the SIGTERM escalation (5 s)'


def test_initial_positions_outside_the_limits_exit_1_naming_the_coordinate(launch_nodes, model):  # noqa: F811
    q0 = [float(v) for v in model.q_home]
    q0[JOINT_NAMES.index('beta1')] = 9.0
    proc = launch_nodes(MODULE, name='drive_bad', params={'initial_positions': q0},
                        expected_returncodes=(1,))
    assert proc.wait_for_exit(20.0) == 1
    assert 'beta1: 9.0' in proc.stream('stderr')


def test_a_restarted_drive_resumes_the_boom_where_its_state_file_left_it(launch_nodes, model, tmp_path):  # noqa: F811
    """state_file: the first drive holds q_a and keeps it in the file; a second one started with
    initial_positions q_b resumes q_a (the physical boom stays where it was), and says so."""
    import time as _time

    from boom_core.plant.persist import resume_state
    state = tmp_path / 'drive.state'
    q_a = [float(v) for v in model.q_home]
    q_a[JOINT_NAMES.index('beta1')] += 0.2
    q_b = [float(v) for v in model.q_home]
    first = launch_nodes(MODULE, name='drive_persist_a', params={'initial_positions': q_a, 'state_file': str(state)})
    first.wait_for_output(r'drives ready')
    deadline = _time.monotonic() + 20.0
    while resume_state(state, _time.time(), 10.0, model.q_min, model.q_max, 0.05)[0] is None:
        assert _time.monotonic() < deadline, 'no state saved'
        _time.sleep(0.05)
    assert first.stop() == 0
    second = launch_nodes(MODULE, name='drive_persist_b', params={'initial_positions': q_b, 'state_file': str(state)})
    second.wait_for_output(r'drives ready')
    assert 'resuming the saved state' in second.output
    _time.sleep(0.5)
    q, _ = resume_state(state, _time.time(), 10.0, model.q_min, model.q_max, 0.05)
    # it holds q_a, not q_b (0.2 rad away); the dynamic plant settles on its oil by a few microradians
    np.testing.assert_allclose(q, q_a, atol=1e-3)
    assert second.stop() == 0
