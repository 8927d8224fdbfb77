"""The fault suite's own pieces (boom_tools.faults): launch variants and the judge's figures."""
import numpy as np
import pytest
import yaml
from boom_tools.faults.graph import launch_variant
from boom_tools.faults.judge import largest_change, step_ratio
from boom_tools.launch_file import read_launch_file
from boom_tools.launcher import default_launch_file


def test_a_launch_variant_respawns_remaps_and_adds_parameters_and_still_reads(tmp_path):
    dst = launch_variant(default_launch_file(), tmp_path / 'v.launch.yaml', respawn=('planner',),
                         remaps={'drive': [('/joint_states', '/faults/joint_states_raw')]},
                         params={'drive': {'state_file': '/tmp/x.state'}})
    nodes = {n.label: n for n in read_launch_file(dst).evaluate({})}
    assert nodes['planner'].respawn and not nodes['planner'].required
    assert ('/joint_states', '/faults/joint_states_raw') in nodes['drive'].remaps
    assert any(getattr(p, 'name', '') == 'state_file' for p in nodes['drive'].params)
    assert nodes['controller'].required                      # untouched
    with pytest.raises(ValueError, match='no node'):
        launch_variant(default_launch_file(), tmp_path / 'w.yaml', respawn=('nope',))
    assert yaml.safe_load(dst.read_text())['launch']


def test_step_ratio_and_largest_change_against_hand_computed_values():
    t = np.array([0.0, 0.01, 0.02, 0.03])
    q = np.zeros((4, 12))
    q[1, 3] = 0.005                     # 0.5 m/s on joint 3
    q[2, 3] = 0.005
    q[3, 3] = 0.105                     # a 0.1 m jump in 10 ms
    vmax = np.full(12, 0.5)
    r, when = step_ratio(t[::-1], q[::-1], vmax)          # sorted by t first
    assert r == pytest.approx(0.1 / (0.5 * 0.01)) and when == 0.03
    t2 = np.array([0.0, 0.01, 2.0, 2.01])
    change, gap = largest_change(t2, q, -1.0, 3.0)
    assert gap == pytest.approx(1.99) and change == pytest.approx(0.0)


def test_zone_entry_is_the_first_sample_inside_the_distance_while_approaching():
    from boom_tools.faults.catalog import zone_entry
    t = np.arange(0.005, 3.0, 0.01)
    approaching = 0.3 - 0.1 * t                 # 0.1 m/s towards the obstacle: 0.15 m at t = 1.5 s
    still = np.full_like(t, 0.1)                # inside, standing: not a stop
    leaving = 0.1 + 0.1 * t
    c = np.stack([still, leaving, approaching], axis=1)
    assert zone_entry(t, c, 0.15, 0.005) == pytest.approx(1.505, abs=1e-9)   # first sample past 1.5 s
    assert np.isnan(zone_entry(t, c[:, :2], 0.15, 0.005))
    slow = 0.16 - 0.009 * t                     # approaching slower than 2 x 0.005 m/s
    assert np.isnan(zone_entry(t, slow[:, None], 0.15, 0.005))


def test_the_sphere_ahead_is_on_the_line_of_motion_just_inside_the_stop_zone():
    from boom_core.robot.kinematics import Kinematics
    from boom_core.robot.model import load_model
    from boom_core.world.distances import capsule_clearance
    from boom_core.world.obstacles import ObstacleSet, Pose, Sphere
    from boom_tools.faults.catalog import sphere_ahead
    model = load_model()
    q, qd = np.array(model.q_home), np.zeros(12)
    assert sphere_ahead(model, q, qd, 0.3, 0.15, 0.3) is None              # not moving
    qd[6] = 0.02                                                          # the slew
    centre, speed = sphere_ahead(model, q, qd, 0.3, 0.15, 0.3)
    kin = Kinematics(model)
    kin.update(q)
    v = kin.jacobian_tcp()[:3] @ qd
    assert speed == pytest.approx(np.linalg.norm(v))
    along = centre - kin.tcp_position()
    np.testing.assert_allclose(along / np.linalg.norm(along), v / speed, atol=1e-9)
    c = capsule_clearance(*kin.link_capsules(), ObstacleSet([Sphere(id=1, pose=Pose(centre), radius=0.3)])).minimum
    target = 0.15 + 0.3 * speed - 0.02
    assert target <= c <= target + 0.004


def test_the_sphere_ahead_with_a_lead_is_the_one_for_the_state_extrapolated_by_it():
    from boom_core.robot.model import load_model
    from boom_tools.faults.catalog import sphere_ahead
    model = load_model()
    q, qd = np.array(model.q_home), np.zeros(12)
    qd[6] = 0.02
    here, _ = sphere_ahead(model, q, qd, 0.3, 0.15, 0.3)
    later, speed = sphere_ahead(model, q, qd, 0.3, 0.15, 0.3, lead=2.0)
    ahead, speed_ahead = sphere_ahead(model, q + 2.0 * qd, qd, 0.3, 0.15, 0.3)
    np.testing.assert_allclose(later, ahead, atol=1e-12)
    assert speed == speed_ahead
    assert np.linalg.norm(later - here) > 0.5 * 2.0 * speed      # it moved along with the boom


def test_missing_counts_the_reference_stamps_in_the_window_that_the_other_recording_lacks():
    from boom_tools.faults.catalog import _missing
    ref = {int(k * 1e9): 0 for k in (1.0, 2.0, 3.0, 4.0, 5.0)}
    got = {int(k * 1e9): 7 for k in (1.0, 3.0, 5.0, 6.0)}        # log times differ: not compared
    assert _missing(ref, got, 1.0, 5.0) == (2, 5)               # 2 s and 4 s lacking
    assert _missing(ref, got, 2.5, 3.5) == (0, 1)
    assert _missing(ref, {}, 4.5, 4.9) == (0, 0)
