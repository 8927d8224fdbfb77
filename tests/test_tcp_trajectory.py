"""TcpTrajectory: exact at samples, C1 velocity/acceleration between samples (finite differences), holds."""
import numpy as np
import pytest
from boom_core.geometry.orientation import Geodesic, exp_so3, log_so3
from boom_core.planning.spline import BezierSpline
from boom_core.planning.tcp_trajectory import PlanFollower, TcpTrajectory, blend_start_angular_velocity, quintic_hermite
from boom_core.planning.timing import TcpLimits, plan_time_law
from scipy.spatial.transform import Rotation

RNG = np.random.default_rng(8)


def _plan(dt=0.05, t0=2.0):
    th = np.linspace(0.0, 1.5, 8)
    nodes = np.stack([2 * np.cos(th), 2 * np.sin(th), 0.4 * th], 1)
    spline = BezierSpline.from_nodes(nodes)
    geo = Geodesic.between(Rotation.from_rotvec([0.1, 0.2, 0.3]).as_matrix(),
                           Rotation.from_rotvec([1.5, -0.4, 0.8]).as_matrix())
    law = plan_time_law(spline, TcpLimits(0.8, 1.0, 0.6, 0.8), geo.angle, t0=t0)
    return spline, law, geo, TcpTrajectory.from_plan(spline, law, geo, dt)


def _rates_fd(traj, t, h=1e-5):
    """World v, a, omega, omega_dot at t by central differences of the sampled pose and rates."""
    sp, sm = traj.state_at(t + h), traj.state_at(t - h)
    s = traj.state_at(t)
    w_skew = s.R.T @ (sp.R - sm.R) / (2 * h)
    omega = s.R @ np.array([w_skew[2, 1], w_skew[0, 2], w_skew[1, 0]])
    return ((sp.p - sm.p) / (2 * h), (sp.v - sm.v) / (2 * h), omega, (sp.omega - sm.omega) / (2 * h))


def test_quintic_hermite_meets_its_six_end_conditions():
    p0, v0, a0, p1, v1, a1 = RNG.normal(size=(6, 3))
    h = 0.37
    for tau, ref in ((0.0, (p0, v0, a0)), (h, (p1, v1, a1))):
        for got, want in zip(quintic_hermite(p0, v0, a0, p1, v1, a1, h, tau), ref):
            np.testing.assert_allclose(got, want, atol=1e-12)


