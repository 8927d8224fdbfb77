"""proximity_sensor_sim: sensor imperfections (pure) and the node as a process.

Oracles: sensor points from :class:`boom_core.robot.kinematics.Kinematics` at the published
configuration and the closed-form point-sphere distance |p - c| - r (not the node's
fcl code path); statistics of seeded noise / dropout against their nominal values.
"""
import pathlib
import threading
import time

import numpy as np
import pytest
from boom_core.config.schema import node_values
from boom_core.robot.kinematics import Kinematics
from boom_core.world.obstacles import ObstacleSet, Pose, Sphere
from boom_core.world.proximity import SensorDistances
from boom_ros.joint_msgs import joint_state_to_msg
from boom_ros.obstacle_msgs import obstacles_to_marker_array
from boom_ros.proximity_msgs import proximity_from_msg
from diagnostic_msgs.msg import DiagnosticArray
from harness import launch_nodes, launch_nodes_module, ros_node, ros_node_module  # noqa: F401
from proximity_sensor_sim.sensor_faults import (
    FaultConfig,
    FaultConfigError,
    SensorFaults,
    add_noise,
    parse_sensor_list,
    stale_reading,
)
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from sensor_msgs.msg import PointCloud2
from visualization_msgs.msg import Marker, MarkerArray

ROOT = pathlib.Path(__file__).resolve().parents[1]
PARAMS_FILE = ROOT / 'config' / 'proximity_sensor_sim.yaml'
MODULE = 'proximity_sensor_sim.proximity_node'
_VALUES = node_values('proximity_sensor_sim', PARAMS_FILE)   # as the node runs with its params file
RANGE = _VALUES['sensing_range']            # [m]
TIMEOUT = _VALUES['joint_state_timeout']    # [s]
RATE = _VALUES['rate']                      # [Hz]
JS_PERIOD = 0.02   # [s] test-side joint state period
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
SENSOR = 4          # sensor the test sphere is placed near
RADIUS = 0.3        # [m]
GAP = 0.45          # [m] sphere surface -> sensor SENSOR
FAR = 0.2           # [m] farther out: a second sphere reading


@pytest.fixture(scope='module')
def home_points(model):
    kin = Kinematics(model)
    kin.update(np.asarray(model.q_home))
    return kin.sensor_points()


# -- pure: imperfections -------------------------------------------------------

