"""Elastic band (eq. 5-10): forces vs finite-difference gradients, clearance, fixed ends, spacing."""
import numpy as np
import pytest
from boom_core.planning.band import (
    BandError,
    BandParams,
    BandState,
    BandStatus,
    band_step,
    effective_d0,
    external_forces,
    external_potential,
    initial_band,
    internal_forces,
    internal_potential,
    relax,
    respace,
    select_candidates,
)
from boom_core.world.distances import pack_obstacles, point_distances
from boom_core.world.obstacles import Box, Cylinder, ObstacleSet, Plane, Pose, Sphere
from scipy.spatial.transform import Rotation

PARAMS = BandParams.from_dict({})


def fd_gradient(fun, x, h=1e-6):
    g = np.zeros_like(x)
    for idx in np.ndindex(x.shape):
        e = np.zeros_like(x)
        e[idx] = h
        g[idx] = (fun(x + e) - fun(x - e)) / (2 * h)
    return g


def test_internal_force_is_the_negative_gradient_of_eq5():
    rng = np.random.default_rng(0)
    nodes = rng.uniform(-2, 2, (7, 3))
    g = fd_gradient(lambda r: internal_potential(r, 1.7), nodes)
    np.testing.assert_allclose(internal_forces(nodes, 1.7), -g, atol=1e-6)


def test_external_force_is_the_negative_gradient_of_eq7_for_every_primitive_kind():
    rng = np.random.default_rng(1)
    obstacles = [Sphere(id=1, pose=Pose([0, 0, 0]), radius=0.8, velocity=[0.0, 1.0, 0.0]),
                 Box(id=2, pose=Pose([2, 0, 0], Rotation.random(random_state=rng).as_matrix()), size=[1, 1.5, 0.7]),
                 Cylinder(id=3, pose=Pose([0, 2, 0], Rotation.random(random_state=rng).as_matrix()),
                          radius=0.5, height=1.2),
                 Plane(id=4, pose=Pose([0, 0, -1.5]))]
    d0 = effective_d0(obstacles, 1.0, 0.5)
    nodes = rng.uniform([-1.5, -1.5, -2.0], [3.5, 3.5, 1.5], (40, 3))
    g = fd_gradient(lambda r: external_potential(r, obstacles, 3.0, d0), nodes)
    f = external_forces(nodes, obstacles, 3.0, d0)
    assert np.count_nonzero(np.linalg.norm(f, axis=1)) > 10
    np.testing.assert_allclose(f, -g, atol=1e-5)


def test_band_clears_a_sphere_on_the_straight_path_by_d0_within_tolerance():
    start, goal = np.array([0.0, 0, 0]), np.array([10.0, 0, 0])
    state = initial_band(np.array([start, goal]), PARAMS)
    obs = ObstacleSet([Sphere(id=1, pose=Pose([5.0, 0.1, 0.0]), radius=1.0)])
    new, report = relax(state, obs, PARAMS, 2000)
    assert report.status is BandStatus.CONVERGED
    assert report.clearance >= PARAMS.d0 - 0.05
    assert report.collision_free
    np.testing.assert_array_equal(new.nodes[0], start)
    np.testing.assert_array_equal(new.nodes[-1], goal)
    spacing = np.linalg.norm(np.diff(new.nodes, axis=0), axis=1)
    assert spacing.min() >= PARAMS.min_spacing and spacing.max() <= PARAMS.max_spacing


def test_band_stays_on_the_straight_line_without_obstacles_nearby():
    start, goal = np.array([0.0, 0, 2.0]), np.array([3.0, 4.0, 2.0])
    state = initial_band(np.array([start, goal]), PARAMS)
    obs = ObstacleSet([Sphere(id=1, pose=Pose([20.0, 0, 0]), radius=1.0)])
    new, report = relax(state, obs, PARAMS, 50)
    u = (goal - start) / np.linalg.norm(goal - start)
    rel = new.nodes - start
    off_line = rel - np.outer(rel @ u, u)
    np.testing.assert_allclose(off_line, 0.0, atol=1e-12)
    assert report.status is BandStatus.CONVERGED and report.clearance > 10


def test_end_nodes_never_move_and_spacing_stays_in_bounds_while_relaxing():
    state = initial_band(np.array([[0, 0, 0], [4, 3, 0], [8, 0, 1.0]]), PARAMS)
    obs = ObstacleSet([Box(id=1, pose=Pose([4.0, 2.5, 0.0]), size=[1.0, 1.0, 2.0]),
                       Cylinder(id=2, pose=Pose([6.0, 1.0, 0.5]), radius=0.4, height=3.0)])
    nodes = state.nodes
    for _ in range(30):
        state, _ = relax(state, obs, PARAMS, 5)
        np.testing.assert_array_equal(state.nodes[0], nodes[0])
        np.testing.assert_array_equal(state.nodes[-1], nodes[-1])
        s = np.linalg.norm(np.diff(state.nodes, axis=0), axis=1)
        assert s.min() >= PARAMS.min_spacing - 1e-12 and s.max() <= PARAMS.max_spacing + 1e-12


