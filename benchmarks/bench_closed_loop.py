"""The acceptance figures of every scenario in the lockstep simulation, and its speed.

Run: .venv/bin/python benchmarks/bench_closed_loop.py [--plant dynamic|kinematic] [--payload KG] [--estimate KG]
[--no-feedforward] [--kp KP --kd KD] [scenario ...]
(default: the drive's default plant, the scenario's / description's payload, every scenario of
config/scenarios except teleop_demo; the controller's estimate = the payload; ``--kp``/``--kd``: one TCP
PD gain for all six axes instead of the controller's). Prints one row per scenario:
goal reached, final errors, min boom clearance, tracking RMS/max, orientation max, duration
against the time-optimal duration, and simulated seconds per wall second.
"""
import argparse
import sys

from benchutil import machine_line

from boom_core.control.params import ControllerParams
from boom_core.robot.kinematics import Kinematics
from boom_core.simulation.metrics import summarize
from boom_core.plant.registry import make_plant
from boom_core.robot.model import Payload, load_model
from boom_core.world.scenario import list_scenarios, load_scenario
from boom_core.simulation.lockstep import default_sim_setup, goal_pose, run_scenario


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--plant', default=None, help='plant model (default: the drive schema default)')
    parser.add_argument('--payload', type=float, default=None, help='payload at the tool [kg]')
    parser.add_argument('--estimate', type=float, default=None,
                        help="the controller's payload estimate [kg] (default: the payload)")
    parser.add_argument('--no-feedforward', action='store_true', help='no inverse-dynamics effort in the commands')
    parser.add_argument('--kp', type=float, default=None, help='TCP PD stiffness, all six axes [1/s^2]')
    parser.add_argument('--kd', type=float, default=None, help='TCP PD damping, all six axes [1/s]')
    parser.add_argument('names', nargs='*')
    args = parser.parse_args(argv)
    model = load_model()
    setup = default_sim_setup(model)
    if args.plant:
        setup['plant'] = make_plant(args.plant, model, model.q_home)
    payload = None if args.payload is None else Payload(args.payload, model.tcp_offset)
    estimate = None if args.estimate is None else Payload(args.estimate, model.tcp_offset)
    gains = {k: [v] * 6 for k, v in (('kp', args.kp), ('kd', args.kd)) if v is not None}
    if gains:
        setup['controller_params'] = ControllerParams.from_dict({**setup['controller_params'].to_dict(), **gains})
    if args.no_feedforward:
        setup['inverse_dynamics'] = False
    names = args.names or [n for n in list_scenarios() if n != 'teleop_demo']
    print(machine_line())
    ctl = setup['controller_params']
    print(f'TCP PD kp {ctl.kp.tolist()} kd {ctl.kd.tolist()}')
    print(f'plant {setup["plant"].kind}, payload {"scenario / description" if payload is None else f"{args.payload:g} kg"}')
    print(f'{"scenario":<18s} {"goal":>5s} {"pos err":>9s} {"ang err":>9s} {"min clr":>8s} {"track RMS":>10s} '
          f'{"track max":>10s} {"ori max":>8s} {"duration":>9s} {"optimal":>8s} {"ratio":>6s} {"x real":>7s}')
    for name in names:
        scenario = load_scenario(name, model)
        result = run_scenario(model, scenario, **setup, payload=payload, payload_estimate=estimate)
        gp, gr = goal_pose(model, scenario, Kinematics(model))
        s = summarize(model, result.log, gp, gr, scenario.safety_margin, allowed_contacts=scenario.allowed_contacts)
        print(f'{name:<18s} {str(s.goal_reached):>5s} {1e3 * s.final_position_error_m:7.3f}mm '
              f'{s.final_orientation_error_deg:7.4f}dg {s.min_boom_clearance_m:7.3f}m {1e3 * s.tracking_rms_m:8.2f}mm '
              f'{1e3 * s.tracking_max_m:8.2f}mm {s.orientation_tracking_max_deg:6.3f}dg {s.duration_s:8.2f}s '
              f'{s.optimal_duration_s:7.2f}s {s.duration_ratio:6.3f} {result.simulated_s / result.wall_time_s:6.2f}x',
              flush=True)


if __name__ == '__main__':
    main(sys.argv[1:])
