"""rclpy's message path against the direct CDR writers: the /tcp/trajectory of the paper plan and the
proximity node's /visualization MarkerArray.

The plan of the paper scenario (the first trajectory the planner publishes, ~400 samples) is
encoded and decoded both ways: ``trajectory_to_msg`` + ``serialize_message`` (rclpy builds and
serializes ~400 nested point objects) against ``trajectory_bytes``; ``deserialize_message`` +
``trajectory_from_msg`` against ``trajectory_from_bytes`` (boom_ros.trajectory_msgs). Both pairs make
and read the same message (tests/test_trajectory_msgs.py). The planner's lead time (0.2 s) must
cover its update, the encoding, transport and the controller's decoding.
The proximity node's markers of one reading of the boom's 16 sensors at the paper start (sphere list
+ 16 arrows) are built field by field with rclpy and serialized, against
``proximity_sensor_sim.markers.proximity_markers`` (boom_ros.marker_cdr); the same message.
The /proximity reading of the same start as it arrives (serialized by ``proximity_bytes``, the
payload padded to 4 bytes as Fast DDS delivers it) is decoded by ``proximity_from_bytes`` and by
rclpy's ``deserialize_message`` + ``proximity_from_msg``; a /drive/command (with effort) is encoded
by ``command_bytes`` and by ``command_to_msg`` + ``serialize_message``. The /obstacles arrays of the
paper scenario at its start and of one sphere (bench_obstacle_latency's) are read by rclpy's
``deserialize_message`` and by ``boom_ros.marker_cdr.read_marker_array`` (the proximity node's
path), each also with ``apply_marker_array`` (the same obstacles either way, checked here).
Run: .venv/bin/python benchmarks/bench_messages.py
"""
import numpy as np
from benchutil import machine_line, report, time_calls
from boom_core.planning.planner import Planner, initial_band_from_joint_line
from boom_core.robot.kinematics import Kinematics
from boom_core.robot.model import load_model
from boom_core.simulation.lockstep import SimConfig, default_sim_setup, goal_pose
from boom_core.world.obstacles import Pose
from boom_core.world.scenario import load_scenario, obstacles_at
from boom_ros.trajectory_msgs import trajectory_bytes, trajectory_from_bytes, trajectory_from_msg, trajectory_to_msg
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point
from proximity_sensor_sim.markers import distance_colours, proximity_markers
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import ColorRGBA
from trajectory_msgs.msg import MultiDOFJointTrajectory
from visualization_msgs.msg import Marker, MarkerArray

REPEATS = 100


def paper_plan():
    """The first trajectory the planner publishes on the paper scenario (20 Hz updates from t = 0)."""
    model = load_model()
    scenario = load_scenario('paper', model)
    kin = Kinematics(model)
    planner = Planner(model, default_sim_setup(model)['planner_params'], allowed=scenario.allowed_contacts)
    goal_p, goal_r = goal_pose(model, scenario, kin)
    kin.update(scenario.q_start)
    nodes = initial_band_from_joint_line(model, scenario.q_start, scenario.q_goal,
                                         SimConfig.from_nodes().joint_line_nodes)
    planner.set_task(Pose(kin.tcp_position(), kin.tcp_rotation()), Pose(goal_p, goal_r), nodes,
                     seeds=[scenario.q_start, scenario.q_goal])
    for k in range(200):
        update = planner.update(0.05 * k, obstacles_at(scenario, 0.05 * k))
        if update.trajectory is not None:
            return update.trajectory
    raise RuntimeError('the planner published no trajectory in 10 s')


def paper_reading():
    """Sensor points and distances of the paper scenario's start (its obstacles at t = 0)."""
    from boom_core.world.proximity import ProximityWorld
    model = load_model()
    scenario = load_scenario('paper', model)
    kin = Kinematics(model)
    kin.update(scenario.q_start)
    world = ProximityWorld(obstacles_at(scenario, 0.0), allowed=scenario.allowed_contacts,
                           sensor_links=[s.link for s in model.sensors])
    points = kin.sensor_points()
    return points, world.sensor_distances(points, 5.0)


def rclpy_proximity_markers(points, sd, stamp, sensing_range, lifetime=0.5):
    """The same MarkerArray as ``proximity_markers``, built with rclpy message objects."""
    life = Duration(sec=int(lifetime), nanosec=round((lifetime % 1.0) * 1e9))
    colours = distance_colours(sd.distance, sensing_range).tolist()
    hidden = (sd.flags & 5) != 0                # NO_OBSTACLE_IN_RANGE | STALE_STATE
    sensors = Marker(ns='proximity_sensors', id=0, type=Marker.SPHERE_LIST, action=Marker.ADD, lifetime=life)
    sensors.header.stamp, sensors.header.frame_id = stamp, 'world'
    sensors.scale.x = sensors.scale.y = sensors.scale.z = 0.12
    sensors.color = ColorRGBA(r=0.2, g=0.4, b=1.0, a=0.9)
    sensors.points = [Point(x=p[0], y=p[1], z=p[2]) for p in points.tolist()]
    sensors.colors = [ColorRGBA(r=c[0], g=c[1], b=c[2], a=c[3]) for c in colours]
    out = [sensors]
    for i, p in enumerate(points.tolist()):
        m = Marker(ns='proximity', id=i, lifetime=life)
        m.header.stamp, m.header.frame_id = stamp, 'world'
        if hidden[i]:
            m.action = Marker.DELETE
        else:
            tip = (points[i] + sd.vector[i]).tolist()
            m.points = [Point(x=p[0], y=p[1], z=p[2]), Point(x=tip[0], y=tip[1], z=tip[2])]
            m.scale.x, m.scale.y, m.scale.z = 0.03, 0.07, 0.10
            c = colours[i]
            m.color = ColorRGBA(r=c[0], g=c[1], b=c[2], a=c[3])
        out.append(m)
    return MarkerArray(markers=out)


