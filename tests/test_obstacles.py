"""Obstacle primitives, closed-form distances, fcl proximity and capsule clearance vs independent oracles."""
import numpy as np
import pytest
from boom_core.world.distances import (
    capsule_clearance,
    distance_lower_bounds,
    nearest_within,
    pack_obstacles,
    point_distances,
    same_obstacles,
)
from boom_core.world.obstacle_groups import building, obstacles_from_config, power_line, tree
from boom_core.world.obstacles import (
    Box,
    Cylinder,
    ObstacleError,
    ObstacleSet,
    Plane,
    Pose,
    Sphere,
    quaternion_to_rotation,
    with_estimated_velocities,
)
from boom_core.world.proximity import METHODS, ProximityFlag, ProximityWorld
from scipy.spatial.transform import Rotation


def random_pose(rng, spread=5.0):
    return Pose(rng.uniform(-spread, spread, 3), Rotation.random(random_state=rng).as_matrix())


def random_primitives(rng, count, planes=True):
    out = []
    for i in range(count):
        kind = i % (4 if planes else 3)
        pose = random_pose(rng, 15.0)
        if kind == 0:
            out.append(Sphere(id=i, pose=pose, radius=rng.uniform(0.2, 2.0)))
        elif kind == 1:
            out.append(Box(id=i, pose=pose, size=rng.uniform(0.2, 3.0, 3)))
        elif kind == 2:
            out.append(Cylinder(id=i, pose=pose, radius=rng.uniform(0.1, 1.0), height=rng.uniform(0.5, 6)))
        else:
            out.append(Plane(id=i, pose=Pose([0, 0, -20.0 - i], np.eye(3))))
    return out


def one(points, prim):
    d, n = point_distances(np.atleast_2d(points), [prim])
    return d[:, 0], n[:, 0]


# --- independent closed forms (written per case, not with the module's formulas) ---

def test_sphere_distance_is_centre_distance_minus_radius_inside_and_out():
    s = Sphere(id=1, pose=Pose([1.0, 2.0, 3.0]), radius=2.0)
    d, n = one([[1.0, 2.0, 8.0], [1.5, 2.0, 3.0]], s)
    np.testing.assert_allclose(d, [3.0, -1.5])
    np.testing.assert_allclose(n, [[0, 0, 1], [1, 0, 0]], atol=1e-12)


def test_box_distance_face_edge_corner_and_inside_in_a_rotated_frame():
    rot = Rotation.from_euler('z', 30, degrees=True).as_matrix()
    b = Box(id=2, pose=Pose([0, 0, 0], rot), size=[2.0, 4.0, 6.0])
    local = np.array([[3.0, 0, 0], [2.0, 3.0, 0], [2.0, 3.0, 4.0], [0.5, 0.0, 0.0], [0.0, 1.5, 2.9]])
    expected = [2.0, np.hypot(1, 1), np.sqrt(3), -0.5, -0.1]
    expected_n = [[1, 0, 0], [1 / np.sqrt(2), 1 / np.sqrt(2), 0], np.ones(3) / np.sqrt(3), [1, 0, 0], [0, 0, 1]]
    d, n = one(local @ rot.T, b)
    np.testing.assert_allclose(d, expected, atol=1e-12)
    np.testing.assert_allclose(n @ rot, expected_n, atol=1e-12)


def test_cylinder_distance_at_side_cap_rim_and_inside():
    c = Cylinder(id=3, pose=Pose([0, 0, 1.0]), radius=1.0, height=2.0)
    pts = np.array([[3.0, 0, 1.0], [0.2, 0.3, 4.0], [4.0, 0, 6.0], [0.0, 0.0, 1.0], [0.9, 0, 1.0], [0.0, 0.0, 1.95]])
    expected = [2.0, 2.0, 5.0, -1.0, -0.1, -0.05]
    d, n = one(pts, c)
    np.testing.assert_allclose(d, expected, atol=1e-12)
    np.testing.assert_allclose(n[2], [0.6, 0, 0.8], atol=1e-12)
    np.testing.assert_allclose(n[5], [0, 0, 1], atol=1e-12)


