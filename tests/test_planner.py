"""Planner orchestration (boom_core.planning.planner): band -> spline -> time law -> trajectory, replanning, BLOCKED."""
import math

import numpy as np
import pytest
from boom_core.world.distances import point_distances
from boom_core.robot.kinematics import forward_tcp
from boom_core.world.obstacles import ObstacleSet, Pose, Sphere
from boom_core.planning.planner import (
    Planner,
    PlannerError,
    PlannerParams,
    PlanStatus,
    band_deviation,
    initial_band_from_joint_line,
    remaining_band,
)
from scipy.spatial.transform import Rotation

DT = 0.05  # s between updates (20 Hz)


@pytest.fixture(scope='module')
def task(model):
    """Straight 6 m TCP motion from the home pose with a 0.4 rad rotation."""
    p0, r0 = forward_tcp(model, model.q_home)
    p1 = p0 + np.array([-2.0, 5.5, -1.5])
    r1 = r0 @ Rotation.from_rotvec([0.0, 0.0, 0.4]).as_matrix()
    return Pose(p0, r0), Pose(p1, r1)


def _planner(model, task, **overrides):
    planner = Planner(model, PlannerParams.from_dict(overrides, model))
    start, goal = task
    planner.set_task(start, goal, np.vstack([start.position, goal.position]))
    return planner


def _run(planner, obstacles, t=0.0, updates=40, until=None):
    """Updates every DT; returns (t, [updates with a new trajectory], last update)."""
    published, u = [], None
    for _ in range(updates):
        u = planner.update(t, obstacles)
        if u.trajectory is not None:
            published.append(u)
        t += DT
        if until is not None and until(u):
            break
    return t, published, u


def _clearance(points, obstacles):
    return point_distances(np.asarray(points).reshape(-1, 3), obstacles)[0].min()


def _dense_positions(traj, n=2000):
    return np.array([traj.state_at(t).p for t in traj.t0 + np.linspace(0.0, traj.duration, n)])


def test_free_straight_line_goes_from_start_to_goal_at_rest_within_the_limits(model, task):
    planner = _planner(model, task)
    _, published, last = _run(planner, ObstacleSet())
    assert published and published[0].status is PlanStatus.OK and last.status is PlanStatus.OK
    traj = published[0].trajectory
    start, goal = task
    np.testing.assert_allclose(traj.positions[0], start.position, atol=1e-12)
    np.testing.assert_allclose(traj.positions[-1], goal.position, atol=1e-9)
    np.testing.assert_allclose(Rotation.from_quat(traj.quaternions[-1]).as_matrix(), goal.rotation, atol=1e-9)
    for arr in (traj.velocities, traj.angular_velocities):
        assert np.abs(arr[0]).max() < 1e-12 and np.abs(arr[-1]).max() < 1e-9
    lim = model.tcp_limits
    assert np.linalg.norm(traj.velocities, axis=1).max() <= lim['vel'] * (1 + 1e-9)
    assert np.linalg.norm(traj.accelerations, axis=1).max() <= lim['acc'] * (1 + 1e-9)
    assert np.linalg.norm(traj.angular_velocities, axis=1).max() <= lim['ang_vel'] * (1 + 1e-9)
    # duration vs the trapezoid oracle: no faster than cruising at vel all the way, no slower than
    # a trapezoid with the per-axis acceleration box acc / sqrt(3) (plus discretisation slack)
    length = np.linalg.norm(goal.position - start.position)
    a_box = lim['acc'] / math.sqrt(3.0)
    assert traj.duration >= length / lim['vel']
    assert traj.duration <= 1.1 * (length / lim['vel'] + lim['vel'] / a_box)
    # the path is the straight segment
    seg = goal.position - start.position
    off = np.cross(traj.positions - start.position, seg / np.linalg.norm(seg))
    assert np.abs(off).max() < 1e-6


def test_sphere_on_the_path_is_avoided_by_band_and_trajectory(model, task):
    start, goal = task
    mid = 0.5 * (start.position + goal.position)
    obstacles = ObstacleSet([Sphere(id=4, pose=Pose(mid + [0.0, 0.0, 0.2]), radius=0.7)])
    params = PlannerParams.from_dict({}, model)
    planner = _planner(model, task)
    _, _, last = _run(planner, obstacles, updates=60)
    assert last.status in (PlanStatus.OK, PlanStatus.REPLANNED), last.reason
    assert last.clearance >= params.d0 - 0.05
    traj = planner.trajectory
    assert _clearance(traj.positions, obstacles) >= params.safety_margin
    assert _clearance(_dense_positions(traj), obstacles) >= params.safety_margin - 1e-3
    np.testing.assert_allclose(traj.positions[-1], goal.position, atol=1e-9)