def test_sample_is_exact_at_sample_times():
    _, _, _, traj = _plan()
    for k in [0, 1, 7, traj.n // 2, traj.n - 1]:
        st = traj.state_at(traj.t0 + traj.times[k])
        p, rot, v, a, w, wd = st.p, st.R, st.v, st.a, st.omega, st.omega_dot
        np.testing.assert_allclose(p, traj.positions[k], atol=1e-12)
        np.testing.assert_allclose(Rotation.from_matrix(rot).as_quat(canonical=True),
                                   Rotation.from_quat(traj.quaternions[k]).as_quat(canonical=True), atol=1e-12)
        for got, want in ((v, traj.velocities), (a, traj.accelerations), (w, traj.angular_velocities),
                          (wd, traj.angular_accelerations)):
            np.testing.assert_allclose(got, want[k], atol=1e-12)


def test_interpolated_rates_are_the_derivatives_of_the_interpolated_motion():
    _, _, _, traj = _plan(dt=0.1)
    ts = traj.t0 + RNG.uniform(0.02, traj.duration - 0.02, 40)
    for t in ts:
        s = traj.state_at(t)
        v_fd, a_fd, w_fd, wd_fd = _rates_fd(traj, t)
        np.testing.assert_allclose(s.v, v_fd, atol=1e-7)
        np.testing.assert_allclose(s.a, a_fd, atol=1e-6)
        np.testing.assert_allclose(s.omega, w_fd, atol=1e-7)
        np.testing.assert_allclose(s.omega_dot, wd_fd, atol=1e-6)



def test_start_blend_starts_at_the_given_angular_velocity_and_follows_the_bent_motion():
    """Oracle: the bent motion exp(dw f(t - t0)) R(t) computed from the unblended trajectory at dense
    times, f = tau (1 - tau/T)^3, its rates by central differences. The blended trajectory starts at
    the same pose with omega_start, follows the bent motion between its samples, and equals the
    original from t0 + T on."""
    _, _, _, traj = _plan(dt=0.1)
    omega_start = traj.angular_velocities[0] + np.array([0.05, -0.03, 0.04])
    dw, T = omega_start - traj.angular_velocities[0], 1.2
    blended = blend_start_angular_velocity(traj, omega_start, T)
    s0 = blended.state_at(traj.t0)
    np.testing.assert_allclose(s0.R, traj.state_at(traj.t0).R, atol=1e-12)
    np.testing.assert_allclose(s0.omega, omega_start, atol=1e-12)

    def bent(t):
        tau = min(max(t - traj.t0, 0.0), T)
        return exp_so3(dw * tau * (1.0 - tau / T) ** 3) @ traj.state_at(t).R

    h = 1e-5
    for t in traj.t0 + np.linspace(0.01, T + 0.3, 60):
        s = blended.state_at(t)
        assert np.linalg.norm(log_so3(s.R @ bent(t).T)) < 1e-5
        omega = log_so3(bent(t + h) @ bent(t - h).T) / (2 * h)
        np.testing.assert_allclose(s.omega, omega, atol=2e-4)
    for t in traj.t0 + np.linspace(T + 0.1, traj.duration, 30):
        a, b = blended.state_at(t), traj.state_at(t)
        np.testing.assert_allclose(a.R, b.R, atol=1e-12)
        np.testing.assert_allclose(a.omega, b.omega, atol=1e-12)
        np.testing.assert_allclose(a.p, b.p, atol=1e-12)
    worst = max(np.linalg.norm(log_so3(blended.state_at(t).R @ traj.state_at(t).R.T))
                for t in traj.t0 + np.linspace(0.0, T, 200))
    assert worst <= np.linalg.norm(dw) * 27 * T / 256 * (1 + 1e-3)

    # omega_dot at the samples inside the blend against a central difference of the analytic bent
    # omega' = dw f' + E omega: no worse than the unblended trajectory's own against its omega
    def bent_omega(t):
        tau = min(max(t - traj.t0, 0.0), T)
        x = 1.0 - tau / T
        return dw * x * x * (x - 3.0 * tau / T) + exp_so3(dw * tau * x ** 3) @ traj.state_at(t).omega

    h = 1e-5
    for k in np.flatnonzero((traj.times > 0.0) & (traj.times < T)):
        t = traj.t0 + traj.times[k]
        own = np.abs(traj.angular_accelerations[k] - (traj.state_at(t + h).omega - traj.state_at(t - h).omega) / (2 * h))
        fd = (bent_omega(t + h) - bent_omega(t - h)) / (2 * h)
        assert np.all(np.abs(blended.angular_accelerations[k] - fd) <= own + 1e-6)


def test_a_blend_longer_than_the_trajectory_extends_it_at_rest_and_keeps_the_blend_acceleration():
    """A 2 s trajectory joined over T = 5 s: held at its final position from 2 s to 5 s, angular
    velocity continuous at the start, the blend's own angular acceleration 6 |dw| / T at most, at rest
    at the (new) end with the original final orientation."""
    _, _, _, traj = _plan(dt=0.1)
    dw = np.array([0.04, 0.0, -0.03])
    blended = blend_start_angular_velocity(traj, traj.angular_velocities[0] + dw, traj.duration + 3.0, 0.1)
    assert blended.duration == pytest.approx(traj.duration + 3.0)
    assert np.max(np.diff(blended.times)) <= 0.1 + 1e-12
    np.testing.assert_allclose(blended.positions[blended.times >= traj.duration], traj.positions[-1][None].repeat(
        np.count_nonzero(blended.times >= traj.duration), 0), atol=0)
    end = blended.state_at(blended.t0 + blended.duration)
    np.testing.assert_allclose(end.R, traj.state_at(traj.t0 + traj.duration).R, atol=1e-12)
    assert np.abs(end.omega).max() < 1e-15 and np.abs(end.v).max() == 0.0
    extra = blended.angular_accelerations - np.vstack([traj.angular_accelerations,
                                                        np.zeros((blended.n - traj.n, 3))])
    assert np.max(np.linalg.norm(extra[traj.n:], axis=1)) <= 6 * np.linalg.norm(dw) / blended.duration + 1e-12
    with pytest.raises(ValueError, match='rest'):
        TcpTrajectory(t0=0.0, times=[0.0, 1.0], positions=np.zeros((2, 3)), quaternions=[[0, 0, 0, 1.0]] * 2,
                      velocities=[[0, 0, 0], [1.0, 0, 0]], accelerations=np.zeros((2, 3)),
                      angular_velocities=np.zeros((2, 3)), angular_accelerations=np.zeros((2, 3))
                      ).extended_at_rest(2.0, 0.1)

def test_velocity_and_acceleration_are_continuous_across_samples():
    _, _, _, traj = _plan(dt=0.1)
    eps = 1e-9
    for k in range(1, traj.n - 1, 3):
        t = traj.t0 + traj.times[k]
        left, right = traj.state_at(t - eps), traj.state_at(t + eps)
        for name in ('p', 'v', 'a', 'omega', 'omega_dot'):
            np.testing.assert_allclose(getattr(left, name), getattr(right, name), atol=1e-7, err_msg=name)
        np.testing.assert_allclose(left.R, right.R, atol=1e-8)


def test_interpolation_stays_close_to_the_planned_motion_between_samples():
    spline, law, geo, traj = _plan(dt=0.02)
    t = traj.t0 + np.linspace(0.0, traj.duration, 997)
    mu, _, _ = law.evaluate(t)
    for tk, mk in zip(t, mu):
        s = traj.state_at(tk)
        assert np.linalg.norm(s.p - spline(mk)) < 1e-5
        assert np.linalg.norm(log_so3(geo.rotation(mk).T @ s.R)) < 1e-5


def test_holds_final_pose_at_rest_after_the_end_and_first_pose_at_rest_before_the_start():
    _, _, _, traj = _plan()
    after = traj.state_at(traj.t0 + traj.duration + 5.0)
    np.testing.assert_allclose(after.p, traj.positions[-1], atol=0)
    for name in ('v', 'a', 'omega', 'omega_dot'):
        assert np.all(getattr(after, name) == 0.0)
    moving = traj.from_state_at(traj.t0 + 0.5 * traj.duration)
    assert np.linalg.norm(moving.velocities[0]) > 0.1
    before = moving.state_at(moving.t0 - 1.0)
    np.testing.assert_allclose(before.p, moving.positions[0], atol=0)
    assert np.all(before.v == 0.0) and np.all(before.a == 0.0) and np.all(before.omega == 0.0)


def test_from_state_at_continues_the_same_motion():
    _, _, _, traj = _plan(dt=0.05)
    t_cut = traj.t0 + 1.234
    rest = traj.from_state_at(t_cut)
    assert rest.t0 == t_cut and rest.times[0] == 0.0
    for t in t_cut + np.array([0.0, 0.01, 0.3, 2.0, rest.duration]):
        a, b = traj.state_at(t), rest.state_at(t)
        np.testing.assert_allclose(b.p, a.p, atol=1e-6)
        np.testing.assert_allclose(b.v, a.v, atol=1e-5)
        np.testing.assert_allclose(b.R, a.R, atol=1e-6)


def test_builder_samples_uniformly_at_most_dt_apart_and_ends_at_rest_at_the_law_end():
    _, law, _, traj = _plan(dt=0.05)
    assert traj.t0 == law.t0 and traj.duration == pytest.approx(law.duration, abs=1e-12)
    spacing = np.diff(traj.times)
    np.testing.assert_allclose(spacing, spacing[0], atol=1e-12)
    assert 0.05 * traj.n / (traj.n + 1) < spacing[0] <= 0.05
    assert np.all(traj.velocities[-1] == 0.0) and np.all(traj.angular_velocities[-1] == 0.0)


def test_invalid_samples_are_rejected_with_the_field_name():
    _, _, _, traj = _plan()
    kw = {f: getattr(traj, f) for f in ('t0', 'times', 'positions', 'quaternions', 'velocities', 'accelerations',
                                         'angular_velocities', 'angular_accelerations')}
    bad = dict(kw, positions=np.where(np.arange(traj.n)[:, None] == 3, np.nan, traj.positions))
    with pytest.raises(ValueError, match='positions'):
        TcpTrajectory(**bad)
    with pytest.raises(ValueError, match='times'):
        TcpTrajectory(**dict(kw, times=traj.times[::-1]))
    with pytest.raises(ValueError, match='quaternions'):
        TcpTrajectory(**dict(kw, quaternions=np.tile([0, 0, 0, 1.0], (traj.n, 1)) * (np.arange(traj.n) % 2)[:, None]
                             + np.tile([1.0, 0, 0, 0], (traj.n, 1)) * (1 - np.arange(traj.n) % 2)[:, None]))


def _replan_from(traj, t0):
    """A second trajectory that continues ``traj`` from trajectory time t0 (as the planner does)."""
    return traj.from_state_at(t0)


def test_follower_executes_a_late_first_trajectory_from_its_start():
    traj = _plan(t0=2.0)[3]
    follower = PlanFollower(0.2, 0.25, 0.3)
    follower.push(traj, now=5.0)           # received 3 s after its start time
    assert follower.clock == traj.t0
    np.testing.assert_allclose(follower.sample().p, traj.positions[0])


def test_follower_switches_at_the_new_t0_on_its_own_clock_continuously():
    traj = _plan(t0=0.0)[3]
    follower = PlanFollower(0.2, 0.25, 0.3)
    follower.push(traj, now=0.0)
    for _ in range(100):                   # the controller's time scaling: clock at half speed
        follower.advance(0.005)
    new = _replan_from(traj, 1.0)          # planned to start at trajectory time 1.0 s
    follower.push(new, now=1.0)
    assert follower.active is traj         # the clock (0.5 s) has not reached the new t0 yet
    while follower.clock < 1.0 - 1e-12:
        assert follower.active is traj
        follower.advance(0.002)
    assert follower.active is new
    # the switch is seamless: the new plan continues the old one at the follower's clock
    a, b = follower.sample(), traj.state_at(follower.clock)
    for name in ('p', 'R', 'v', 'a', 'omega', 'omega_dot'):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-6)


