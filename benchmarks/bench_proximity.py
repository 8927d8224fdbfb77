"""One proximity update: 20 sensors vs 50 mixed primitives (closed_form vs fcl broad phase vs loop).

Scene: a ground half-space, trees (cylinder + sphere), building boxes, power
lines and free spheres/boxes scattered over 40 m x 30 m x 15 m; 20 sensor points
on a boom-like line, all outside the obstacles (the normal case), range 5 m.
Methods of ProximityWorld.sensor_distances: ``closed_form`` (default: one dense numpy
pass, rounded-box formula), ``fcl`` (DynamicAABBTree broad phase, one query per
sensor) and the baseline ``fcl_loop`` (fcl distance to every object in a loop), all
in the same run; then one obstacle moved before each query (sync + query), and the
growth with the obstacle count (10 / 50 / 200 primitives).
Goal: closed_form median <= 150 us and faster than the loop.
Run: .venv/bin/python benchmarks/bench_proximity.py
"""
import numpy as np
from benchutil import machine_line, report, stats_us, time_calls
from boom_core.world.distances import point_distances
from boom_core.world.obstacle_groups import power_line, tree
from boom_core.world.obstacles import Box, ObstacleSet, Plane, Pose, Sphere
from boom_core.world.proximity import ProximityWorld

REPEATS = 2000


def mixed_scene(rng: np.random.Generator, count: int = 50) -> ObstacleSet:
    """Ground plane + trees, buildings, power lines, spheres: ``count`` primitives."""
    prims = [Plane(id=0, pose=Pose([0.0, 0.0, 0.0]))]
    while len(prims) < count:
        i = len(prims)
        c = rng.uniform([-5.0, -15.0, 0.0], [35.0, 15.0, 15.0])
        kind = i % 4
        if kind == 0 and len(prims) + 2 <= count:
            prims.extend(tree(i, [c[0], c[1], 0.0], 0.3, rng.uniform(2, 6), rng.uniform(1, 2.5)))
        elif kind == 1:
            prims.append(Box(id=i, pose=Pose([c[0], c[1], 4.0]), size=rng.uniform(2, 8, 3)))
        elif kind == 2:
            prims.append(power_line(i, [c[0], -15.0, c[2]], [c[0] + 5, 15.0, c[2]], 0.02))
        else:
            prims.append(Sphere(id=i, pose=Pose(c), radius=rng.uniform(0.3, 1.5)))
    return ObstacleSet(prims[:count])


def sensors_outside(obstacles, rng, count=20):
    """Sensor points on a line from (0,0,2) to (25,0,12) plus noise, kept outside every obstacle."""
    pts = []
    while len(pts) < count:
        t = len(pts) / (count - 1)
        p = np.array([25.0 * t, 0.0, 2.0 + 10.0 * t]) + rng.normal(0, 0.5, 3)
        if point_distances(p[None], obstacles)[0].min() > 0.05:
            pts.append(p)
    return np.array(pts)


def _move_then_query(obs, world, sensors, method):
    mover = obs.get(3)
    step = {'k': 0}

    def run():
        step['k'] += 1
        obs.move(mover.id, Pose(mover.pose.position + [0.01 * (step['k'] % 50), 0.0, 0.0]))
        world.sync(obs)
        world.sensor_distances(sensors, 5.0, method)
    return run


def main() -> dict:
    rng = np.random.default_rng(0)
    obs = mixed_scene(rng)
    sensors = sensors_outside(obs, rng)
    world = ProximityWorld(obs)
    print(machine_line())
    print(f'{len(sensors)} sensors vs {len(obs)} primitives, range 5 m:')
    res = {
        'closed': report('closed_form (one dense numpy pass)',
                         time_calls(lambda: world.sensor_distances(sensors, 5.0), REPEATS)),
        'broad': report('fcl broad phase (DynamicAABBTree)',
                        time_calls(lambda: world.sensor_distances(sensors, 5.0, 'fcl'), REPEATS // 2)),
        'loop': report('baseline: one-by-one fcl loop',
                       time_calls(lambda: world.sensor_distances(sensors, 5.0, 'fcl_loop'), REPEATS // 4))}
    res['move_closed'] = report('one obstacle moved: sync + closed_form',
                                time_calls(_move_then_query(obs, world, sensors, 'closed_form'), REPEATS // 2))
    res['move_fcl'] = report('one obstacle moved: sync + fcl broad phase',
                             time_calls(_move_then_query(obs, world, sensors, 'fcl'), REPEATS // 4))
    print('growth with the obstacle count (same sensors, range 5 m), p50 [us]:')
    for count in (10, 50, 200):
        big = mixed_scene(np.random.default_rng(1), count)
        w = ProximityWorld(big)
        pts = sensors_outside(big, np.random.default_rng(2))
        row = {m: stats_us(time_calls(lambda m=m, w=w, pts=pts: w.sensor_distances(pts, 5.0, m), n))['p50']
               for m, n in (('closed_form', 1000), ('fcl', 300), ('fcl_loop', 100))}
        res[f'growth_{count}'] = row
        print(f'  {count:4d} primitives: ' + '   '.join(f'{m} {v:7.1f}' for m, v in row.items()))
    print(f'speed-up closed_form vs fcl loop: {res["loop"]["p50"] / res["closed"]["p50"]:.1f}x, '
          f'vs fcl broad phase: {res["broad"]["p50"] / res["closed"]["p50"]:.1f}x')
    ok = res['closed']['p50'] <= 150.0 and res['closed']['p50'] < res['loop']['p50']
    print(f'goal <= 150 us and faster than the loop (closed_form median): {"met" if ok else "NOT met"} '
          f'({res["closed"]["p50"]:.0f} us)')
    return res


if __name__ == '__main__':
    main()
