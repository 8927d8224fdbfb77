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
from scipy.spatial.transform import Rotation, Slerp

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


# ---------------------------------------------------------------- in-place tasks (issue 15, item 1)

def _in_place(model, goal_position, goal_rotation, obstacles=None, updates=3):
    """Plan from the home pose to (goal_position, goal_rotation); (planner, first published update)."""
    p0, r0 = forward_tcp(model, model.q_home)
    planner = Planner(model, PlannerParams.from_dict({}, model))
    planner.set_task(Pose(p0, r0), Pose(goal_position, goal_rotation), np.vstack([p0, goal_position]),
                     seeds=[model.q_home])
    _, published, _ = _run(planner, obstacles or ObstacleSet(), updates=updates)
    assert published, 'nothing published'
    return planner, published[0]


def _rotations(traj, n=400):
    return np.array([traj.state_at(t).R for t in traj.t0 + np.linspace(0.0, traj.duration, n)])


def _trapezoid_duration(angle, v, a):
    """Rest-to-rest time over ``angle`` at speed limit v and acceleration limit a (closed form)."""
    return angle / v + v / a if angle >= v * v / a else 2.0 * math.sqrt(angle / a)


def test_a_goal_at_the_start_position_with_another_orientation_is_a_pure_rotation_along_the_geodesic(model):
    p0, r0 = forward_tcp(model, model.q_home)
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    goal_r = Rotation.from_rotvec(2.0 * axis).as_matrix() @ r0          # 2 rad about a world axis
    _, update = _in_place(model, p0, goal_r)
    traj = update.trajectory
    assert update.status is PlanStatus.OK
    np.testing.assert_allclose(traj.positions, np.broadcast_to(p0, traj.positions.shape), rtol=0, atol=1e-12)
    assert np.abs(traj.velocities).max() == 0.0 and np.abs(traj.accelerations).max() == 0.0
    rots = _rotations(traj)
    np.testing.assert_allclose(rots[0], r0, atol=1e-12)
    np.testing.assert_allclose(rots[-1], goal_r, atol=1e-9)
    # one rotation about one axis: every relative rotation R R0^T is about the world axis, its angle
    # grows monotonically, and the orientation equals scipy's slerp at that angle's fraction
    rel = Rotation.from_matrix(rots) * Rotation.from_matrix(r0).inv()
    rotvec = rel.as_rotvec()
    angle = np.linalg.norm(rotvec, axis=1)
    moving = angle > 1e-6
    np.testing.assert_allclose(rotvec[moving] / angle[moving, None], np.broadcast_to(axis, rotvec[moving].shape),
                               atol=1e-9)
    assert np.all(np.diff(angle) >= -1e-12) and angle[-1] == pytest.approx(2.0, abs=1e-9)
    slerp = Slerp([0.0, 1.0], Rotation.from_matrix([r0, goal_r]))(angle / 2.0).as_matrix()
    np.testing.assert_allclose(rots, slerp, atol=1e-9)
    # timed by the angular limits alone: the trapezoid of ang_vel / ang_acc (the grid's slack 1 %)
    lim = model.tcp_limits
    assert np.linalg.norm(traj.angular_velocities, axis=1).max() <= lim['ang_vel'] * (1 + 1e-9)
    assert np.linalg.norm(traj.angular_accelerations, axis=1).max() <= lim['ang_acc'] * (1 + 1e-9)
    t_ref = _trapezoid_duration(2.0, lim['ang_vel'], lim['ang_acc'])
    assert t_ref <= traj.duration <= 1.01 * t_ref


