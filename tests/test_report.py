"""`boom report` on a recording: summary figures and the PNG of Fig. 6-8."""
import json
import pathlib

import pytest

from boom_tools import report

SAMPLE = pathlib.Path(__file__).resolve().parents[1] / 'bags' / 'sample_paper_12s.mcap'


@pytest.mark.parametrize('stem, name', [('paper_20261214_140402', 'paper'), ('sample_paper_12s', 'paper'),
                                        ('x_unreachable_goal_1', 'unreachable_goal'),
                                        ('tree_facade_run', 'tree_facade')])
def test_the_scenario_is_found_in_the_file_name(stem, name):
    assert report.scenario_from_file_name(pathlib.Path(f'{stem}.mcap')) == name


def test_a_file_name_without_a_scenario_asks_for_one():
    with pytest.raises(SystemExit, match='--scenario'):
        report.scenario_from_file_name(pathlib.Path('recording.mcap'))


def test_report_of_the_sample_recording_writes_the_figure_and_the_summary(tmp_path, capsys):
    png, js = tmp_path / 'r.png', tmp_path / 'r.json'
    assert report.main([str(SAMPLE), '-o', str(png), '--json', str(js)]) == 0
    assert png.stat().st_size > 50_000 and png.read_bytes()[:4] == b'\x89PNG'
    summary = json.loads(js.read_text())
    assert summary['scenario'] == 'paper' and summary['collision_samples'] == 0
    assert summary['trajectories_received'] >= 1 and summary['tracking_max_m'] < 0.1
    out = capsys.readouterr().out
    assert 'min boom clearance' in out and 'TCP tracking' in out


def test_physically_impossible_joint_states_are_skipped_counted_and_the_rest_is_kept(tmp_path):
    """A foreign node's finite 1e6 m strokes between the drive's states: skipped (not in the figures'
    data), counted per topic; every real state is kept."""
    from collections import Counter

    import numpy as np
    from boom_core.robot.model import load_model
    from boom_ros.joint_msgs import joint_state_bytes
    from boom_tools.recorder import McapSink
    from boom_tools.report import read_mcap

    model = load_model()
    sink = McapSink(tmp_path / 'foreign.mcap')
    cid = sink.add_channel('/joint_states', 'sensor_msgs/msg/JointState')
    q = np.array(model.q_home)
    for k in range(20):
        t = 1.0 + 0.004 * k
        sink.write(cid, joint_state_bytes(t, q, np.zeros(12)), int(t * 1e9), int(t * 1e9))
        if k % 5 == 2:
            bad = q.copy()
            bad[0] = 1e6
            sink.write(cid, joint_state_bytes(t + 0.001, bad, np.zeros(12)), int((t + 0.001) * 1e9), 0)
    sink.close()
    skipped = Counter()
    log = read_mcap(tmp_path / 'foreign.mcap', 'paper', model, skipped)
    assert skipped == {'/joint_states': 4}
    assert len(log.t_state) == 20 and np.max(np.abs(np.array(log.q))) < 10.0


def test_the_run_ends_with_the_controllers_last_command_and_the_shutdown_is_left_out(tmp_path):
    """Joint states recorded after the last /drive/command (the drive extrapolates, brakes and holds
    while the graph shuts down) are not judged; the ones before it all are."""
    import numpy as np
    from boom_core.robot.model import load_model
    from boom_ros.joint_msgs import command_to_msg, joint_state_bytes
    from boom_tools.recorder import McapSink
    from boom_tools.report import read_mcap
    from rclpy.serialization import serialize_message

    model = load_model()
    sink = McapSink(tmp_path / 'shutdown.mcap')
    js = sink.add_channel('/joint_states', 'sensor_msgs/msg/JointState')
    cmd = sink.add_channel('/drive/command', 'trajectory_msgs/msg/JointTrajectory')
    q, z = np.array(model.q_home), np.zeros(12)
    for k in range(30):
        t = 1.0 + 0.01 * k
        moving = np.full(12, 0.01) if k >= 20 else z          # the brake after the last command
        sink.write(js, joint_state_bytes(t, q, moving), int(t * 1e9), int(t * 1e9))
        if k < 20:
            data = serialize_message(command_to_msg(t, q, z, z))
            sink.write(cmd, data, int((t + 0.002) * 1e9), int((t + 0.002) * 1e9))
    sink.close()
    log = read_mcap(tmp_path / 'shutdown.mcap', 'paper', model)
    t, _, qd = log.arrays()
    assert len(t) == 20 and t[-1] <= 1.0 + 0.01 * 19 + 1e-9
    assert not np.any(qd)


def test_the_drive_panels_show_the_recorded_pressures_and_forces_next_to_the_tracking_error(tmp_path):
    """/joint_states effort and /drive/pressures (the dynamic plant) are read into the log's drive
    samples, each pressure message paired with the joint state before it, and drawn in bar / kN."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np
    from boom_core.robot.model import load_model
    from boom_ros.joint_msgs import joint_state_bytes
    from boom_tools.recorder import McapSink
    from boom_tools.report import draw_drive, read_mcap
    from hydraulic_drive_sim.drive_node import pressures_to_msg
    from rclpy.serialization import serialize_message

    model = load_model()
    sink = McapSink(tmp_path / 'drive.mcap')
    js = sink.add_channel('/joint_states', 'sensor_msgs/msg/JointState')
    pc = sink.add_channel('/drive/pressures', 'std_msgs/msg/Float64MultiArray')
    q = np.array(model.q_home)
    rng = np.random.default_rng(1)
    truth = []
    for k in range(25):
        t = 1.0 + 0.004 * k
        effort = rng.uniform(-1e6, 1e6, 12)
        pressures = rng.uniform(1e5, 3e7, (12, 2))
        sink.write(js, joint_state_bytes(t, q, np.zeros(12), effort=effort), int(t * 1e9), int(t * 1e9))
        if k != 7:                                      # one pressure message lost
            sink.write(pc, serialize_message(pressures_to_msg(pressures)), int((t + 1e-4) * 1e9), 0)
        truth.append((t, effort, None if k == 7 else pressures))
    sink.close()
    log = read_mcap(tmp_path / 'drive.mcap', 'paper', model)
    assert len(log.drive) == 25
    for (t, effort, pressures), (lt, le, lp) in zip(truth, log.drive):
        assert lt == pytest.approx(t, abs=1e-9)
        np.testing.assert_allclose(le, effort)
        assert (lp is None) if pressures is None else np.allclose(lp, pressures)
    fig = plt.figure()
    ax_p, ax_f = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    t_err = np.array([t for t, _, _ in truth]) - 1.0
    draw_drive(ax_p, ax_f, log, 1.0, t_err, np.full(25, 3.0))
    lines = ax_p.get_lines()
    assert len(lines) == 24                              # 12 actuators x 2 chambers
    np.testing.assert_allclose(lines[2].get_ydata(), [p[1, 0] * 1e-5 for _, _, p in truth if p is not None])
    np.testing.assert_allclose(ax_f.get_lines()[11].get_ydata(), [e[11] * 1e-3 for _, e, _ in truth])
    twins = [a for a in fig.axes if a not in (ax_p, ax_f)]
    assert len(twins) == 2 and all(np.allclose(a.get_lines()[0].get_ydata(), 3.0) for a in twins)
    plt.close(fig)