def test_a_newer_trajectory_supersedes_queued_ones_that_start_later():
    traj = _plan(t0=0.0)[3]
    follower = PlanFollower(0.2, 0.25, 0.3)
    follower.push(traj, now=0.0)
    later, earlier = traj.from_state_at(3.0), traj.from_state_at(2.0)
    follower.push(later, now=0.1)
    follower.push(earlier, now=0.2)
    follower.advance(2.5)
    assert follower.active is earlier      # 'later' was dropped: it started after 'earlier'
    follower.advance(100.0)
    assert follower.done
    follower.clear()
    assert follower.sample() is None


def test_start_offset_is_the_distance_to_the_first_position():
    from boom_core.planning.tcp_trajectory import start_offset
    traj = type('T', (), {'positions': np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])})()
    assert start_offset(traj, [1.0, 2.0, 3.0]) == 0.0
    assert abs(start_offset(traj, [4.0, 6.0, 3.0]) - 5.0) < 1e-12      # 3-4-5


def test_a_restart_follows_the_new_trajectory_from_its_start_at_once_whatever_the_clock():
    traj = _plan(t0=0.0)[3]
    follower = PlanFollower(0.2, 0.25, 0.3)
    follower.push(traj, now=0.0)
    follower.advance(1.0)                  # then the clock stands still (a stopped controller)
    later = traj.from_state_at(3.0)        # starts after the stopped clock: queued, it would never start
    follower.push(later, now=1.0)
    assert follower.active is traj
    follower.restart(later)
    assert follower.active is later and follower.clock == later.t0
    np.testing.assert_allclose(follower.sample().p, later.positions[0])
    follower.advance(100.0)
    assert follower.done