def test_respace_splits_long_and_merges_short_segments():
    nodes = np.array([[0, 0, 0], [0.02, 0, 0], [1.5, 0, 0], [1.52, 0, 0], [1.6, 0, 0], [3.0, 0, 0]])
    out = respace(nodes, 0.1, 0.4)
    s = np.linalg.norm(np.diff(out, axis=0), axis=1)
    assert s.min() >= 0.1 and s.max() <= 0.4
    np.testing.assert_array_equal(out[[0, -1]], nodes[[0, -1]])


def test_moving_obstacle_makes_the_band_react_at_a_larger_distance():
    state = initial_band(np.array([[0.0, 0, 0], [10.0, 0, 0]]), PARAMS)
    gap = 1.5  # sphere surface 1.5 m from the straight band: beyond d0 = 1 m
    still = ObstacleSet([Sphere(id=1, pose=Pose([5.0, 1.0 + gap, 0.0]), radius=1.0)])
    moving = ObstacleSet([Sphere(id=1, pose=Pose([5.0, 1.0 + gap, 0.0]), radius=1.0, velocity=[0, 0, 2.0])])
    np.testing.assert_allclose(effective_d0(moving, PARAMS.d0, PARAMS.k_v), PARAMS.d0 + 2.0 * PARAMS.k_v)
    s_still, r_still = relax(state, still, PARAMS, 20)
    s_moving, _ = relax(state, moving, PARAMS, 20)
    assert np.abs(s_still.nodes[:, 1]).max() == 0.0 and r_still.status is BandStatus.CONVERGED
    assert s_moving.nodes[:, 1].min() < -0.05


def test_initial_band_resamples_the_tcp_polyline_at_the_node_spacing():
    pts = np.array([[0, 0, 0], [2.0, 0, 0], [2.0, 3.0, 0]])
    state = initial_band(pts, PARAMS)
    s = np.linalg.norm(np.diff(state.nodes, axis=0), axis=1)
    assert s.min() >= PARAMS.min_spacing and s.max() <= PARAMS.max_spacing
    np.testing.assert_array_equal(state.nodes[[0, -1]], pts[[0, -1]])
    assert np.all(np.isclose(state.nodes[:, 0], 2.0) | np.isclose(state.nodes[:, 1], 0.0))


@pytest.mark.parametrize('field, value', [('c_int', 0.0), ('alpha', float('nan')), ('max_spacing', 0.15),
                                          ('k_v', -1.0)])
def test_invalid_parameters_are_rejected_naming_the_field(field, value):
    with pytest.raises(BandError, match=f'BandParams.{field}'):
        BandParams.from_dict({field: value})


def test_invalid_state_is_rejected():
    with pytest.raises(BandError, match='finite'):
        BandState(np.array([[0, 0, 0], [np.nan, 0, 0]]))


def _mixed_obstacles(rng):
    return ObstacleSet([
        Sphere(id=1, pose=Pose([3.0, 0.4, 0.0]), radius=0.8, velocity=[0, 0.5, 0]),
        Box(id=2, pose=Pose([6.0, -0.5, 0.3], Rotation.random(random_state=rng).as_matrix()), size=[1, 1.5, 0.7]),
        Cylinder(id=3, pose=Pose([1.5, -3.0, 0.0], Rotation.from_euler('x', 90, degrees=True).as_matrix()),
                 radius=0.05, height=12.0),  # long power line across the path
        Plane(id=4, pose=Pose([0, 0, -1.2])),
        Sphere(id=5, pose=Pose([40.0, 0, 0]), radius=1.0)])


def test_reused_candidates_give_the_same_relaxation_as_a_fresh_selection_every_iteration():
    rng = np.random.default_rng(3)
    obs = _mixed_obstacles(rng)
    state = initial_band(np.array([[0.0, 0, 0], [9.0, 0, 0]]), PARAMS)
    new, report = relax(state, obs, PARAMS, 150)
    packed = pack_obstacles(obs)
    d0 = effective_d0(packed, PARAMS.d0, PARAMS.k_v)
    nodes = state.nodes
    for _ in range(report.iterations - (report.status is BandStatus.CONVERGED)):
        nodes, _ = band_step(nodes, packed, d0, PARAMS)  # candidates selected afresh each time
    np.testing.assert_allclose(new.nodes, nodes, atol=1e-12)


def test_candidates_cover_every_pair_within_d0_while_nodes_stay_within_the_margin():
    rng = np.random.default_rng(4)
    obs = _mixed_obstacles(rng)
    packed = pack_obstacles(obs)
    d0 = effective_d0(packed, PARAMS.d0, PARAMS.k_v)
    nodes = np.column_stack([np.linspace(0, 9, 40), np.zeros(40), np.zeros(40)])
    cand = select_candidates(nodes, packed, d0, margin=0.5)
    moved = nodes + rng.uniform(-1, 1, nodes.shape) * 0.28  # |delta| < 0.5
    assert cand.valid_for(moved) and not cand.valid_for(nodes + [0.0, 0.6, 0.0]) and not cand.valid_for(nodes[:-1])
    d, _ = point_distances(moved, packed)
    within = set(zip(*np.nonzero(d < d0)))
    covered = set(zip(cand.rows.tolist(), cand.pairs.columns.tolist()))
    assert within and within <= covered
    assert len(covered) < 0.5 * d.size  # the long cylinder and the far sphere are pruned per node
    np.testing.assert_allclose(external_forces(moved, packed, 10.0, d0, cand),
                               external_forces(moved, packed, 10.0, d0), atol=1e-12)
