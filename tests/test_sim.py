"""The lockstep closed loop (boom_core.simulation.lockstep) on every scenario: the acceptance figures of the issue.

The whole stack runs as the nodes run it (same functions, params files and rates) but on one
simulated clock: planner, proximity sensors, controller with its inverse dynamics, the dynamic
hydraulic drive (the default plant), with 0 and 500 kg at the tool. The figures are computed
by boom_core.simulation.metrics from the run log - the same code that judges a recording of the real graph.
"""
import numpy as np
import pytest

from boom_core.simulation.metrics import summarize
from boom_core.world.scenario import list_scenarios, load_scenario
from boom_core.simulation.lockstep import default_sim_setup, goal_pose, run_scenario
from boom_core.robot.kinematics import Kinematics
from boom_core.geometry.orientation import log_so3
from boom_core.planning.planner import initial_band_from_joint_line
from boom_core.robot.model import Payload


_RUNS = {}
#: payloads [kg] at the tool every scenario runs with (the drive's truth = the controller's estimate)
PAYLOADS = (0.0, 500.0)


def run(model, name, mass=0.0):
    """Run a scenario with ``mass`` [kg] at the tool once per test session: (scenario, result, summary)."""
    if (name, mass) not in _RUNS:
        scenario = load_scenario(name, model)
        result = run_scenario(model, scenario, **default_sim_setup(model), payload=Payload(mass, model.tcp_offset))
        gp, gr = goal_pose(model, scenario, Kinematics(model))
        _RUNS[name, mass] = (scenario, result, summarize(model, result.log, gp, gr, scenario.safety_margin,
                                                         allowed_contacts=scenario.allowed_contacts))
        print(f'{name} {mass:g} kg: {_RUNS[name, mass][2]} (wall {result.wall_time_s:.1f} s)')   # the figures, with -rA
    return _RUNS[name, mass]


def test_the_default_plant_is_the_dynamic_one(model):
    assert default_sim_setup(model)['plant'].kind == 'dynamic'


def test_paper_scenario_meets_the_acceptance_figures_with_500_kg(model):
    """The acceptance figures at the rated payload (measured: RMS 2.7 mm, max 18.4 mm, 0.39 deg;
    with 0 kg the drives' gains, designed for 500 kg, damp less: max 16.0 mm, duration ratio 1.052, not asserted)."""
    scenario, result, s = run(model, 'paper', 500.0)
    assert s.collision_samples == 0 and s.min_boom_clearance_m >= scenario.safety_margin, s
    assert s.goal_reached and s.final_position_error_m <= 1e-3 and s.final_orientation_error_deg <= 0.1, s
    assert s.tracking_rms_m <= 5e-3 and s.tracking_max_m <= 20e-3, s
    assert s.orientation_tracking_max_deg <= 0.5, s
    assert s.duration_ratio <= 1.05, s


def test_paper_with_500_kg_and_a_20_percent_low_payload_estimate_reaches_the_goal(model):
    """The controller's feedforward for 400 kg while the boom carries 500 kg: the drives' position
    integral removes the offset e = k_f dF / k_p the force loops would hold (without it the boom
    stopped 13.6 mm / 0.12 deg short of the goal; measured now 0.13 mm, RMS 4.2 mm, max 32.3 mm)."""
    scenario = load_scenario('paper', model)
    result = run_scenario(model, scenario, **default_sim_setup(model), payload=Payload(500.0, model.tcp_offset),
                          payload_estimate=Payload(400.0, model.tcp_offset))
    gp, gr = goal_pose(model, scenario, Kinematics(model))
    s = summarize(model, result.log, gp, gr, scenario.safety_margin)
    print(f'paper 500 kg, estimate 400 kg: {s}')
    assert s.collision_samples == 0 and s.min_boom_clearance_m >= scenario.safety_margin, s
    assert s.goal_reached and s.final_position_error_m <= 1e-3 and s.final_orientation_error_deg <= 0.1, s
    assert s.tracking_rms_m <= 10e-3, s