@pytest.mark.parametrize('world_axis, turn_about', [
    ([0.0, 0.0, -1.0], [0.0, 0.0, 1.0]),       # a half turn about the vertical: counter-clockwise from above
    ([0.3, -0.9, 0.3], [-0.3, 0.9, -0.3]),     # the largest component (y) decides
    ([-1.0, 1.0, 0.0], [1.0, -1.0, 0.0]),      # tied |x| = |y|: x decides
])
def test_exactly_pi_turns_about_the_axis_of_the_rule_whichever_sign_the_goal_was_built_with(model, world_axis,
                                                                                           turn_about):
    p0, r0 = forward_tcp(model, model.q_home)
    u = np.asarray(world_axis) / np.linalg.norm(world_axis)
    expected = np.asarray(turn_about) / np.linalg.norm(turn_about)
    for sign in (1.0, -1.0):                    # R(u, pi) = R(-u, pi): the same goal, other rounding
        goal_r = Rotation.from_rotvec(sign * np.pi * u).as_matrix() @ r0
        _, update = _in_place(model, p0, goal_r)
        traj = update.trajectory
        rots = _rotations(traj)
        np.testing.assert_allclose(rots[-1], goal_r, atol=1e-9)
        rel = (Rotation.from_matrix(rots[1:]) * Rotation.from_matrix(r0).inv()).as_rotvec()
        ang = np.linalg.norm(rel, axis=1)
        inner = (ang > 1e-6) & (ang < np.pi - 1e-6)
        np.testing.assert_allclose(rel[inner] / ang[inner, None], np.broadcast_to(expected, rel[inner].shape),
                                   atol=1e-9)
        # half way: a quarter turn about that axis (scipy), not about the opposite one
        mid = traj.state_at(traj.t0 + 0.5 * traj.duration).R
        np.testing.assert_allclose(mid, Rotation.from_rotvec(0.5 * np.pi * expected).as_matrix() @ r0, atol=1e-9)
        omega = traj.angular_velocities[np.linalg.norm(traj.angular_velocities, axis=1) > 1e-9]
        np.testing.assert_allclose(omega / np.linalg.norm(omega, axis=1)[:, None],
                                   np.broadcast_to(expected, omega.shape), atol=1e-9)


def test_near_zero_translations_plan_and_tend_continuously_to_the_pure_rotation(model):
    p0, r0 = forward_tcp(model, model.q_home)
    goal_r = Rotation.from_rotvec([0.0, 0.0, 1.2]).as_matrix() @ r0
    direction = np.array([0.6, 0.0, 0.8])
    lim = model.tcp_limits
    durations = {}
    for d in (1e-2, 1e-4, 1e-6, 1e-9, 1e-12, 0.0):
        _, update = _in_place(model, p0 + d * direction, goal_r)
        traj = update.trajectory
        np.testing.assert_allclose(traj.positions[-1], p0 + d * direction, atol=1e-12)
        np.testing.assert_allclose(_rotations(traj, 3)[-1], goal_r, atol=1e-9)
        # the TCP stays on the short segment, within the limits
        off = traj.positions - p0
        assert np.linalg.norm(off, axis=1).max() <= d * (1 + 1e-6) + 1e-12
        assert np.linalg.norm(traj.velocities, axis=1).max() <= lim['vel'] * (1 + 1e-9)
        assert np.linalg.norm(traj.accelerations, axis=1).max() <= lim['acc'] * (1 + 1e-9)
        assert np.linalg.norm(traj.angular_velocities, axis=1).max() <= lim['ang_vel'] * (1 + 1e-9)
        # smooth: the sampled velocities are the derivatives of the sampled poses (central differences)
        h = 1e-4
        for t in traj.t0 + np.linspace(0.05, 0.95, 7) * traj.duration:
            a, b, c = traj.state_at(t - h), traj.state_at(t), traj.state_at(t + h)
            np.testing.assert_allclose((c.p - a.p) / (2 * h), b.v, rtol=1e-3, atol=1e-9)  # 1e-9: rounding at 22 m
            w = Rotation.from_matrix(c.R @ a.R.T).as_rotvec() / (2 * h)
            np.testing.assert_allclose(w, b.omega, atol=1e-6)
        durations[d] = traj.duration
    ds = sorted(durations)
    # continuity at 0: the durations approach the pure rotation's, already equal for small d
    assert durations[1e-12] == pytest.approx(durations[0.0], rel=1e-9)
    assert durations[1e-6] == pytest.approx(durations[0.0], rel=1e-6)
    assert all(durations[a] <= durations[b] + 1e-9 for a, b in zip(ds, ds[1:]))
    assert durations[0.0] == pytest.approx(_trapezoid_duration(1.2, lim['ang_vel'], lim['ang_acc']), rel=0.01)


