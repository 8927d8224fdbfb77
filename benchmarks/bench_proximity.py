"""One proximity update: 20 sensors vs 50 mixed primitives (fcl broad phase vs one-by-one loop).

Scene: a ground half-space, trees (cylinder + sphere), building boxes, power
lines and free spheres/boxes scattered over 40 m x 30 m x 15 m; 20 sensor points
on a boom-like line, all outside the obstacles (the normal case), range 5 m.
Baseline in the same run: the same query with ``one_by_one=True`` (fcl distance
to every object in a loop). A second pair of lines moves one obstacle before each
query (sync + query). Goal: broad phase <= 150 us.
Run: .venv/bin/python benchmarks/bench_proximity.py
"""
import numpy as np
from benchutil import machine_line, report, time_calls
from boom_core.distances import point_distances
from boom_core.obstacle_groups import power_line, tree
from boom_core.obstacles import Box, ObstacleSet, Plane, Pose, Sphere
from boom_core.proximity import ProximityWorld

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


def main() -> dict:
    rng = np.random.default_rng(0)
    obs = mixed_scene(rng)
    sensors = sensors_outside(obs, rng)
    world = ProximityWorld(obs)
    print(machine_line())
    print(f'{len(sensors)} sensors vs {len(obs)} primitives, range 5 m:')
    res = {'broad': report('broad phase (DynamicAABBTree)', time_calls(lambda: world.sensor_distances(sensors, 5.0), REPEATS)),
           'loop': report('baseline: one-by-one fcl loop',
                          time_calls(lambda: world.sensor_distances(sensors, 5.0, one_by_one=True), REPEATS // 4))}
    mover = obs.get(3)
    step = {'k': 0}

    def move_then_query():
        step['k'] += 1
        obs.move(mover.id, Pose(mover.pose.position + [0.01 * (step['k'] % 50), 0.0, 0.0]))
        world.sync(obs)
        world.sensor_distances(sensors, 5.0)

    res['move'] = report('one obstacle moved: sync + broad phase', time_calls(move_then_query, REPEATS))
    print(f'speed-up broad phase vs loop: {res["loop"]["p50"] / res["broad"]["p50"]:.1f}x')
    ok = res['broad']['p50'] <= 150.0
    print(f'goal <= 150 us (broad phase median): {"met" if ok else "NOT met"} ({res["broad"]["p50"]:.0f} us)')
    return res


if __name__ == '__main__':
    main()
