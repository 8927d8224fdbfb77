"""The acceptance figures of every scenario in the lockstep simulation, and its speed.

Run: .venv/bin/python benchmarks/bench_closed_loop.py [scenario ...]
(default: every scenario of config/scenarios except teleop_demo). Prints one row per scenario:
goal reached, final errors, min boom clearance, tracking RMS/max, orientation max, duration
against the time-optimal duration, and simulated seconds per wall second.
"""
import sys

from benchutil import machine_line

from boom_core.robot.kinematics import Kinematics
from boom_core.simulation.metrics import summarize
from boom_core.robot.model import load_model
from boom_core.world.scenario import list_scenarios, load_scenario
from boom_core.simulation.lockstep import default_sim_setup, goal_pose, run_scenario


def main(names):
    model = load_model()
    setup = default_sim_setup(model)
    names = names or [n for n in list_scenarios() if n != 'teleop_demo']
    print(machine_line())
    print(f'{"scenario":<18s} {"goal":>5s} {"pos err":>9s} {"ang err":>9s} {"min clr":>8s} {"track RMS":>10s} '
          f'{"track max":>10s} {"ori max":>8s} {"duration":>9s} {"optimal":>8s} {"ratio":>6s} {"x real":>7s}')
    for name in names:
        scenario = load_scenario(name, model)
        result = run_scenario(model, scenario, **setup)
        gp, gr = goal_pose(model, scenario, Kinematics(model))
        s = summarize(model, result.log, gp, gr, scenario.safety_margin, allowed_contacts=scenario.allowed_contacts)
        print(f'{name:<18s} {str(s.goal_reached):>5s} {1e3 * s.final_position_error_m:7.3f}mm '
              f'{s.final_orientation_error_deg:7.4f}dg {s.min_boom_clearance_m:7.3f}m {1e3 * s.tracking_rms_m:8.2f}mm '
              f'{1e3 * s.tracking_max_m:8.2f}mm {s.orientation_tracking_max_deg:6.3f}dg {s.duration_s:8.2f}s '
              f'{s.optimal_duration_s:7.2f}s {s.duration_ratio:6.3f} {result.simulated_s / result.wall_time_s:6.2f}x',
              flush=True)


if __name__ == '__main__':
    main(sys.argv[1:])
