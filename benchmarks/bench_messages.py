"""The /tcp/trajectory message of the paper plan: rclpy's path against the direct CDR writer and reader.

The plan of the paper scenario (the first trajectory the planner publishes, ~400 samples) is
encoded and decoded both ways: ``trajectory_to_msg`` + ``serialize_message`` (rclpy builds and
serializes ~400 nested point objects) against ``trajectory_bytes``; ``deserialize_message`` +
``trajectory_from_msg`` against ``trajectory_from_bytes`` (boom_ros.trajectory_msgs). Both pairs make
and read the same message (tests/test_trajectory_msgs.py). The planner's lead time (0.2 s) must
cover its update, the encoding, transport and the controller's decoding.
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
from rclpy.serialization import deserialize_message, serialize_message
from trajectory_msgs.msg import MultiDOFJointTrajectory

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


if __name__ == '__main__':
    main()