def test_moving_an_obstacle_onto_the_path_replans_continuously(model, task):
    obstacles = ObstacleSet([Sphere(id=2, pose=Pose([0.0, 0.0, -60.0]), radius=0.6)])
    planner = _planner(model, task)
    t, published, _ = _run(planner, obstacles, updates=30)
    assert len(published) == 1
    first = published[0].trajectory
    ahead = first.state_at(t + 6.0).p
    obstacles.move(2, Pose(ahead + [0.0, 0.1, 0.1]), velocity=[0.0, 0.0, 0.0])
    _, later, last = _run(planner, obstacles, t=t, updates=60)
    assert any(u.status is PlanStatus.REPLANNED for u in later)
    prev = first
    for u in later:
        new = u.trajectory
        a, b = prev.state_at(new.t0), new.state_at(new.t0)
        np.testing.assert_allclose(b.p, a.p, rtol=0, atol=1e-6)
        np.testing.assert_allclose(b.v, a.v, rtol=0, atol=1e-6)
        np.testing.assert_allclose(b.R, a.R, rtol=0, atol=1e-9)
        np.testing.assert_allclose(b.omega, a.omega, rtol=0, atol=1e-9)      # the orientation blend
        prev = new
    assert np.linalg.norm(prev.velocities[0]) > 0.05            # replanned while moving
    params = PlannerParams.from_dict({}, model)
    assert _clearance(prev.positions, obstacles) >= params.safety_margin
    assert last.status in (PlanStatus.OK, PlanStatus.REPLANNED)


def test_goal_inside_an_obstacle_blocks_and_stops_at_rest_before_it(model, task):
    start, goal = task
    obstacles = ObstacleSet([Sphere(id=9, pose=Pose(goal.position + [0.3, 0.0, 0.0]), radius=0.9)])
    params = PlannerParams.from_dict({}, model)
    planner = _planner(model, task)
    _, published, last = _run(planner, obstacles, updates=20)
    assert last.status is PlanStatus.BLOCKED
    assert 'goal inside obstacle id 9' in last.reason
    traj = planner.trajectory
    assert published and all(u.status is PlanStatus.BLOCKED for u in published)
    assert np.abs(traj.velocities[-1]).max() < 1e-9
    assert _clearance(traj.positions[-1], obstacles) >= params.safety_margin
    assert _clearance(traj.positions, obstacles) >= params.safety_margin
    assert np.linalg.norm(traj.accelerations, axis=1).max() <= model.tcp_limits['acc'] * (1 + 1e-9)
    # it does go towards the goal, not stay home
    assert np.linalg.norm(traj.positions[-1] - start.position) > 0.5 * np.linalg.norm(goal.position - start.position)


def test_band_still_through_an_obstacle_after_the_patience_is_blocked_naming_it(model, task):
    start, goal = task
    centre = 0.5 * (start.position + goal.position)
    radius = 0.8 * np.linalg.norm(goal.position - centre)      # start and goal stay outside
    obstacles = ObstacleSet([Sphere(id=5, pose=Pose(centre), radius=radius)])
    params = PlannerParams.from_dict({'patience_updates': 3, 'iterations_per_update': 5}, model)
    planner = Planner(model, params)
    planner.set_task(start, goal, np.vstack([start.position, goal.position]))
    _, published, last = _run(planner, obstacles, updates=4)
    assert last.status is PlanStatus.BLOCKED
    assert 'band passes through obstacle id 5' in last.reason
    traj = published[-1].trajectory
    assert np.abs(traj.velocities[-1]).max() < 1e-9
    assert _clearance(traj.positions, obstacles) >= params.safety_margin


def test_joint_line_band_is_the_forward_kinematics_of_the_straight_joint_path(model):
    q0 = np.array(model.q_home)
    q1 = q0.copy()
    q1[6] += 0.3
    q1[1] -= 0.2
    nodes = initial_band_from_joint_line(model, q0, q1, 5)
    for i, s in enumerate(np.linspace(0.0, 1.0, 5)):
        np.testing.assert_allclose(nodes[i], forward_tcp(model, q0 + s * (q1 - q0))[0], atol=1e-12)
    bad = q1.copy()
    bad[0] = 99.0
    with pytest.raises(PlannerError, match=r'q_goal\[0\]'):
        initial_band_from_joint_line(model, q0, bad, 5)


def test_band_deviation_and_remaining_band_geometry():
    a = np.array([[0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0]])
    assert band_deviation(a, a + [0.0, 0.3, 0.0]) == pytest.approx(0.3)
    rest = remaining_band(a, np.array([1.4, 0.1, 0.0]))
    np.testing.assert_array_equal(rest, [[1.4, 0.1, 0.0], [2.0, 0.0, 0.0]])


@pytest.mark.parametrize('values, field', [
    ({'c_int': -1.0}, 'c_int'),
    ({'safety_margin': 2.0, 'd0': 1.0}, 'safety_margin'),
    ({'spline_kind': 'cubic'}, 'spline_kind'),
    ({'iterations_per_update': 0}, 'iterations_per_update'),
    ({'max_spacing': 0.3, 'min_spacing': 0.2}, 'max_spacing'),
    ({'bogus': 1.0}, 'bogus'),
    ({'vel': math.nan}, 'vel'),
])
def test_bad_parameters_are_refused_naming_the_field(model, values, field):
    with pytest.raises(PlannerError, match=field):
        PlannerParams.from_dict(values, model)


def test_tcp_limits_default_to_the_model(model):
    params = PlannerParams.from_dict({}, model)
    assert (params.vel, params.acc, params.ang_vel, params.ang_acc) == tuple(
        model.tcp_limits[k] for k in ('vel', 'acc', 'ang_vel', 'ang_acc'))
