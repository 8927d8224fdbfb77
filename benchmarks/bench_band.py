"""Elastic band: one iteration (100 nodes vs 50 primitives) and a re-relaxation after a move.

Iteration: ``band_step`` on a 100-node band through the mixed 50-primitive scene
of bench_proximity, with a fresh candidate selection (AABB / half-space lower
bounds) and with reused candidates (what ``relax`` does while no node moved more
than CANDIDATE_MARGIN). Baseline in the same run: the dense evaluation of every
(node, obstacle) pair (``point_distances`` 100 x 50) that the pre-filter avoids.
Replanning: relax a band to convergence, move the obstacle nearest to it
by 0.3 m, then time ``relax`` from the previous band (warm start, budget 400).
Goals: iteration <= 0.3 ms, replanning <= 20 ms (>= 50 Hz).
Run: .venv/bin/python benchmarks/bench_band.py
"""
import numpy as np
from bench_proximity import mixed_scene
from benchutil import machine_line, report, time_calls
from boom_core.planning.band import (
    CANDIDATE_MARGIN,
    BandParams,
    band_step,
    effective_d0,
    initial_band,
    relax,
    select_candidates,
)
from boom_core.world.distances import pack_obstacles, point_distances
from boom_core.world.obstacles import Pose, Sphere

REPEATS = 2000


def main() -> dict:
    rng = np.random.default_rng(0)
    obs = mixed_scene(rng)
    obs.remove(max(obs.ids))
    obs.add(Sphere(id=1000, pose=Pose([10.0, 0.3, 6.0]), radius=1.0))  # on the straight path
    params = BandParams.from_dict({'max_spacing': 0.4, 'min_spacing': 0.15})
    start, goal = np.array([0.0, 0.0, 6.0]), np.array([26.0, 0.0, 6.0])
    band = initial_band(np.linspace(start, goal, 2), params)
    nodes = np.linspace(start, goal, 100)
    packed = pack_obstacles(obs)
    d0 = effective_d0(packed, params.d0, params.k_v)
    print(machine_line())
    print(f'{nodes.shape[0]} nodes vs {packed.count} primitives:')
    cand = select_candidates(nodes, packed, d0, CANDIDATE_MARGIN)
    res = {'step': report('band_step (fresh candidate selection)',
                          time_calls(lambda: band_step(nodes, packed, d0, params), REPEATS)),
           'step_reuse': report('band_step (reused candidates, as in relax)',
                                time_calls(lambda: band_step(nodes, packed, d0, params, cand), REPEATS)),
           'dense': report('baseline: dense point_distances 100 x 50',
                           time_calls(lambda: point_distances(nodes, packed), REPEATS))}
    settled, rep0 = relax(band, obs, params, 3000)
    print(f'cold relaxation: {rep0.status.value}, {rep0.iterations} iterations, clearance {rep0.clearance:.3f} m, '
          f'{rep0.node_count} nodes')
    reports = []

    def replan():
        moved = obs.copy()
        moved.move(1000, Pose([10.0, 0.6, 6.0]))
        _, rep = relax(settled, moved, params, 400)
        reports.append(rep)

    res['replan'] = report('relax after the obstacle moved 0.3 m (warm)', time_calls(replan, 60, 3))
    last = reports[-1]
    print(f'replan: {last.status.value}, {last.iterations} iterations, clearance {last.clearance:.3f} m, '
          f'collision free {last.collision_free}')
    print(f'speed-up step (reused candidates) vs dense evaluation: {res["dense"]["p50"] / res["step_reuse"]["p50"]:.1f}x')
    print(f'goal iteration <= 300 us: {"met" if res["step"]["p50"] <= 300 else "NOT met"}; '
          f'goal replan <= 20 ms: {"met" if res["replan"]["p50"] <= 20000 else "NOT met"} '
          f'({1e6 / res["replan"]["p50"]:.0f} Hz)')
    return res


if __name__ == '__main__':
    main()