def test_the_start_pose_as_the_goal_is_a_hold_at_rest_and_then_done(model):
    p0, r0 = forward_tcp(model, model.q_home)
    planner, update = _in_place(model, p0, r0)
    traj = update.trajectory
    assert traj.n == 1 and traj.duration == 0.0
    s = traj.state_at(traj.t0 + 5.0)
    np.testing.assert_array_equal(s.p, p0)
    np.testing.assert_allclose(s.R, r0, atol=1e-12)
    assert not np.any(s.v) and not np.any(s.omega)
    _, _, last = _run(planner, ObstacleSet(), t=1.0, updates=2)
    assert last.status is PlanStatus.DONE
    # a tiny translation without rotation is a (short) motion, not an error
    _, update = _in_place(model, p0 + [1e-7, 0.0, 0.0], r0)
    assert update.trajectory.duration > 0.0 and np.all(np.isfinite(update.trajectory.accelerations))


# ---------------------------------------------------------------- unreachable goals (issue 15, item 2)

def test_a_goal_beyond_the_reach_radius_is_unreachable_and_nothing_is_planned(model):
    p0, r0 = forward_tcp(model, model.q_home)
    goal = np.array([21.1, 8.9, 20.0])                 # 30.4 m from the base
    planner = Planner(model, PlannerParams.from_dict({}, model))
    reach = planner.set_task(Pose(p0, r0), Pose(goal, r0), np.vstack([p0, goal]), seeds=[model.q_home])
    assert not reach.reachable and reach.seeds_tried == 0
    _, published, last = _run(planner, ObstacleSet(), updates=10)
    assert not published and planner.trajectory is None
    assert last.status is PlanStatus.UNREACHABLE
    assert last.reason.startswith('goal unreachable: ') and 'beyond the reach of 27.64 m' in last.reason


def test_a_goal_inside_the_radius_but_outside_the_workspace_is_unreachable_after_the_ik_seeds(model, kin):
    """The oracle: the farthest TCP position along the goal's direction, maximised by SLSQP over the
    joint limits (another solver than the check's), is nearer than the goal."""
    from scipy.optimize import minimize
    from boom_core.planning.reachability import reach_radius
    goal = np.array([26.6, 0.0, 1.0])
    centre, radius = reach_radius(model)
    assert np.linalg.norm(goal - centre) < radius
    direction = goal / np.linalg.norm(goal)

    def along(q):
        kin.update(q)
        return -kin.tcp_position() @ direction
    rng = np.random.default_rng(5)
    farthest = -min(minimize(along, model.q_min + rng.random(12) * (model.q_max - model.q_min), method='SLSQP',
                             bounds=list(zip(model.q_min, model.q_max))).fun for _ in range(6))
    assert farthest < np.linalg.norm(goal) - 0.1
    p0, r0 = forward_tcp(model, model.q_home)
    planner = Planner(model, PlannerParams.from_dict({}, model))
    reach = planner.set_task(Pose(p0, r0), Pose(goal, r0), np.vstack([p0, goal]), seeds=[model.q_home])
    assert not reach.reachable and reach.seeds_tried >= 3
    _, published, last = _run(planner, ObstacleSet(), updates=3)
    assert not published and last.status is PlanStatus.UNREACHABLE
    assert 'no configuration within the joint limits reaches the goal pose' in last.reason


# ---------------------------------------------------------------- no trajectory kept into a conflict (item 3)