def test_plane_is_a_half_space_below_its_local_z():
    normal = np.array([0.0, 1.0, 1.0]) / np.sqrt(2)
    p = Plane(id=4, pose=Pose([0, 0, 1.0], Rotation.align_vectors([normal], [[0, 0, 1]])[0].as_matrix()))
    pts = np.array([[5.0, 1.0, 2.0], [0.0, -1.0, 0.0]])
    d, n = one(pts, p)
    np.testing.assert_allclose(d, (pts - [0, 0, 1.0]) @ normal, atol=1e-12)
    np.testing.assert_allclose(n, [normal, normal], atol=1e-12)


def test_nearest_surface_point_is_on_the_surface_and_at_the_distance():
    rng = np.random.default_rng(7)
    prims = random_primitives(rng, 12)
    pts = rng.uniform(-15, 15, (200, 3))
    d, n = point_distances(pts, prims)
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-12)
    surface = pts[:, None] - d[..., None] * n
    d_surface, _ = point_distances(surface.reshape(-1, 3), prims)
    cols = np.arange(len(prims))
    on_own = d_surface.reshape(200, len(prims), len(prims))[:, cols, cols]
    np.testing.assert_allclose(on_own, 0.0, atol=1e-9)


def test_distance_matches_dense_surface_sampling_for_outside_points():
    rng = np.random.default_rng(3)
    box = Box(id=1, pose=random_pose(rng), size=[1.0, 2.0, 0.5])
    u = np.linspace(-1, 1, 41)
    g = np.stack(np.meshgrid(u, u, u), -1).reshape(-1, 3)
    surf = g[np.max(np.abs(g), axis=1) == 1.0] * 0.5 * box.size
    surf_world = surf @ box.pose.rotation.T + box.pose.position
    pts = box.pose.position + rng.normal(size=(30, 3)) * 3
    d, _ = one(pts, box)
    oracle = np.linalg.norm(pts[:, None] - surf_world[None], axis=-1).min(axis=1)
    outside = d > 0
    assert outside.sum() > 10
    np.testing.assert_allclose(d[outside], oracle[outside], atol=0.03)


# --- validation ---

@pytest.mark.parametrize('make, fragment', [
    (lambda: Sphere(id=5, pose=Pose([0, 0, 0]), radius=0.0), 'obstacle id 5 (sphere): radius'),
    (lambda: Sphere(id=6, pose=Pose([0, 0, 0]), radius=float('nan')), 'obstacle id 6 (sphere): radius'),
    (lambda: Cylinder(id=7, pose=Pose([0, 0, 0]), radius=1.0, height=-2.0), 'obstacle id 7 (cylinder): height'),
    (lambda: Box(id=8, pose=Pose([0, 0, 0]), size=[1, 0, 1]), 'obstacle id 8 (box): size'),
    (lambda: Pose([0, float('inf'), 0]), 'pose.position'),
    (lambda: Pose.from_orientation([0, 0, 0], [0, 0, 0, 1.1]), 'unit quaternion'),
    (lambda: Pose([0, 0, 0], np.diag([1.0, 1.0, -1.0])), 'proper rotation'),
])
def test_invalid_obstacles_are_rejected_with_the_id_and_field(make, fragment):
    with pytest.raises(ObstacleError, match=fragment.replace('(', r'\(').replace(')', r'\)')):
        make()