def _other_plan(t0):
    """A trajectory on another path with another orientation change (not a continuation of _plan's)."""
    th = np.linspace(0.0, 1.2, 7)
    nodes = np.stack([1.5 * np.cos(th) + 0.3, 1.8 * np.sin(th) - 0.2, 0.2 - 0.3 * th], 1)
    spline = BezierSpline.from_nodes(nodes)
    geo = Geodesic.between(Rotation.from_rotvec([-0.2, 0.4, 0.1]).as_matrix(),
                           Rotation.from_rotvec([0.3, 0.9, -1.1]).as_matrix())
    law = plan_time_law(spline, TcpLimits(0.8, 1.0, 0.6, 0.8), geo.angle, t0=t0)
    return TcpTrajectory.from_plan(spline, law, geo, 0.05)


def _blend_case():
    from boom_core.planning.tcp_trajectory import SwitchBlend
    old, new = _plan(t0=0.0)[3], _other_plan(t0=0.5)
    t = 1.3
    return old, new, SwitchBlend.between(old.state_at(t), new.state_at(t), 0.2, 0.25, 0.3)


def _assert_states_equal(a, b, atol):
    for name in ('p', 'R', 'v', 'a', 'omega', 'omega_dot'):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=atol, err_msg=name)


def test_a_switch_blend_starts_at_the_old_setpoint_and_ends_on_the_new_trajectory():
    old, new, blend = _blend_case()
    assert blend is not None and blend.start == 1.3
    _assert_states_equal(blend.apply(new.state_at(1.3)), old.state_at(1.3), 1e-9)
    _assert_states_equal(blend.apply(new.state_at(blend.end)), new.state_at(blend.end), 1e-9)


