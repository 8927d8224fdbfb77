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
        _RUNS[name, mass] = (scenario, result, summarize(model, result.log, gp, gr, scenario.safety_margin))
        print(f'{name} {mass:g} kg: {_RUNS[name, mass][2]} (wall {result.wall_time_s:.1f} s)')   # the figures, with -rA
    return _RUNS[name, mass]


def test_the_default_plant_is_the_dynamic_one(model):
    assert default_sim_setup(model)['plant'].kind == 'dynamic'


def test_paper_scenario_meets_the_acceptance_figures_with_500_kg(model):
    """The acceptance figures at the rated payload (measured: RMS 2.7 mm, max 15.7 mm, 0.43 deg;
    with 0 kg the drives' gains, designed for 500 kg, damp less: max 19.6 mm, not asserted)."""
    scenario, result, s = run(model, 'paper', 500.0)
    assert s.collision_samples == 0 and s.min_boom_clearance_m >= scenario.safety_margin, s
    assert s.goal_reached and s.final_position_error_m <= 1e-3 and s.final_orientation_error_deg <= 0.1, s
    assert s.tracking_rms_m <= 5e-3 and s.tracking_max_m <= 20e-3, s
    assert s.orientation_tracking_max_deg <= 0.5, s
    assert s.duration_ratio <= 1.05, s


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
    if not scenario.reach_goal:
        planner = [text for _, src, text in result.log.statuses if src == 'planner']
        assert planner and planner[-1].startswith('BLOCKED') and 'goal inside obstacle' in planner[-1]


def test_the_lockstep_run_is_deterministic(model):
    scenario = load_scenario('power_line', model)
    setup = default_sim_setup(model)
    a = run_scenario(model, scenario, **setup, duration=3.0).log
    b = run_scenario(model, scenario, **setup, duration=3.0).log
    np.testing.assert_array_equal(np.array(a.q), np.array(b.q))