def main():
    print(machine_line())
    traj = paper_plan()
    data = trajectory_bytes(traj)
    assert deserialize_message(data, MultiDOFJointTrajectory) == deserialize_message(
        serialize_message(trajectory_to_msg(traj)), MultiDOFJointTrajectory)
    print(f'paper plan: {traj.n} samples, {len(data)} bytes')
    report('encode: trajectory_to_msg + serialize_message',
           time_calls(lambda: serialize_message(trajectory_to_msg(traj)), REPEATS, 5))
    report('encode: trajectory_bytes', time_calls(lambda: trajectory_bytes(traj), REPEATS, 5))
    report('decode: deserialize_message + trajectory_from_msg',
           time_calls(lambda: trajectory_from_msg(deserialize_message(data, MultiDOFJointTrajectory)), REPEATS, 5))
    report('decode: trajectory_from_bytes', time_calls(lambda: trajectory_from_bytes(data), REPEATS, 5))
    assert np.array_equal(trajectory_from_bytes(data).positions, traj.positions)

    points, sd = paper_reading()
    stamp = Time(sec=12, nanosec=345)
    direct = proximity_markers(points, sd, stamp, 5.0)
    reference = serialize_message(rclpy_proximity_markers(points, sd, stamp, 5.0))   # colours float32 on the wire
    assert deserialize_message(direct, MarkerArray) == deserialize_message(reference, MarkerArray)
    print(f'proximity markers: {len(deserialize_message(direct, MarkerArray).markers)} markers, {len(direct)} bytes')
    report('markers: rclpy objects + serialize_message',
           time_calls(lambda: serialize_message(rclpy_proximity_markers(points, sd, stamp, 5.0)), REPEATS, 5))
    report('markers: proximity_markers (MarkerArrayWriter)',
           time_calls(lambda: proximity_markers(points, sd, stamp, 5.0), REPEATS, 5))

    from boom_ros.joint_msgs import command_bytes, command_to_msg
    from boom_ros.proximity_msgs import proximity_bytes, proximity_from_bytes, proximity_from_msg
    from sensor_msgs.msg import PointCloud2
    wire = proximity_bytes(12.5, points, sd)
    wire += b'\x00' * (-len(wire) % 4)
    print(f'/proximity reading: {len(points)} sensors, {len(wire)} bytes as received')
    report('proximity decode: deserialize_message + proximity_from_msg',
           time_calls(lambda: proximity_from_msg(deserialize_message(wire, PointCloud2), len(points)), REPEATS, 5))
    report('proximity decode: proximity_from_bytes',
           time_calls(lambda: proximity_from_bytes(wire, len(points)), REPEATS, 5))
    q, qd, qdd, effort = np.random.default_rng(1).normal(size=(4, 12))
    assert deserialize_message(command_bytes(12.5, q, qd, qdd, effort), type(command_to_msg(0.0, q, qd, qdd))) == \
        command_to_msg(12.5, q, qd, qdd, effort=effort)
    report('command encode: command_to_msg + serialize_message',
           time_calls(lambda: serialize_message(command_to_msg(12.5, q, qd, qdd, effort=effort)), REPEATS, 5))
    report('command encode: command_bytes', time_calls(lambda: command_bytes(12.5, q, qd, qdd, effort), REPEATS, 5))

    from boom_core.world.obstacles import ObstacleSet, Sphere
    from boom_ros.marker_cdr import read_marker_array
    from boom_ros.obstacle_msgs import apply_marker_array, obstacles_to_marker_array
    scenario = load_scenario('paper', load_model())
    arrays = {'paper start': obstacles_to_marker_array(obstacles_at(scenario, 0.0), stamp),
              'one sphere': obstacles_to_marker_array([Sphere(id=1, radius=0.3, pose=Pose.from_orientation(
                  [5.0, 1.0, 4.0]))], stamp)}
    for name, msg in arrays.items():
        raw = serialize_message(msg)
        raw += b'\x00' * (-len(raw) % 4)
        direct, ref = apply_marker_array(ObstacleSet(), read_marker_array(raw)), \
            apply_marker_array(ObstacleSet(), deserialize_message(raw, MarkerArray))
        assert [repr(o) for o in direct[0]] == [repr(o) for o in ref[0]] and direct[1] == ref[1]
        print(f'/obstacles {name}: {len(msg.markers)} markers, {len(raw)} bytes as received')
        report(f'obstacles ({name}) decode: deserialize_message',
               time_calls(lambda raw=raw: deserialize_message(raw, MarkerArray), REPEATS, 5))
        report(f'obstacles ({name}) decode: read_marker_array', time_calls(lambda raw=raw: read_marker_array(raw), REPEATS, 5))
        report(f'obstacles ({name}) decode + apply: rclpy',
               time_calls(lambda raw=raw: apply_marker_array(ObstacleSet(), deserialize_message(raw, MarkerArray)), REPEATS, 5))
        report(f'obstacles ({name}) decode + apply: read_marker_array',
               time_calls(lambda raw=raw: apply_marker_array(ObstacleSet(), read_marker_array(raw)), REPEATS, 5))


if __name__ == '__main__':
    main()