def test_an_obstacle_onto_the_setpoint_stops_the_tcp_as_fast_as_the_limits_allow(model, task):
    """The obstacle jumps onto the point the setpoint reaches at the next trajectory start: no stop
    before the conflict exists any more, and the planner must not keep the trajectory into it."""
    params = PlannerParams.from_dict({}, model)
    obstacles = ObstacleSet([Sphere(id=6, pose=Pose([0.0, 0.0, -60.0]), radius=0.3)])
    planner = _planner(model, task)
    t, published, _ = _run(planner, obstacles, updates=60)      # 3 s: the TCP is moving
    active = planner.trajectory
    t_start = t + params.lead_time
    at = active.state_at(t_start)
    assert np.linalg.norm(at.v) > 0.1
    obstacles.move(6, Pose(at.p + [0.0, 0.0, 0.1]))
    u = planner.update(t, obstacles)
    assert u.status is PlanStatus.BLOCKED, u.reason
    assert 'the setpoint is within the margin: stopping as fast as the limits allow' in u.reason
    assert 'kept' not in u.reason
    stop = u.trajectory
    assert stop is not None and stop.t0 == pytest.approx(t_start)
    a, b = active.state_at(stop.t0), stop.state_at(stop.t0)
    np.testing.assert_allclose(b.p, a.p, atol=1e-6)
    np.testing.assert_allclose(b.v, a.v, atol=1e-6)
    assert np.abs(stop.velocities[-1]).max() < 1e-9
    assert np.linalg.norm(stop.accelerations, axis=1).max() <= model.tcp_limits['acc'] * (1 + 1e-9)
    # close to the shortest stop: the braking distance v^2 / (2 a) at the norm limit is a lower bound
    speed = np.linalg.norm(a.v)
    travelled = np.sum(np.linalg.norm(np.diff(_dense_positions(stop), axis=0), axis=1))
    assert speed ** 2 / (2 * model.tcp_limits['acc']) <= travelled <= 3.0 * math.sqrt(3.0) * speed ** 2 / (
        2 * model.tcp_limits['acc'])
    # the stop is kept while it runs (not replanned at every update), and ends at rest
    _, later, last = _run(planner, obstacles, t=t + DT, updates=40)
    assert not later and last.status is PlanStatus.BLOCKED


def test_a_goal_trajectory_into_a_new_obstacle_is_not_kept_when_the_clear_band_cannot_be_timed(model, task,
                                                                                                monkeypatch):
    """The band clears a new obstacle on the path within one update, but its trajectory cannot be timed
    (forced here: every goal trajectory fails the time law): the active trajectory, which meets the
    obstacle within conflict_horizon, is not kept; the boom stops along it before the obstacle."""
    from boom_core.planning import planner as planner_module
    from boom_core.planning.timing import TimeLawError
    params = PlannerParams.from_dict({'iterations_per_update': 1000}, model)    # the band clears at once
    obstacles = ObstacleSet([Sphere(id=7, pose=Pose([0.0, 0.0, -60.0]), radius=0.2)])
    planner = _planner(model, task, iterations_per_update=1000)
    t, _, _ = _run(planner, obstacles, updates=40)
    active = planner.trajectory
    ahead = active.state_at(t + params.lead_time + 2.5).p
    obstacles.move(7, Pose(ahead))
    assert planner_module.trajectory_clearance(active, obstacles)[0] < params.safety_margin
    goal_rotation = task[1].rotation
    real = planner_module.build_trajectory

    def untimeable_goal(t0, nodes, velocity, rot_start, rot_goal, params, omega=None):
        if np.array_equal(rot_goal, goal_rotation):
            raise TimeLawError('forced: the new band cannot be timed')
        return real(t0, nodes, velocity, rot_start, rot_goal, params, omega)
    monkeypatch.setattr(planner_module, 'build_trajectory', untimeable_goal)
    u = planner.update(t, obstacles)
    assert u.clearance >= params.safety_margin, u.reason           # the band itself is clear
    assert u.status is PlanStatus.BLOCKED and 'the active trajectory comes within the margin' in u.reason, u.reason
    assert 'cannot be timed' in u.reason and 'stopping' in u.reason
    stop = u.trajectory
    assert np.abs(stop.velocities[-1]).max() < 1e-9
    assert _clearance(_dense_positions(stop), obstacles) >= params.safety_margin - 1e-3
    a, b = active.state_at(stop.t0), stop.state_at(stop.t0)
    np.testing.assert_allclose(b.p, a.p, atol=1e-6)
    np.testing.assert_allclose(b.v, a.v, atol=1e-6)


