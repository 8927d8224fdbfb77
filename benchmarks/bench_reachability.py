"""Cost of the planner's reachability check (boom_core.planning.reachability, run by Planner.set_task).

Three goals of config/boom.yaml, each checked as the planner node and the lockstep check them (seeds:
the start configuration, then the goal configuration when the scenario gives one):

* ``beyond radius``: config/scenarios/unreachable_goal.yaml's goal, 30.4 m from the base (reach
  27.64 m): refused by the radius test, no IK solve;
* ``reachable pose``: the paper goal given as a pose (as a /planner/goal message is): IK from the
  start configuration converges;
* ``inside radius, unreachable``: [26.6, 0, 1.0] m with the start orientation (26.6 m from the base,
  but the workspace ends 26.0 m out along x): every IK seed (11) is tried.

Figures: wall time of the check, median and p99 over repeats; it runs once per task, before the
first trajectory, inside the planner's timer callback (the node's 20 Hz tick).

Run: .venv/bin/python benchmarks/bench_reachability.py
"""
from __future__ import annotations

import numpy as np
from benchutil import machine_line, report, time_calls
from boom_core.planning.reachability import check_reachable
from boom_core.robot.kinematics import forward_tcp
from boom_core.robot.model import load_model
from boom_core.world.scenario import load_scenario


def main() -> None:
    model = load_model()
    paper = load_scenario('paper', model)
    unreachable = load_scenario('unreachable_goal', model)
    p_goal, r_goal = forward_tcp(model, paper.q_goal)
    _, r_start = forward_tcp(model, paper.q_start)
    from boom_core.geometry.orientation import quat_to_matrix
    cases = [('beyond radius', unreachable.goal_position, quat_to_matrix(unreachable.goal_orientation), 200),
             ('reachable pose (paper goal, seed: start)', p_goal, r_goal, 20),
             ('inside radius, unreachable (11 seeds)', np.array([26.6, 0.0, 1.0]), r_start, 5)]
    print(machine_line())
    for name, p, r, repeats in cases:
        result = check_reachable(model, p, r, seeds=[paper.q_start])
        report(f'{name}', time_calls(lambda p=p, r=r: check_reachable(model, p, r, seeds=[paper.q_start]),
                                     repeats=repeats, warmup=1),
               f'reachable={result.reachable}, seeds tried {result.seeds_tried}')


if __name__ == '__main__':
    main()