def test_paper_scenario_deforms_the_band_around_obstacle_2_and_turns_the_tool_by_the_geodesic(model):
    """The joint-space path runs through obstacle 2; the executed TCP path keeps about d0 from it."""
    scenario, result, s = run(model, 'paper')
    log = result.log
    sphere2 = scenario.obstacles.get(2)
    d0 = default_sim_setup(model)['planner_params'].d0

    def clearance(points):
        return np.min(np.linalg.norm(np.asarray(points) - sphere2.pose.position, axis=1)) - sphere2.radius

    assert clearance(initial_band_from_joint_line(model, scenario.q_start, scenario.q_goal, 50)) < 0.0
    assert clearance([p for _, p, _ in log.setpoints]) >= d0 - 0.1
    assert len(log.obstacles) > 2                                 # obstacle 1 moved during the run
    kin = Kinematics(model)
    kin.update(scenario.q_start)
    r0 = kin.tcp_rotation()
    kin.update(scenario.q_goal)
    assert np.degrees(np.linalg.norm(log_so3(r0.T @ kin.tcp_rotation()))) > 120.0
    # the executed orientation stays on the geodesic: its rotation axis relative to the start is fixed
    axes = [log_so3(r0.T @ r) for _, _, r in log.setpoints]
    axes = np.array([a / np.linalg.norm(a) for a in axes if np.linalg.norm(a) > 0.1])
    assert np.max(np.linalg.norm(axes - axes[-1], axis=1)) < 1e-3


@pytest.mark.parametrize('mass', PAYLOADS)
@pytest.mark.parametrize('name', [n for n in list_scenarios() if n != 'teleop_demo'])
def test_every_scenario_is_collision_free_and_ends_as_expected(model, name, mass):
    """teleop_demo has no task (an obstacle and joystick timeline for the teleop tests)."""
    scenario, result, s = run(model, name, mass)
    assert s.collision_samples == 0 and s.min_boom_clearance_m >= scenario.safety_margin, s
    assert s.final_tcp_speed_mps < 5e-3, s                        # at rest at the end
    assert s.goal_reached == scenario.reach_goal, s
    if scenario.reach_goal:
        assert s.final_position_error_m <= 1e-3 and s.final_orientation_error_deg <= 0.1, s
    planner = [text for _, src, text in result.log.statuses if src == 'planner']
    if scenario.planner_status:
        assert planner and planner[-1].startswith(f'{scenario.planner_status}: '), planner[-1:]
    # the planner never keeps a trajectory it knows to conflict (issue 15, item 3): what it keeps while
    # BLOCKED is a stop, or a goal trajectory clear for the conflict horizon
    kept = [text for text in planner if text.startswith('BLOCKED') and 'kept' in text]
    assert all('stop trajectory kept' in text or '(clear for the next' in text for text in kept), set(kept)


def _planner_statuses(result):
    return [text for _, src, text in result.log.statuses if src == 'planner']


def _tcp_path(model, result):
    kin = Kinematics(model)
    t, q, _ = result.log.arrays()
    pos, rot = [], []
    for qi in q:
        kin.update(qi)
        pos.append(kin.tcp_position())
        rot.append(kin.tcp_rotation())
    return t, q, np.array(pos), np.array(rot)


def test_a_goal_inside_an_obstacle_is_blocked_not_unreachable(model):
    scenario, result, s = run(model, 'goal_in_obstacle')
    last = _planner_statuses(result)[-1]
    assert last.startswith('BLOCKED: goal inside obstacle id 1') and 'stopping' in last, last


def test_a_goal_beyond_reach_is_unreachable_before_any_motion_and_the_boom_never_moves(model):
    scenario, result, s = run(model, 'unreachable_goal')
    planner = _planner_statuses(result)
    assert planner and all(text.startswith('UNREACHABLE: goal unreachable: ') for text in planner), set(planner)
    assert 'beyond the reach of 27.64 m' in planner[0]
    assert not result.log.trajectories and s.trajectories_received == 0
    _, q, _, _ = _tcp_path(model, result)
    assert np.abs(q - scenario.q_start).max() < 1e-3      # the dynamic plant settles on its oil by ~3e-5