def test_quaternion_within_tolerance_is_normalised_and_matches_scipy():
    q = Rotation.from_euler('xyz', [0.3, -0.2, 1.1]).as_quat()
    np.testing.assert_allclose(quaternion_to_rotation(q * 1.0005), Rotation.from_quat(q).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(Pose(np.zeros(3), Rotation.from_quat(q).as_matrix()).quaternion(),
                               q * np.sign(q[3]), atol=1e-12)


def test_one_quaternions_matrix_is_bit_equal_to_the_batched_quat_to_matrix_and_close_to_scipy():
    """The scalar path of quaternion_to_rotation repeats quat_to_matrix's operations: the same bits
    for 2000 random quaternions within the norm tolerance, and scipy's matrix to 1e-12."""
    from boom_core.geometry.orientation import quat_to_matrix
    rng = np.random.default_rng(3)
    for _ in range(2000):
        q = rng.normal(size=4)
        q *= (1.0 + rng.uniform(-5e-4, 5e-4)) / np.linalg.norm(q)
        r = quaternion_to_rotation(q)
        assert np.array_equal(r, quat_to_matrix(q)), q
        np.testing.assert_allclose(r, Rotation.from_quat(q / np.linalg.norm(q)).as_matrix(), atol=1e-12)


def test_yaml_entries_expand_groups_and_unknown_type_names_the_entry():
    entries = [{'type': 'sphere', 'id': 1, 'position': [0, 0, 1], 'radius': 0.5, 'velocity': [1, 0, 0]},
               {'type': 'plane', 'id': 2, 'position': [0, 0, 0], 'normal': [0, 0, 2]},
               {'type': 'tree', 'id': 10, 'base': [5, 0, 0], 'trunk_radius': 0.2, 'trunk_height': 3,
                'crown_radius': 1.5}]
    obs = obstacles_from_config(entries)
    assert obs.ids == (1, 2, 10, 11)
    assert obs.get(11).kind == 'sphere' and obs.get(11).group == 'tree'
    np.testing.assert_allclose(obs.get(2).normal, [0, 0, 1])
    with pytest.raises(ObstacleError, match=r"obstacles\[0\] \(id 3, type 'cone'\): unknown type"):
        obstacles_from_config([{'type': 'cone', 'id': 3}])
    with pytest.raises(ObstacleError, match='unknown keys'):
        obstacles_from_config([{'type': 'sphere', 'id': 3, 'position': [0, 0, 0], 'radius': 1, 'colour': 2}])


def test_group_helpers_build_touching_parts():
    trunk, crown = tree(1, [0, 0, 0], 0.3, 4.0, 2.0)
    assert one([0, 0, 4.0], trunk)[0][0] == pytest.approx(0.0) and one([0, 0, 4.0], crown)[0][0] < 0
    line = power_line(5, [0, 0, 10], [100, 0, 10], 0.02)
    assert one([50, 0, 11.0], line)[0][0] == pytest.approx(0.98)
    box, ground = building(7, [0, 0, 0], [10, 10, 20])
    assert one([0, 0, 21.0], box)[0][0] == pytest.approx(1.0) and one([30, 0, -1.0], ground)[0][0] == -1.0


def test_obstacle_set_add_move_remove_and_velocity_estimate():
    obs = ObstacleSet([Sphere(id=1, pose=Pose([0, 0, 0]), radius=1.0)])
    with pytest.raises(ObstacleError, match='already'):
        obs.add(Sphere(id=1, pose=Pose([0, 0, 0]), radius=1.0))
    prev = obs.copy()
    obs.move(1, Pose([0.5, 0, 0]))
    est = with_estimated_velocities(prev, obs, 0.25)
    np.testing.assert_allclose(est.get(1).velocity, [2.0, 0, 0])
    # only_missing: a given velocity wins over the estimate
    given = ObstacleSet([obs.get(1).moved(obs.get(1).pose, velocity=[0.0, 1.0, 0.0])])
    np.testing.assert_allclose(with_estimated_velocities(prev, given, 0.25, only_missing=True).get(1).velocity,
                               [0.0, 1.0, 0.0])
    np.testing.assert_allclose(with_estimated_velocities(prev, obs, 0.25, only_missing=True).get(1).velocity,
                               [2.0, 0, 0])
    obs.remove(1)
    with pytest.raises(ObstacleError, match='not in the obstacle set'):
        obs.remove(1)


# --- fcl ---

@pytest.mark.parametrize('method', METHODS)
def test_every_query_method_matches_the_dense_closed_form_oracle(method):
    rng = np.random.default_rng(11)
    prims = random_primitives(rng, 40)
    world = ProximityWorld(ObstacleSet(prims))
    inside = np.array([p.pose.position for p in prims if p.kind != 'plane'][:10]) + rng.normal(0, 0.05, (10, 3))
    pts = np.vstack([rng.uniform(-15, 15, (50, 3)), inside])
    r = world.sensor_distances(pts, 50.0, method)
    d, n = point_distances(pts, prims)
    ids = pack_obstacles(prims).ids
    j = np.argmin(d, axis=1)
    dmin = d[np.arange(60), j]
    np.testing.assert_allclose(r.distance, dmin, atol=1e-6)
    np.testing.assert_array_equal(r.obstacle_id, ids[j])
    np.testing.assert_allclose(r.vector, -dmin[:, None] * n[np.arange(60), j], atol=1e-5)
    assert np.any(dmin < 0)
    np.testing.assert_array_equal(r.flags & ProximityFlag.PENETRATION, np.where(dmin < 0, 2, 0))


def test_closed_form_query_agrees_with_independent_fcl_narrow_phase_within_range():
    """fcl (GJK, nearest points) is the independent oracle of the default closed-form path."""
    rng = np.random.default_rng(12)
    prims = random_primitives(rng, 60)
    world = ProximityWorld(ObstacleSet(prims))
    pts = rng.uniform(-15, 15, (200, 3))
    pts = pts[point_distances(pts, prims)[0].min(axis=1) > 0.05]
    closed = world.sensor_distances(pts, 3.0)
    ref = world.sensor_distances(pts, 3.0, 'fcl')
    assert 0 < np.count_nonzero(ref.flags == 0) < pts.shape[0]  # both in and out of range occur
    np.testing.assert_array_equal(closed.flags, ref.flags)
    np.testing.assert_array_equal(closed.obstacle_id, ref.obstacle_id)
    np.testing.assert_allclose(closed.distance, ref.distance, atol=1e-6)
    np.testing.assert_allclose(closed.vector, ref.vector, atol=1e-5)


def test_unknown_query_method_is_rejected():
    with pytest.raises(ValueError, match="method must be one of .*'gjk'"):
        ProximityWorld([]).sensor_distances(np.zeros((1, 3)), 1.0, 'gjk')


@pytest.mark.parametrize('method', METHODS)
def test_sensor_inside_a_box_reports_penetration_depth_not_a_large_distance(method):
    world = ProximityWorld([Box(id=9, pose=Pose([0, 0, 0]), size=[2, 2, 2])])
    r = world.sensor_distances(np.array([[0.7, 0, 0]]), 5.0, method)
    assert r.distance[0] == pytest.approx(-0.3) and r.flags[0] == ProximityFlag.PENETRATION
    np.testing.assert_allclose(r.vector[0], [0.3, 0, 0], atol=1e-12)


@pytest.mark.parametrize('method', METHODS)
def test_out_of_range_and_planes_and_moves_are_handled(method):
    obs = ObstacleSet([Sphere(id=1, pose=Pose([0, 0, 10]), radius=1.0), Plane(id=2, pose=Pose([0, 0, 0]))])
    world = ProximityWorld(obs)
    r = world.sensor_distances(np.array([[0, 0, 3.0], [0, 0, 8.5], [0, 0, -0.5]]), 2.0, method)
    np.testing.assert_array_equal(r.flags, [ProximityFlag.NO_OBSTACLE_IN_RANGE, 0, ProximityFlag.PENETRATION])
    np.testing.assert_allclose(r.distance, [2.0, 0.5, -0.5])
    np.testing.assert_array_equal(r.obstacle_id, [-1, 1, 2])
    np.testing.assert_allclose(r.vector[0], 0.0)
    obs.move(1, Pose([0, 0, 4.0]))
    world.sync(obs)
    r = world.sensor_distances(np.array([[0, 0, 3.5]]), 2.0, method)
    assert r.distance[0] == pytest.approx(-0.5) and r.obstacle_id[0] == 1


# --- pruning bounds and the one-pass nearest query ---

def _surface_samples(prim, rng, count=20000):
    """Points on the surface of a solid, world frame (independent of the module's formulas)."""
    u = rng.normal(size=(count, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    if prim.kind == 'sphere':
        local = prim.radius * u
    elif prim.kind == 'box':
        local = u / np.abs(u).max(axis=1)[:, None] * (0.5 * prim.size)
    else:
        ang = rng.uniform(0, 2 * np.pi, count)
        z = rng.uniform(-0.5, 0.5, count) * prim.height
        rr = np.where(rng.uniform(size=count) < 0.5, prim.radius, prim.radius * np.sqrt(rng.uniform(size=count)))
        z = np.where(rr < prim.radius, np.sign(z) * 0.5 * prim.height, z)
        local = np.column_stack([rr * np.cos(ang), rr * np.sin(ang), z])
    return prim.pose.position + local @ prim.pose.rotation.T


def test_aabb_contains_the_surface_and_is_tight_for_every_solid():
    rng = np.random.default_rng(21)
    prims = random_primitives(rng, 12, planes=False)
    packed = pack_obstacles(prims)
    for col, oid in enumerate(packed.ids):
        prim = next(p for p in prims if p.id == oid)
        extent = np.abs(_surface_samples(prim, rng) - prim.pose.position).max(axis=0)
        assert np.all(extent <= packed.aabb_half[col] + 1e-9), prim.kind
        np.testing.assert_allclose(extent, packed.aabb_half[col], rtol=0.02, err_msg=prim.kind)


def test_lower_bounds_never_exceed_the_distance_and_are_exact_for_planes():
    rng = np.random.default_rng(22)
    prims = random_primitives(rng, 24)
    pts = rng.uniform(-20, 20, (300, 3))
    lb = distance_lower_bounds(pts, prims)
    d, _ = point_distances(pts, prims)
    packed = pack_obstacles(prims)
    solid = packed.kind != 3
    assert np.all(lb[:, solid] <= np.maximum(d[:, solid], 0.0) + 1e-9)
    np.testing.assert_allclose(lb[:, ~solid], d[:, ~solid], atol=1e-12)
    assert np.mean(lb[:, solid] > 0.5 * d[:, solid]) > 0.5  # and not trivially 0


def test_nearest_within_matches_the_dense_argmin_including_inside_axis_and_centre_points():
    rng = np.random.default_rng(23)
    prims = random_primitives(rng, 30)
    cyl = next(p for p in prims if p.kind == 'cylinder')
    sph = next(p for p in prims if p.kind == 'sphere')
    special = [cyl.pose.position + 0.3 * cyl.height * cyl.pose.rotation[:, 2],  # on the axis
               sph.pose.position]                                                 # sphere centre
    inside = [p.pose.position + rng.normal(0, 0.1, 3) for p in prims if p.kind != 'plane']
    pts = np.vstack([rng.uniform(-15, 15, (200, 3)), inside, special])
    limit = 2.5
    dist, normal, col = nearest_within(pts, prims, limit)
    d, n = point_distances(pts, prims)
    j = np.argmin(d, axis=1)
    rows = np.arange(pts.shape[0])
    near = d[rows, j] <= limit
    assert 0 < np.count_nonzero(~near) and np.count_nonzero(d[rows, j] < 0) > 10
    np.testing.assert_allclose(dist[near], d[rows, j][near], atol=1e-12)
    np.testing.assert_array_equal(col[near], j[near])
    np.testing.assert_allclose(normal[near], n[rows, j][near], atol=1e-12)
    assert np.all(np.isinf(dist[~near])) and np.all(col[~near] == -1) and np.all(normal[~near] == 0)


# --- capsules ---

def test_capsule_clearance_matches_dense_segment_sampling():
    rng = np.random.default_rng(5)
    prims = random_primitives(rng, 16)
    seg = rng.uniform(-12, 12, (8, 2, 3))
    radii = rng.uniform(0.1, 0.6, 8)
    c = capsule_clearance(seg, radii, prims)
    t = np.linspace(0, 1, 4001)
    samples = seg[:, 0, None] + t[None, :, None] * (seg[:, 1] - seg[:, 0])[:, None]
    d, _ = point_distances(samples.reshape(-1, 3), prims)
    oracle = d.reshape(8, t.size, -1).min(axis=1) - radii[:, None]
    assert np.all(c.per_pair <= oracle + 1e-9)
    np.testing.assert_allclose(c.per_pair, oracle, atol=5e-3)
    assert c.minimum == pytest.approx(oracle.min(), abs=5e-3)


def test_same_obstacles_holds_for_equal_sets_and_fails_for_any_change_of_geometry_or_speed():
    import dataclasses
    rng = np.random.default_rng(4)
    prims = random_primitives(rng, 9)
    base = pack_obstacles(prims)
    assert same_obstacles(base, pack_obstacles([dataclasses.replace(p) for p in prims]))
    s0, b1, c2 = prims[0], prims[1], prims[2]
    changed = {
        'radius': dataclasses.replace(s0, radius=s0.radius * (1 + 1e-12)),
        'size': dataclasses.replace(b1, size=b1.size + [0.0, 1e-9, 0.0]),
        'height': dataclasses.replace(c2, height=c2.height + 1e-9),
        'pose': s0.moved(Pose(s0.pose.position + [0.0, 0.0, 1e-9], s0.pose.rotation)),
        'group': dataclasses.replace(b1, group='tree'),
        'speed': dataclasses.replace(c2, velocity=[0.0, 0.1, 0.0]),
        'id': dataclasses.replace(s0, id=100),
    }
    index = {'radius': 0, 'size': 1, 'height': 2, 'pose': 0, 'group': 1, 'speed': 2, 'id': 0}
    for what, prim in changed.items():
        other = list(prims)
        other[index[what]] = prim
        assert not same_obstacles(base, pack_obstacles(other)), what
    assert not same_obstacles(base, pack_obstacles(prims[:-1]))


def test_the_world_keeps_its_synced_set_alive_so_a_new_set_cannot_pass_for_it():
    """ProximityWorld.sync skips the set it synced last when unchanged. It recognised it by
    (id, revision), which recurs once that set is freed (a copy of n obstacles plus one put always
    has revision n + 1, and CPython hands the freed address to the next set): the world then kept
    the old obstacles.
    The world now holds the synced set, so its id stays taken; a different set, even of equal
    revision, is synced; the same set after an edit is synced again."""
    import gc
    import weakref
    pt = np.zeros((1, 3))

    def at(x):
        s = ObstacleSet()
        s.put(Sphere(id=1, radius=0.1, pose=Pose.from_orientation([x, 0.0, 0.0])))
        return s
    world = ProximityWorld()
    first = at(1.0)
    ref = weakref.ref(first)
    world.sync(first)
    del first
    gc.collect()
    assert ref() is not None, 'the synced set was freed: its id could pass for another set'
    for k in range(200):
        s = at(2.0 + 0.01 * k)              # equal revision each time
        world.sync(s)
        assert world.sensor_distances(pt, 10.0).distance[0] == pytest.approx(1.9 + 0.01 * k, abs=1e-12)
    s.put(Sphere(id=1, radius=0.2, pose=Pose.from_orientation([5.0, 0.0, 0.0])))
    world.sync(s)
    assert world.sensor_distances(pt, 10.0).distance[0] == pytest.approx(4.8, abs=1e-12)