def test_switch_blend_rates_are_the_derivatives_of_its_pose_and_velocities():
    old, new, blend = _blend_case()
    h = 1e-5
    for t in blend.start + blend.duration * np.array([0.05, 0.3, 0.55, 0.9]):
        sm, s, sp = (blend.apply(new.state_at(t + d)) for d in (-h, 0.0, h))
        w_skew = (sp.R - sm.R) / (2 * h) @ s.R.T
        np.testing.assert_allclose((sp.p - sm.p) / (2 * h), s.v, atol=1e-6)
        np.testing.assert_allclose((sp.v - sm.v) / (2 * h), s.a, atol=1e-5)
        np.testing.assert_allclose([w_skew[2, 1], w_skew[0, 2], w_skew[1, 0]], s.omega, atol=1e-6)
        np.testing.assert_allclose((sp.omega - sm.omega) / (2 * h), s.omega_dot, atol=1e-5)


def test_switch_blend_adds_no_more_acceleration_than_the_limit_beyond_the_acceleration_offset():
    from boom_core.planning.tcp_trajectory import quintic_basis
    old, new, blend = _blend_case()
    e_a = old.state_at(1.3).a - new.state_at(1.3).a
    # blend_time's bound: H0''|e|/T^2 + H1''|e_v|/T <= acc; the acceleration offset's basis is <= 1
    accel = [np.linalg.norm(quintic_basis(t)[2] @ blend.coefficients[:, :3])
             for t in np.linspace(0.0, blend.duration, 400)]
    assert max(accel) <= 0.25 + np.linalg.norm(e_a) + 1e-9
    assert blend.duration > 0.2        # the 0.2 s minimum would exceed the limit for this offset


def test_follower_blends_a_plan_that_arrives_after_its_start_time_instead_of_jumping():
    traj = _plan(t0=0.0)[3]
    follower = PlanFollower(0.2, 0.25, 0.3)
    follower.push(traj, now=0.0)
    dt = 0.002
    while follower.clock < 1.3 - 1e-12:
        follower.advance(dt)
    late = _other_plan(t0=1.0)          # its start time passed 0.3 s ago (a loaded planner)
    jump = np.linalg.norm(traj.state_at(follower.clock).p - late.state_at(follower.clock).p)
    assert jump > 0.1                   # what switching outright would do
    before = follower.sample()
    follower.push(late, now=1.3)
    assert follower.active is late
    _assert_states_equal(follower.sample(), before, 1e-9)
    assert follower.switches == 1 and follower.blended == 1
    assert abs(follower.largest_lateness - 0.3) < dt and abs(follower.largest_offset - jump) < 1e-9
    # the setpoint moves continuously: no step larger than its own speed allows
    prev = follower.sample()
    while True:
        follower.advance(dt)
        s = follower.sample()
        assert np.linalg.norm(s.p - prev.p) <= dt * max(np.linalg.norm(s.v), np.linalg.norm(prev.v)) + 1e-6
        prev = s
        if follower.clock >= 1.3 + 0.2 and follower._blend is None:
            break
    _assert_states_equal(follower.sample(), late.state_at(follower.clock), 1e-12)
    follower.advance(100.0)
    assert follower.done


def test_follower_does_not_report_done_before_the_switch_blend_has_ended():
    from boom_core.geometry.orientation import quat_to_matrix
    traj = _plan(t0=0.0)[3]
    follower = PlanFollower(0.2, 0.25, 0.3)
    follower.push(traj, now=0.0)
    follower.advance(1.0)
    hold = TcpTrajectory.hold(0.5, traj.positions[-1], quat_to_matrix(traj.quaternions[-1]))
    follower.push(hold, now=1.0)                   # late, and it ends (at rest) before its blend
    assert follower.active is hold and follower.blended == 1
    end = follower._blend.end
    follower.advance(end - follower.clock - 0.01)
    assert not follower.done
    follower.advance(0.02)
    assert follower.done
    _assert_states_equal(follower.sample(), hold.state_at(follower.clock), 1e-12)