def test_a_half_turn_in_place_is_one_rotation_about_the_rule_axis_with_the_tcp_still(model):
    scenario, result, s = run(model, 'rotate_in_place')
    assert s.goal_reached and s.final_orientation_error_deg <= 0.1, s
    _, _, pos, _ = _tcp_path(model, result)
    assert np.linalg.norm(pos - pos[0], axis=1).max() <= 5e-3            # the TCP stays where it is
    assert s.orientation_tracking_max_deg <= 0.5 and s.duration_ratio <= 1.05, s
    kin = Kinematics(model)
    kin.update(scenario.q_start)
    r0 = kin.tcp_rotation()
    # the setpoints turn about one world axis: the tool axis (the start frame's x), with its largest
    # world component positive (the rule at pi), by pi in total
    tool_axis = r0[:, 0] if r0[np.argmax(np.abs(r0[:, 0])), 0] > 0 else -r0[:, 0]
    rel = np.array([log_so3(r @ r0.T) for _, _, r in result.log.setpoints])
    ang = np.linalg.norm(rel, axis=1)
    inner = (ang > 0.1) & (ang < np.pi - 0.1)
    np.testing.assert_allclose(rel[inner] / ang[inner, None], np.broadcast_to(tool_axis, rel[inner].shape),
                               atol=1e-6)
    assert ang.max() == pytest.approx(np.pi, abs=1e-6)


def test_holding_the_start_pose_while_a_sphere_descends_onto_the_boom_the_self_motion_dodges(model):
    scenario, result, s = run(model, 'hold_dodge')
    assert scenario.hold and s.collision_samples == 0, s
    _, q, pos, rot = _tcp_path(model, result)
    p0, r0 = pos[0], rot[0]
    # the TCP holds (measured on the dynamic plant at 0 kg: 20.3 mm while the self-motion dodges at
    # full speed, 0.1 deg; bound 25 mm, 0.5 deg) ...
    assert np.linalg.norm(pos - p0, axis=1).max() <= 25e-3
    assert max(np.degrees(np.linalg.norm(log_so3(r0.T @ r))) for r in rot) <= 0.5
    # the metrics judge a hold over the whole run
    assert s.tracking_max_m <= 25e-3 and s.orientation_tracking_max_deg <= 0.5, s
    # ... while the boom moves away: the sphere ends closer to where arm3 started than to arm3 now
    from boom_core.world.distances import capsule_clearance
    world = result.log.obstacles[-1][1]
    kin = Kinematics(model)
    kin.update(scenario.q_start)
    unmoved = capsule_clearance(*kin.link_capsules(), world).minimum
    kin.update(q[-1])
    moved = capsule_clearance(*kin.link_capsules(), world).minimum
    assert unmoved < scenario.safety_margin + 0.2 and moved >= unmoved + 0.3, (unmoved, moved)
    assert np.abs(q[-1] - scenario.q_start).max() > 0.05


def test_a_wall_across_the_path_stops_the_boom_before_it_with_the_status_saying_so(model):
    scenario, result, s = run(model, 'stop_before_obstacle')
    planner = _planner_statuses(result)
    blocked = [text for text in planner if text.startswith('BLOCKED')]
    assert blocked and all('stopping' in text or 'holding' in text for text in blocked), set(blocked)
    assert s.final_tcp_speed_mps < 1e-3 and s.collision_samples == 0, s
    # the TCP setpoints keep the planner's margin from the wall from when it stands on the path on
    from boom_core.world.distances import pack_obstacles, point_distances
    margin = default_sim_setup(model)['planner_params'].safety_margin
    wall = result.log.obstacles[-1][1]
    t_wall = result.log.obstacles[-1][0]
    sp = np.array([p for t, p, _ in result.log.setpoints if t >= t_wall])
    d = point_distances(sp, wall)[0]
    ids = list(pack_obstacles(wall).ids)
    assert d[:, ids.index(8)].min() >= margin - 1e-3
    _, _, pos, _ = _tcp_path(model, result)
    assert pos[-1][1] < 2.0 - 0.3 - margin         # stopped on the near side of the wall (y = 1.7)


def test_the_lockstep_run_is_deterministic(model):
    scenario = load_scenario('power_line', model)
    setup = default_sim_setup(model)
    a = run_scenario(model, scenario, **setup, duration=3.0).log
    b = run_scenario(model, scenario, **setup, duration=3.0).log
    np.testing.assert_array_equal(np.array(a.q), np.array(b.q))