def _truth(rng, ns=16, sensing_range=RANGE):
    """A plausible reading: outward normals n, vector = -d n; a few sensors see nothing."""
    n = rng.standard_normal((ns, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    d = rng.uniform(0.3, 1.5, ns)
    flags = np.zeros(ns, dtype=int)
    d[:3], flags[:3] = sensing_range, 1
    vector = -d[:, None] * n
    vector[:3] = 0.0
    return SensorDistances(d, vector, np.where(flags == 1, -1, 5), flags)


def test_noise_has_the_configured_std_and_keeps_the_vector_on_its_line():
    rng = np.random.default_rng(3)
    truth = _truth(rng)
    faults = SensorFaults(FaultConfig(noise_std=0.02, dropout_probability=0.0), seed=42)
    errs = []
    for _ in range(400):
        sd = faults.apply(truth, RANGE)
        seen = truth.flags == 0
        errs.append(sd.distance[seen] - truth.distance[seen])
        np.testing.assert_allclose(np.linalg.norm(sd.vector[seen], axis=1), np.abs(sd.distance[seen]))
        cross = np.cross(sd.vector[seen], truth.vector[seen])
        np.testing.assert_allclose(cross, 0.0, atol=1e-12)
        np.testing.assert_array_equal(sd.distance[~seen], RANGE)   # nothing seen: untouched
        np.testing.assert_array_equal(sd.flags[~seen], 1)
    errs = np.concatenate(errs)
    n = errs.size
    assert abs(errs.mean()) < 5 * 0.02 / np.sqrt(n)
    assert abs(errs.std() / 0.02 - 1.0) < 5 / np.sqrt(2 * n)


def test_noise_sequence_is_fixed_by_the_seed():
    truth = _truth(np.random.default_rng(0))
    noise = FaultConfig(noise_std=0.05, dropout_probability=0.0)
    a = [SensorFaults(noise, seed=9).apply(truth, RANGE).distance for _ in range(2)]
    b = SensorFaults(noise, seed=10).apply(truth, RANGE).distance
    np.testing.assert_array_equal(a[0], a[1])
    assert not np.array_equal(a[0], b)


def test_noise_beyond_the_range_or_below_zero_changes_the_flags():
    truth = SensorDistances(np.array([RANGE - 1e-3, 1e-3]), np.array([[0, 0, RANGE - 1e-3], [1e-3, 0, 0]]),
                            np.array([1, 2]), np.zeros(2, dtype=int))
    rng = np.random.default_rng(1)
    out = add_noise(truth, 1.0, RANGE, rng)
    eps = np.random.default_rng(1).normal(0.0, 1.0, 2)       # the same draw
    for i in range(2):
        d = truth.distance[i] + eps[i]
        if d > RANGE:
            assert out.flags[i] == 1 and out.distance[i] == RANGE and not out.vector[i].any()
            assert out.obstacle_id[i] == -1
        else:
            assert out.distance[i] == pytest.approx(d) and out.flags[i] == (2 if d < 0 else 0)


def test_dropout_rate_matches_the_probability_and_reports_no_obstacle():
    truth = _truth(np.random.default_rng(5))
    p = 0.3
    faults = SensorFaults(FaultConfig(noise_std=0.0, dropout_probability=p), seed=1)
    seen = truth.flags == 0
    lost = 0
    trials = 500
    for _ in range(trials):
        sd = faults.apply(truth, RANGE)
        drop = seen & (sd.flags == 1)
        assert np.all(sd.distance[drop] == RANGE) and not sd.vector[drop].any()
        np.testing.assert_array_equal(sd.distance[seen & ~drop], truth.distance[seen & ~drop])
        lost += int(drop.sum())
    n = trials * int(seen.sum())
    assert abs(lost / n - p) < 5 * np.sqrt(p * (1 - p) / n)


def test_frozen_sensors_repeat_their_first_reading_until_released():
    rng = np.random.default_rng(8)
    first, second = _truth(rng), _truth(rng)
    faults = SensorFaults(FaultConfig(0.0, 0.0, frozen=(4, 7)), seed=0)
    faults.apply(first, RANGE)
    out = faults.apply(second, RANGE)
    for i in range(16):
        src = first if i in (4, 7) else second
        assert out.distance[i] == src.distance[i] and out.flags[i] == src.flags[i]
        np.testing.assert_array_equal(out.vector[i], src.vector[i])
    faults.configure(FaultConfig(0.0, 0.0, frozen=(7,)))
    out = faults.apply(second, RANGE)
    assert out.distance[4] == second.distance[4] and out.distance[7] == first.distance[7]


def test_stale_reading_is_range_with_flags_no_obstacle_and_stale():
    sd = stale_reading(5, 1.5)
    np.testing.assert_array_equal(sd.distance, 1.5)
    np.testing.assert_array_equal(sd.flags, 1 | 4)
    assert not sd.vector.any()


def test_sensor_list_accepts_names_and_indices_and_rejects_unknown(model):
    names = model.sensor_names
    assert parse_sensor_list(f'{names[0]}, 3 15', names) == (0, 3, 15)
    assert parse_sensor_list('', names) == ()
    with pytest.raises(FaultConfigError, match="'nosuch' is neither a sensor name"):
        parse_sensor_list('nosuch', names)
    with pytest.raises(FaultConfigError, match='index 16 outside 0..15'):
        parse_sensor_list('16', names)
    with pytest.raises(FaultConfigError, match='dropout_probability'):
        FaultConfig(noise_std=0.0, dropout_probability=1.5)


# -- node as a process ----------------------------------------------------------

class JointStream:
    """Publishes the home configuration on ``topic`` every JS_PERIOD s from a thread."""

    def __init__(self, node, q, topic='/joint_states'):
        self.node, self.q, self.topic = node, np.asarray(q, dtype=float), topic
        self.stamps: list[float] = []
        self.last_wall = None
        self._stop = threading.Event()
        self._thread = None

    def start(self):
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        pub = self.node.publisher(self.topic, type(joint_state_to_msg(0.0, self.q, self.q)))
        while not self._stop.is_set():
            stamp = 100.0 + 0.5 * len(self.stamps)      # distinct, exactly representable
            pub.publish(joint_state_to_msg(stamp, self.q, np.zeros_like(self.q)))
            self.stamps.append(stamp)
            self.last_wall = time.monotonic()
            self._stop.wait(JS_PERIOD)

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=5.0)


def sphere_array(home_points, extra=()):
    """MarkerArray (the obstacle publisher's encoder) with one sphere GAP from sensor SENSOR,
    pushed outwards in z, plus ``extra`` raw markers."""
    centre = home_points[SENSOR] + np.array([0.0, 0.0, GAP + RADIUS])
    world = ObstacleSet([Sphere(id=3, pose=Pose.from_orientation(centre), radius=RADIUS)])
    msg = obstacles_to_marker_array(world, Marker().header.stamp)
    msg.markers.extend(extra)
    return msg, centre


def bad_markers():
    nan_pose = Marker(ns='obstacles', id=7, type=Marker.CUBE, action=Marker.ADD)
    nan_pose.header.frame_id = 'world'
    nan_pose.scale.x = nan_pose.scale.y = nan_pose.scale.z = 1.0
    nan_pose.pose.position.x = float('nan')
    nan_pose.pose.orientation.w = 1.0
    unknown = Marker(ns='obstacles', id=8, type=Marker.TEXT_VIEW_FACING, action=Marker.ADD)
    unknown.header.frame_id = 'world'
    unknown.scale.x = unknown.scale.y = unknown.scale.z = 1.0
    unknown.pose.orientation.w = 1.0
    return [nan_pose, unknown]


def expected_sphere_reading(points, centre):
    """Closed form: d_i = |c - p_i| - r, vector = (c - p_i) d_i / |c - p_i|; range cut-off."""
    offset = centre - points
    norm = np.linalg.norm(offset, axis=1)
    d = norm - RADIUS
    vec = offset * (d / norm)[:, None]
    far = d > RANGE
    d[far], vec[far] = RANGE, 0.0
    return d, vec, np.where(far, 1, 0)


@pytest.fixture(scope='module')
def sim(launch_nodes_module, ros_node_module, model, home_points):  # noqa: F811
    node = ros_node_module
    proc = launch_nodes_module(MODULE, params_file=PARAMS_FILE)
    prox = node.subscribe('/proximity', PointCloud2, qos=10)
    links = node.subscribe('/proximity/links', PointCloud2, qos=10)
    diag = node.subscribe('/diagnostics', DiagnosticArray, qos=10)
    viz = node.subscribe('/visualization', MarkerArray, qos=10)
    node.wait_for_subscribers('/joint_states', 1, timeout=20.0)
    msg, centre = sphere_array(home_points, bad_markers())
    node.publish('/obstacles', msg, qos=LATCHED)
    stream = JointStream(node, model.q_home)
    stream.start()
    prox.wait(1, timeout=20.0)
    yield {'proc': proc, 'node': node, 'prox': prox, 'diag': diag, 'viz': viz,
           'stream': stream, 'centre': centre, 'links': links}
    stream.stop()


def reading_of(item):
    return proximity_from_msg(item.msg, n_sensors=16)


def test_distances_equal_the_closed_form_sphere_distance_at_the_sensor_points(sim, home_points):
    want_d, want_v, want_f = expected_sphere_reading(home_points, sim['centre'])
    assert want_d[SENSOR] == pytest.approx(GAP) and want_f[SENSOR] == 0
    assert (want_f == 1).any(), 'the test world should leave some sensors out of range'

    def sphere_seen(items):
        return any((reading_of(r).flags == want_f).all() for r in items[-5:])

    items = sim['prox'].wait(sphere_seen, timeout=10.0)
    r = next(reading_of(i) for i in reversed(items) if (reading_of(i).flags == want_f).all())
    np.testing.assert_allclose(r.points, home_points, atol=1e-9)
    np.testing.assert_allclose(r.distance, want_d, atol=1e-6)
    np.testing.assert_allclose(r.vector, want_v, atol=1e-6)
    assert r.stamp in sim['stream'].stamps
    assert items[-1].msg.header.frame_id == 'world'


def test_link_capsules_closest_points_equal_the_closed_form_sphere_distance(sim, model):
    """/proximity/links: one point per link, on its capsule axis, distance = the closed-form distance
    of the capsule axis (segment) to the sphere centre minus the radius, flags as /proximity's."""
    kin = Kinematics(model)
    kin.update(np.asarray(model.q_home))
    seg, radii = kin.link_capsules()
    c = sim['centre']
    ab = seg[:, 1] - seg[:, 0]
    t = np.clip(np.einsum('ni,ni->n', c - seg[:, 0], ab) / np.einsum('ni,ni->n', ab, ab), 0.0, 1.0)
    closest = seg[:, 0] + t[:, None] * ab
    want = np.linalg.norm(c - closest, axis=1) - RADIUS
    near = want - radii <= RANGE
    assert near.any() and not near.all()

    def seen(items):
        return any(((proximity_from_msg(i.msg, len(model.link_names)).flags & 1) == 0).sum() == near.sum()
                   for i in items[-5:])

    items = sim['links'].wait(seen, timeout=10.0)
    r = proximity_from_msg(items[-1].msg, len(model.link_names))
    np.testing.assert_allclose(r.distance[near], want[near], atol=1e-9)
    np.testing.assert_allclose(r.points[near], closest[near], atol=1e-9)
    np.testing.assert_array_equal(r.flags[~near] & 1, 1)
    assert r.stamp in sim['stream'].stamps


def test_invalid_markers_are_rejected_by_id_while_the_valid_sphere_counts(sim):
    sim['proc'].wait_for_output(r'marker rejected.*\b7\b', timeout=10.0)
    sim['proc'].wait_for_output(r'marker rejected.*\b8\b', timeout=10.0)

    def reported(items):
        return any({kv.key: kv.value for kv in s.values}.get('rejected_markers') == '2'
                   for i in items for s in i.msg.status if s.name.endswith('proximity_sensor_sim'))

    items = sim['diag'].wait(reported, timeout=5.0)
    status = next(s for i in reversed(items) for s in i.msg.status if s.name.endswith('proximity_sensor_sim'))
    values = {kv.key: kv.value for kv in status.values}
    assert values['obstacle_count'] == '1'
    assert float(values['min_distance']) == pytest.approx(GAP, abs=1e-4)


def test_publish_rate_is_roughly_the_configured_rate(sim):
    start = len(sim['prox'].items)
    items = sim['prox'].wait(start + 40, timeout=10.0)[start:]
    span = items[-1].t - items[0].t
    rate = (len(items) - 1) / span
    assert rate >= 0.3 * RATE, f'{rate:.1f} Hz'


def test_arrows_on_visualization_point_from_the_sensor_to_the_sphere(sim, home_points):
    _, want_v, want_f = expected_sphere_reading(home_points, sim['centre'])
    items = sim['viz'].wait(lambda it: any(len(i.msg.markers) == 17 for i in it), timeout=5.0)
    arrows = {m.id: m for m in items[-1].msg.markers if m.ns == 'proximity'}
    a = arrows[SENSOR]
    assert a.type == Marker.ARROW and a.action == Marker.ADD
    tip = np.array([a.points[1].x, a.points[1].y, a.points[1].z])
    np.testing.assert_allclose(tip, home_points[SENSOR] + want_v[SENSOR], atol=1e-6)
    assert all(arrows[i].action == Marker.DELETE for i in np.flatnonzero(want_f == 1))


def test_stopped_joint_states_flag_every_sensor_stale_within_the_timeout(sim):
    stream = sim['stream']
    stream.stop()
    t_stop = stream.last_wall

    def stale(items):
        return bool(items) and (reading_of(items[-1]).flags & 4).all()

    items = sim['prox'].wait(stale, timeout=5.0)
    first = next(i for i in items if i.t > t_stop and (reading_of(i).flags & 4).all())
    assert first.t - t_stop <= TIMEOUT + 0.5
    r = reading_of(first)
    np.testing.assert_array_equal(r.flags, 1 | 4)
    np.testing.assert_array_equal(r.distance, RANGE)
    assert not r.vector.any()
    # the stamp of the last joint state the node received (the last one or two published may still be
    # in flight on a loaded machine when the stream stops)
    assert r.stamp in stream.stamps[-3:], (r.stamp, stream.stamps[-3:])
    # no fresh-looking reading after the stale one unless a joint state newer than the one it had reached the
    # node: one published before the stop may be delivered after the node went stale on a loaded machine (a
    # fresh-clone run with a CPU hog saw it); its reading carries that newer stamp, and the node goes stale again
    later = sim['prox'].wait(len(items) + 5, timeout=5.0)[len(items):]
    fresh = [reading_of(i).stamp for i in later if not (reading_of(i).flags & 4).all()]
    assert all(s in stream.stamps and s > r.stamp for s in fresh), \
        f'fresh readings {fresh} after going stale with {r.stamp}; last published {stream.stamps[-3:]}'
    if fresh:                                   # stale again (raises when not)
        sim['prox'].wait(stale, timeout=TIMEOUT + 2.0)
    stream.start()
    sim['prox'].wait(lambda it: not (reading_of(it[-1]).flags & 4).any(), timeout=5.0)


def set_parameter(node, target, name, value):
    """``ros2 param set`` through the SetParameters service; the SetParametersResult."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    client = node.node.create_client(SetParameters, f'{target}/set_parameters')
    assert client.wait_for_service(timeout_sec=10.0)
    done = threading.Event()
    future = client.call_async(SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()]))
    future.add_done_callback(lambda _f: done.set())
    assert done.wait(10.0), 'set_parameters: no response'
    node.node.destroy_client(client)
    return future.result().results[0]


def test_runtime_frozen_sensor_list_is_checked_against_the_sensor_names(sim, model):
    bad = set_parameter(sim['node'], '/proximity_sensor_sim', 'frozen_sensors', 'nosuch, 3')
    assert not bad.successful and "'nosuch' is neither a sensor name" in bad.reason
    good = set_parameter(sim['node'], '/proximity_sensor_sim', 'frozen_sensors', model.sensor_names[SENSOR])
    assert good.successful
    out_of_range = set_parameter(sim['node'], '/proximity_sensor_sim', 'noise_std', 5.0)
    assert not out_of_range.successful and 'noise_std' in out_of_range.reason
    assert set_parameter(sim['node'], '/proximity_sensor_sim', 'frozen_sensors', '').successful


def test_nothing_is_published_before_the_first_joint_state_and_sigint_exits_0(launch_nodes, ros_node):  # noqa: F811
    # own node name and topics: the module's node and joint state stream are still running
    proc = launch_nodes(MODULE, name='proximity_fresh', params={'diagnostics_rate': 20.0},
                        remaps={'/joint_states': '/fresh/joint_states', '/proximity': '/fresh/proximity'})
    prox = ros_node.subscribe('/fresh/proximity', PointCloud2, qos=10)
    diag = ros_node.subscribe('/diagnostics', DiagnosticArray, qos=10)

    def waiting(items):
        mine = [s for i in items for s in i.msg.status if s.name == '/proximity_fresh']
        return len(mine) >= 5 and all('waiting for /joint_states' in s.message for s in mine)

    diag.wait(waiting, timeout=20.0)   # >= 0.2 s of node life: ~20 /proximity periods
    assert not prox.items
    assert proc.stop() == 0


def test_unknown_frozen_sensor_is_a_configuration_error_exit_1(launch_nodes):  # noqa: F811
    proc = launch_nodes(MODULE, params={'frozen_sensors': 'nosuch'}, expected_returncodes=(1,))
    assert proc.wait_for_exit(20.0) == 1
    assert "'nosuch' is neither a sensor name" in proc.output


def _slow_node(launch_nodes, ros_node, model, ns: str, depth: int):  # noqa: F811
    """A proximity node at rate 1 Hz on /<ns>/... topics, fed the home configuration at 50 Hz, after its
    first /proximity: (the /proximity collector, the running joint stream)."""
    remaps = {t: f'/{ns}{t}' for t in ('/joint_states', '/obstacles', '/proximity', '/proximity/links')}
    launch_nodes(MODULE, name=f'proximity_{ns}', params={'rate': 1.0}, remaps=remaps)
    prox = ros_node.subscribe(f'/{ns}/proximity', PointCloud2, qos=depth)
    ros_node.wait_for_subscribers(f'/{ns}/obstacles', 1, timeout=20.0)
    stream = JointStream(ros_node, model.q_home, topic=f'/{ns}/joint_states')
    stream.start()
    try:
        prox.wait(1, timeout=20.0)
    except BaseException:
        stream.stop()
        raise
    return prox, stream


def test_an_obstacle_change_is_published_at_once_not_at_the_next_period(launch_nodes, ros_node, model,  # noqa: F811
                                                                          home_points):
    """At rate 1 Hz, each of five changes of /obstacles (the sphere near SENSOR appears, is cleared;
    0.55-1.55 s apart at random: no phase lock to the deadlines) reaches /proximity well within the
    period: the obstacle callback publishes the change. Published only at the deadlines, each change
    would wait uniformly 0-1 s: all five within 0.2 s by chance p = 0.2^5 = 3e-4 (checked with a
    deadline-only variant: delays 0.16-0.94 s)."""
    prox, stream = _slow_node(launch_nodes, ros_node, model, 'wake', depth=10)
    try:
        sphere, _ = sphere_array(home_points)
        cleared = obstacles_to_marker_array(ObstacleSet(), Marker().header.stamp)
        ros_node.publish('/wake/obstacles', cleared, qos=LATCHED, wait_for_subscribers=1)   # matched first
        delays = []
        rng = np.random.default_rng(5)
        for k in range(5):
            present = k % 2 == 0
            time.sleep(rng.uniform(0.55, 1.55))
            start, t_pub = len(prox.items), time.monotonic()
            ros_node.publish('/wake/obstacles', sphere if present else cleared, qos=LATCHED)

            def changed(items, start=start, present=present):
                return any((reading_of(i).flags[SENSOR] == 0) == present for i in items[start:])
            items = prox.wait(changed, timeout=5.0)
            first = next(i for i in items[start:] if (reading_of(i).flags[SENSOR] == 0) == present)
            delays.append(first.t - t_pub)
    finally:
        stream.stop()
    assert max(delays) < 0.2, f'publication -> /proximity showing the change [s]: {delays}'


def test_a_burst_of_obstacle_arrays_costs_no_update_when_unchanged_and_bounded_updates_when_changing(
        launch_nodes, ros_node, model, home_points):  # noqa: F811
    """At rate 1 Hz: 300 republications of the set already applied publish nothing extra (without the
    check each array was one more /proximity); 300 arrays that each change the set (the sphere
    appears, is cleared, ...), one per millisecond, publish at most the wake budget's extra updates
    (WAKE_BURST + WAKE_RATE * T) plus the periodic ones, and the burst's last change (the sphere FAR
    out: a reading no other state gives, so no update before it counts) is out within 0.2 s (the
    budget's next token, 1 / WAKE_RATE = 50 ms; the next period is up to 1 s away). A last state
    equal to an earlier one could be out before it was sent: the node keeps only the latest array
    (depth 1), the one before may be lost."""
    from proximity_sensor_sim.proximity_node import WAKE_BURST, WAKE_RATE
    prox, stream = _slow_node(launch_nodes, ros_node, model, 'burst', depth=100)
    try:
        sphere, centre = sphere_array(home_points)
        cleared = obstacles_to_marker_array(ObstacleSet(), Marker().header.stamp)
        far = obstacles_to_marker_array(ObstacleSet([Sphere(id=3, radius=RADIUS, pose=Pose.from_orientation(
            centre + np.array([0.0, 0.0, FAR])))]), Marker().header.stamp)
        ros_node.publish('/burst/obstacles', sphere, qos=LATCHED, wait_for_subscribers=1)
        prox.wait(lambda items: any(reading_of(i).flags[SENSOR] == 0 for i in items), timeout=5.0)
        time.sleep(0.1)
        start, t0 = len(prox.items), time.monotonic()
        for _ in range(300):
            ros_node.publish('/burst/obstacles', sphere, qos=LATCHED)
        time.sleep(0.05)
        t1 = time.monotonic()
        unchanged = len(prox.items) - start
        assert unchanged <= 1 + int(t1 - t0) + 1, f'{unchanged} /proximity during {t1 - t0:.2f} s of republications'
        pub = ros_node.publisher('/burst/obstacles', MarkerArray, LATCHED)
        raw = [serialize_message(cleared), serialize_message(sphere)] * 150
        raw[-1] = serialize_message(far)        # the final state, 1 ms after the one before
        start, t0 = len(prox.items), time.monotonic()
        for k, data in enumerate(raw):          # one change per millisecond (as fault 12 sends)
            time.sleep(max(t0 + 1e-3 * k - time.monotonic(), 0.0))
            pub.publish(data)
        t1 = time.monotonic()

        def far_seen(item):
            r = reading_of(item)
            return r.flags[SENSOR] == 0 and r.distance[SENSOR] > GAP + FAR / 2
        items = prox.wait(lambda items: any(far_seen(i) for i in items[start:]), timeout=5.0)
        first = next(i for i in items[start:] if far_seen(i))
        during = sum(1 for i in items[start:] if i.t <= t1 + 1.0 / WAKE_RATE)
    finally:
        stream.stop()
    span = t1 - t0 + 1.0 / WAKE_RATE
    bound = WAKE_BURST + WAKE_RATE * span + span + 2      # extra updates + periodic ones (1 Hz) + edges
    assert during <= bound, f'{during} /proximity during a {t1 - t0:.3f} s burst of 300 changes (bound {bound:.0f})'
    assert first.t - t1 < 0.2, f'last change out after {first.t - t1:.3f} s'