def test_a_group_the_tcp_link_may_touch_is_ignored_by_the_band_and_others_are_not(model, task):
    """Allowed contacts (boom_core.world.allowed_contacts): a sphere of group 'facade' on the path
    deforms the band unless the task allows the TCP link on the facade; then the path stays straight."""
    from boom_core.world.allowed_contacts import default_allowed_contacts
    start, goal = task
    mid = 0.5 * (start.position + goal.position)
    obstacles = ObstacleSet([Sphere(id=4, pose=Pose(mid + [0.0, 0.0, 0.2]), radius=0.7, group='facade')])
    straight = np.linalg.norm(goal.position - start.position)

    def path_length(planner):
        _, published, last = _run(planner, obstacles)
        pts = _dense_positions(published[-1].trajectory)
        return np.linalg.norm(np.diff(pts, axis=0), axis=1).sum(), last

    counted, last = path_length(_planner(model, task))
    assert counted > straight + 0.1 and math.isfinite(last.clearance)
    allowed = Planner(model, PlannerParams.from_dict({}, model),
                      allowed=default_allowed_contacts().with_pairs([(model.tcp_link, 'facade')]))
    allowed.set_task(start, goal, np.vstack([start.position, goal.position]))
    ignored, last = path_length(allowed)
    assert ignored == pytest.approx(straight, abs=1e-3) and last.clearance == math.inf and last.status is PlanStatus.OK


def test_a_replan_at_a_plan_time_before_the_active_start_continues_the_active_motion_not_its_hold(model, task):
    """The planner's time is the controller's clock (extrapolated between reports): it can go back
    by a few ms. A replan then must not start before the active trajectory's t0, where that one
    only holds its first pose at rest while the controller is still moving along the previous one."""
    obstacles = ObstacleSet([Sphere(id=2, pose=Pose([0.0, 0.0, -60.0]), radius=0.6)])
    planner = _planner(model, task)
    t, published, _ = _run(planner, obstacles, updates=30)
    first = published[0].trajectory
    ahead = first.state_at(t + 6.0).p
    obstacles.move(2, Pose(ahead + [0.0, 0.1, 0.1]), velocity=[0.0, 0.0, 0.0])
    _, later, _ = _run(planner, obstacles, t=t + 2.0, updates=60, until=lambda u: u.trajectory is not None)
    active = later[0].trajectory
    assert np.linalg.norm(active.velocities[0]) > 0.05           # replanned while moving
    obstacles.move(2, Pose(ahead + [0.0, -0.4, 0.3]), velocity=[0.0, 0.0, 0.0])
    lead = PlannerParams.from_dict({}, model).lead_time
    back = active.t0 - lead - 0.03                                # 30 ms before: t_now + lead < t0
    _, again, _ = _run(planner, obstacles, t=back, updates=60, until=lambda u: u.trajectory is not None)
    new = again[0].trajectory
    assert new.t0 >= active.t0
    a, b = active.state_at(new.t0), new.state_at(new.t0)
    np.testing.assert_allclose(b.p, a.p, rtol=0, atol=1e-6)
    np.testing.assert_allclose(b.v, a.v, rtol=0, atol=1e-6)
    assert np.linalg.norm(new.velocities[0]) > 0.05             # not a start from rest
