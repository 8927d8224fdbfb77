"""boom_core.control.controller: one control step, closed loops in pure core (q integrated exactly, 500 Hz).

Oracles: the closed-form solution of the task error ODE e'' + Kd e' + Kp e = 0, a closed-form
sphere distance, the model limits, scipy's rotation log (via boom_core.geometry.orientation.log_so3).
"""
import numpy as np
import pytest
from boom_core.control import Controller, ControllerConfigError, ControllerParams, ControlStatus
from boom_core.control.task import tcp_error
from boom_core.control.terms.obstacle_slowdown import obstacle_scale
from boom_core.geometry.tcp_state import TcpState
from boom_core.robot.kinematics import Kinematics
from boom_core.robot.linkage import displacement
from boom_core.robot.model import load_model
from boom_core.geometry.orientation import exp_so3, log_so3
from boom_core.world.proximity import ProximityFlag, SensorDistances, no_obstacles

DT = 0.002


@pytest.fixture(scope='module')
def free(model):
    return no_obstacles(len(model.sensors))


def assert_command_in_limits(model, out):
    for x in (out.q_cmd, out.qd_cmd, out.qdd_cmd):
        assert x.shape == (12,) and np.all(np.isfinite(x))
    assert np.all(out.q_cmd >= model.q_min) and np.all(out.q_cmd <= model.q_max)
    assert np.all(np.abs(out.qd_cmd) <= model.qd_max + 1e-12)
    assert np.all(np.abs(out.qdd_cmd) <= model.qdd_max + 1e-12)


def sphere_sensors(points, centre, radius, sensing_range=10.0):
    """Closed-form SensorDistances of sensor points to one sphere (boom_core.world.proximity convention)."""
    diff = points - centre
    dist = np.linalg.norm(diff, axis=1)
    d = dist - radius
    vec = -diff / dist[:, None] * d[:, None]
    far = d > sensing_range
    flags = np.where(far, int(ProximityFlag.NO_OBSTACLE_IN_RANGE), 0) | np.where(
        d < 0, int(ProximityFlag.PENETRATION), 0)
    vec[far] = 0.0
    return SensorDistances(np.where(far, sensing_range, d), vec, np.where(far, -1, 0), flags)


def stretched_boom(model, beta3):
    """All macro joint angles 0 (boom straight along x), wrist at 0 except beta3."""
    q = np.array(model.q_home)
    q[:5] = displacement(model.linkages, np.zeros(5))
    q[6:] = 0.0
    q[8] = beta3
    return q


# ---------------------------------------------------------------- parameters

def test_params_from_dict_takes_defaults_and_validates_values():
    p = ControllerParams.from_dict({'kp': [1, 2, 3, 4, 5, 6], 'repulsion_gain': 2})
    np.testing.assert_allclose(p.kp, [1, 2, 3, 4, 5, 6])
    assert p.repulsion_gain == 2.0 and p.kd.shape == (6,) and not p.kp.flags.writeable
    assert ControllerParams.from_dict(p.to_dict()).to_dict() == p.to_dict()
    assert ControllerParams.defaults().to_dict() == ControllerParams.from_dict({}).to_dict()


@pytest.mark.parametrize('bad, field', [
    ({'kp': [1.0] * 5}, 'kp'),
    ({'kd': [1.0, 1.0, 1.0, float('nan'), 1.0, 1.0]}, 'kd'),
    ({'repulsion_gain': -1.0}, 'repulsion_gain'),
    ({'influence_distance': 'far'}, 'influence_distance'),
    ({'use_link_radius': 1}, 'use_link_radius'),
    ({'stop_distance': 2.0, 'slow_distance': 1.0}, 'stop_distance'),
    ({'gain': 1.0}, 'unknown'),
])
def test_params_from_dict_refuses_bad_values_naming_the_field(bad, field):
    with pytest.raises(ControllerConfigError, match=field):
        ControllerParams.from_dict(bad)


# ---------------------------------------------------------------- small functions

def test_tcp_error_rotation_part_equals_the_log_of_the_relative_rotation():
    rng = np.random.default_rng(0)
    for _ in range(20):
        r = exp_so3(rng.normal(size=3))
        r_des = exp_so3(rng.uniform(-1, 1, 3) * 1.5) @ r
        e = tcp_error(np.ones(3), r_des, np.zeros(3), r)
        np.testing.assert_allclose(e[:3], 1.0)
        np.testing.assert_allclose(e[3:], log_so3(r_des @ r.T), atol=1e-9)


def test_obstacle_scale_slows_only_sensors_that_approach():
    clearance = np.array([1.0, 1.0, 0.2, 3.0])
    rate = np.array([-0.1, 0.1, -0.1, -0.1])
    np.testing.assert_allclose([obstacle_scale(c, r, 1.5, 0.4) for c, r in zip(clearance, rate)],
                               [(1.0 - 0.4) / 1.1, 1.0, 0.0, 1.0])


# ---------------------------------------------------------------- tracking

def _closed_loop(ctrl, q, qd, setpoint_at, sensors_at, steps):
    """Pure-core loop: the drive is perfect (next measured state = command)."""
    outs = []
    for i in range(steps):
        t = i * DT
        out = ctrl.step(q, qd, setpoint_at(t), sensors_at(q), DT)
        outs.append(out)
        q, qd = out.q_cmd, out.qd_cmd
    return outs, q, qd


@pytest.mark.parametrize('kp, kd, fraction, kp_eff, kd_eff', [(4.0, 4.0, 1.0, 4.0, 4.0), (9.0, 3.0, 1.0, 9.0, 3.0),
                                                        (16.0, 8.0, 0.25, 4.0, 4.0)])
def test_tracking_error_decays_like_the_pd_error_dynamics(model, kin, free, kp, kd, fraction, kp_eff, kd_eff):
    """Step disturbance e0 (position and a small rotation) from rest: e(t) of the task solves
    e'' + kd e' + kp e = 0 exactly when the task is satisfied (closed form, e'(0) = 0); a setpoint at
    rest gets the rest gains (rest_gain_fraction f: f kp, sqrt(f) kd)."""
    params = ControllerParams.from_dict({'kp': [kp] * 6, 'kd': [kd] * 6, 'rest_gain_fraction': fraction})
    kp, kd = kp_eff, kd_eff
    ctrl = Controller(model, params)
    q = np.array(model.q_home)
    kin.update(q)
    p0, r0 = kin.tcp_position(), kin.tcp_rotation()
    e0 = np.array([0.04, -0.02, 0.03, 0.01, -0.02, 0.015])
    sp = TcpState.at_rest(p0 + e0[:3], exp_so3(e0[3:]) @ r0)
    w = np.sqrt(kp)
    zeta = kd / (2.0 * w)

    def analytic(t):
        if zeta < 1.0:
            wd = w * np.sqrt(1.0 - zeta ** 2)
            return np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta * w / wd * np.sin(wd * t))
        return (1.0 + w * t) * np.exp(-w * t)

    qq, qd = q, np.zeros(12)
    worst = 0.0
    for i in range(1500):
        out = ctrl.step(qq, qd, sp, free, DT)
        assert out.status is ControlStatus.OK and out.info['scale_limits'] == 1.0
        qq, qd = out.q_cmd, out.qd_cmd
        kin.update(qq)
        e = tcp_error(sp.p, sp.R, kin.tcp_position(), kin.tcp_rotation())
        worst = max(worst, float(np.max(np.abs(e - e0 * analytic((i + 1) * DT)))))
    assert worst < 0.02 * np.max(np.abs(e0))
    assert np.max(np.abs(e)) < 0.05 * np.max(np.abs(e0))


# ---------------------------------------------------------------- limits

def test_joint_limits_are_never_crossed_in_seeded_random_runs(model, kin, free):
    """Random starts (some axes next to a limit and moving towards it) and unreachable random
    setpoints: every command keeps q, qd, qdd in limits and qd_cmd changes by <= qdd_max dt."""
    span = model.q_max - model.q_min
    for seed in range(4):
        rng = np.random.default_rng(seed)
        ctrl = Controller(model)
        q = rng.uniform(model.q_min + 0.05 * span, model.q_max - 0.05 * span)
        qd = rng.uniform(-0.3, 0.3, 12) * model.qd_max
        edge = rng.choice(12, 4, replace=False)
        up = rng.random(4) < 0.5
        q[edge] = np.where(up, model.q_max[edge] - 0.02 * span[edge], model.q_min[edge] + 0.02 * span[edge])
        qd[edge] = np.where(up, 0.3, -0.3) * model.qd_max[edge]
        kin.update(q)
        sp = TcpState.at_rest(kin.tcp_position() + rng.normal(size=3) * 5.0,
                                 exp_so3(rng.normal(size=3)) @ kin.tcp_rotation())
        prev = ctrl.step(q, qd, sp, free, DT)
        statuses = set()
        for _i in range(1, 1200):
            out = ctrl.step(prev.q_cmd, prev.qd_cmd, sp, free, DT)
            assert_command_in_limits(model, out)
            assert np.all(np.abs(out.qd_cmd - prev.qd_cmd) <= model.qdd_max * DT * (1 + 1e-9))
            np.testing.assert_allclose(out.q_cmd, np.clip(prev.q_cmd + 0.5 * (prev.qd_cmd + out.qd_cmd) * DT,
                                                          model.q_min, model.q_max), atol=1e-12)
            statuses.add(out.status)
            prev = out
        assert ControlStatus.JOINT_LIMIT in statuses


def test_reference_integration_follows_a_lagging_and_a_stalled_drive(model, kin, free):
    """Commands integrate from the previous command (smooth for a drive with lag); the drift
    correction keeps the reference within max_lead (+ one step) of the measured position."""
    params = ControllerParams.defaults()
    ctrl = Controller(model, params)
    q = np.array(model.q_home)
    kin.update(q)
    sp = TcpState.at_rest(kin.tcp_position() + np.array([0.3, 0.2, -0.2]), kin.tcp_rotation())
    qm, qdm = q.copy(), np.zeros(12)
    tau = 0.15                      # first-order position lag of the "drive"
    prev = None
    for i in range(1500):
        out = ctrl.step(qm, qdm, sp, free, DT)
        assert_command_in_limits(model, out)
        assert np.all(np.abs(out.q_cmd - qm) <= params.max_lead + model.qd_max * DT + 1e-12)
        if prev is not None:
            assert np.all(np.abs(out.qd_cmd - prev.qd_cmd) <= model.qdd_max * DT
                          + model.qd_max * DT / params.drift_time + 1e-12)
        stalled = i >= 1000         # the drive stops moving
        qdm = np.zeros(12) if stalled else (out.q_cmd - qm) / tau
        qm = qm + qdm * DT
        prev = out
    assert np.max(np.abs(out.q_cmd - qm)) <= params.max_lead + 1e-9


# ---------------------------------------------------------------- obstacles

def _approach_run(model, kin, gain):
    """A sphere (r = 0.5 m) comes down onto arm3_b at 0.25 m/s and stops 0.2 m above its initial
    position; the TCP setpoint is fixed. Returns (smallest clearance, (largest, RMS) TCP error, statuses)."""
    ctrl = Controller(model, ControllerParams.from_dict({'repulsion_gain': gain}))
    radius = dict(zip(model.link_names, model.link_radii))
    link_r = np.array([radius[s.link] for s in model.sensors])
    q, qd = np.array(model.q_home), np.zeros(12)
    kin.update(q)
    sp = TcpState.at_rest(kin.tcp_position(), kin.tcp_rotation())
    start = kin.sensor_points()[7] + np.array([0.0, 0.0, 2.5])
    smallest, errs, statuses = np.inf, [], set()
    for i in range(5000):
        t = i * DT
        kin.update(q)
        sensors = sphere_sensors(kin.sensor_points(), start - np.array([0.0, 0.0, min(0.25 * t, 2.3)]), 0.5)
        out = ctrl.step(q, qd, sp, sensors, DT)
        q, qd = out.q_cmd, out.qd_cmd
        smallest = min(smallest, float(np.min(sensors.distance - link_r)))
        errs.append(out.info.get('pos_error', 0.0))
        statuses.add(out.status)
    return smallest, (max(errs), float(np.sqrt(np.mean(np.square(errs))))), statuses


def test_repulsion_keeps_an_approached_sensor_clear_while_the_tcp_holds_its_setpoint(model, kin):
    """Clearance stays above 0.3 m (it starts at 2.5 m, the sphere stops 0.2 m above the arm) and the TCP
    holds its setpoint to within the stack's tracking acceptance.

    Once the sphere presses on arm3_b, the repulsion drives the nullspace into the joint-limit box and the
    SNS scales the task (task_scale 0 for some periods): the TCP error in those phases depends on which
    axis saturates first, a discrete switch that round-off decides (a 1e-15 change of a summation order
    moves the peak between 1.8 and 5.6 mm over the 5000 steps). The bounds are therefore those a correct
    controller meets regardless of rounding: half the closed-loop acceptance of tests/test_sim.py
    (max 20 mm, RMS 5 mm), i.e. peak < 10 mm and RMS < 2.5 mm.
    """
    smallest, (err_max, err_rms), statuses = _approach_run(model, kin, 0.05)
    assert smallest > 0.3
    assert err_max < 10e-3 and err_rms < 2.5e-3
    assert ControlStatus.HALT_FOR_COLLISION not in statuses


def test_without_repulsion_the_same_approach_ends_in_a_collision_halt(model, kin):
    smallest, _, statuses = _approach_run(model, kin, 0.0)
    assert smallest < 0.0 and ControlStatus.HALT_FOR_COLLISION in statuses


def test_moving_towards_an_obstacle_scales_the_task_down_but_moving_away_does_not(model, kin):
    """arm3_b at a clearance halfway between stop_distance and slow_distance (the defaults), moving
    straight towards the obstacle: the requested scale is the ramp (c - stop) / (slow - stop) = 0.5;
    moving away: no slow-down. (Repulsion off: this close, eq. 4 alone would saturate the box.)"""
    params = ControllerParams.from_dict({'repulsion_gain': 0.0})
    clearance = 0.5 * (params.slow_distance + params.stop_distance)
    q = np.array(model.q_home)
    kin.update(q)
    pts, jacs = kin.sensor_points(), kin.sensor_jacobians()
    n = np.array([0.0, 0.0, 1.0])                  # obstacle below arm3_b
    centre = pts[7] - n * (clearance + 0.5 + 0.25)  # sphere radius 0.5, link radius 0.25
    # a joint velocity that moves arm3_b straight down (towards) / up (away)
    v_down = np.linalg.lstsq(jacs[7], -0.1 * n, rcond=None)[0]
    for qd, approaching in ((v_down, True), (-v_down, False)):
        ctrl = Controller(model, params)
        kin.update(q)
        sp = TcpState.at_rest(kin.tcp_position(), kin.tcp_rotation())
        out = ctrl.step(q, qd, sp, sphere_sensors(pts, centre, 0.5), DT)
        if approaching:
            # the target scale is the ramp; the time scale moves towards it at scale_rate
            assert out.status is ControlStatus.DECELERATE_NEAR_OBSTACLE
            assert out.info['scale_obstacle'] == pytest.approx(0.5, abs=0.02)
            assert out.task_scale == pytest.approx(1.0 - ctrl.params.scale_rate * DT)
        else:
            assert out.task_scale == 1.0 and out.status is not ControlStatus.DECELERATE_NEAR_OBSTACLE
            assert out.info['scale_obstacle'] == 1.0
        assert out.min_distance == pytest.approx(clearance, abs=0.02)


def _line_from_home(model, kin, speed, acc=0.0):
    """A straight TCP line straight down from the home pose, starting at ``speed`` [m/s] and accelerating
    at ``acc`` [m/s^2]: (q at home, joint velocity that already moves the TCP at ``speed``, direction u,
    reference(tau) as a TcpState)."""
    q = np.array(model.q_home)
    kin.update(q)
    p0, r0 = kin.tcp_position(), kin.tcp_rotation()
    u = np.array([0.0, 0.0, -1.0])                 # the TCP moves down, the arm with it
    qd = np.linalg.lstsq(kin.jacobian_tcp(), np.concatenate((u * speed, np.zeros(3))), rcond=None)[0]

    def reference(tau):
        return TcpState(tau, p0 + u * (speed * tau + 0.5 * acc * tau * tau), r0, u * (speed + acc * tau), u * acc,
                           np.zeros(3), np.zeros(3))

    return q, qd, u, reference


def test_the_tcp_tracks_the_time_scaled_reference_while_the_scale_changes(model, kin):
    """A straight line starting at 0.1 m/s and accelerating at 0.02 m/s^2 (the boom already moving with
    it), the trajectory clock advanced by task_scale * dt as the node does. arm3_b moves down towards a
    sphere 1.1 m below it: the obstacle scale target drops to ~0.6 at once and the time scale follows
    at scale_rate; after 6 s the sphere rises, the repulsion makes the arm retreat, and the scale goes
    back to 1.
    Oracle: the reference p(tau) with tau = sum of task_scale * dt. With s^2 a + s' v fed forward and s
    rate-limited the TCP stays within 1 mm of it (measured 0.07 mm; with s a instead of s^2 a 2.3 mm,
    with the s' v term removed 15 mm)."""
    q, qd, u, reference = _line_from_home(model, kin, 0.1, 0.02)
    centre = kin.sensor_points()[7] + u * (1.1 + 0.5 + 0.25)     # clearance 1.1 m below arm3_b
    # a slow-down zone reaching 1.5 m (stop at 0.4 m), so that the scale changes over seconds
    ctrl = Controller(model, ControllerParams.from_dict({'slow_distance': 1.5, 'stop_distance': 0.4}))
    tau = 0.0
    scales, errors = [], []
    for i in range(4000):
        kin.update(q)
        sensors = sphere_sensors(kin.sensor_points(), centre - u * max(0.0, (i - 3000) * DT * 0.3), 0.5)
        out = ctrl.step(q, qd, reference(tau), sensors, DT)
        assert out.status is not ControlStatus.HALT_FOR_COLLISION
        tau += out.task_scale * DT
        q, qd = out.q_cmd, out.qd_cmd
        kin.update(q)
        scales.append(out.task_scale)
        errors.append(float(np.linalg.norm(kin.tcp_position() - reference(tau).p)))
    scales = np.array(scales)
    assert scales.min() < 0.7 and scales[-1] > 0.99            # slowed down, then back to full speed
    assert np.max(np.abs(np.diff(scales))) <= ctrl.params.scale_rate * DT + 1e-12
    assert max(errors) < 1e-3


def test_a_brief_stale_input_barely_moves_the_time_scale_and_a_long_brake_ramps_up_from_rest(model, kin, free):
    """A straight line at a constant 0.1 m/s, no obstacles. One stale period (no sensor data) stops the
    trajectory clock for 2 ms and brakes for one period: the next step is back at scale 1 and the TCP
    stays within 10 mm of the reference (the one-period brake itself disturbs it). A 1.5 s stale phase
    brakes the boom to rest: the scale has decayed to 0 and ramps up at scale_rate afterwards, and the
    TCP converges to the reference again."""
    q, qd, _, reference = _line_from_home(model, kin, 0.1)
    ctrl = Controller(model)
    rate = ctrl.params.scale_rate
    tau, outs, errors = 0.0, [], []
    stale = {200} | set(range(1000, 1750))
    for i in range(4000):
        out = ctrl.step(q, qd, reference(tau), None if i in stale else free, DT)
        assert out.status is (ControlStatus.STALE_INPUT if i in stale else ControlStatus.OK)
        tau += out.task_scale * DT
        q, qd = out.q_cmd, out.qd_cmd
        kin.update(q)
        outs.append(out.task_scale)
        errors.append(float(np.linalg.norm(kin.tcp_position() - reference(tau).p)))
    assert max(errors[:200]) < 1e-3
    # the one-period joint-space brake itself disturbs the TCP (measured 6.7 mm); the scale is back at 1
    assert outs[201] == 1.0 and max(errors[200:1000]) < 10e-3
    np.testing.assert_allclose(outs[1750:1760], rate * DT * np.arange(1, 11), rtol=1e-9)
    assert errors[-1] < 1e-3


def test_penetration_halts_and_brakes(model, free):
    ctrl = Controller(model)
    q, qd = np.array(model.q_home), 0.5 * model.qd_max
    sp = None
    hit = SensorDistances(free.distance.copy(), free.vector.copy(), free.obstacle_id.copy(), free.flags.copy())
    hit.flags[3] = int(ProximityFlag.PENETRATION)
    hit.distance[3] = -0.05
    hit.vector[3] = [0.0, 0.0, 0.05]
    out = ctrl.step(q, qd, sp, hit, DT)
    assert out.status is ControlStatus.HALT_FOR_COLLISION and out.task_scale == 0.0
    assert np.all(np.abs(out.qd_cmd) < np.abs(qd))
    assert_command_in_limits(model, out)


# ---------------------------------------------------------------- singularities

def test_near_singular_configuration_decelerates_with_finite_bounded_acceleration(model, kin, free):
    """The stretched boom with the tool pitched to 1.5 rad (roll axis almost parallel to the slew
    axis) is near rank loss of J_tcp; an exactly singular configuration gives finite output too."""
    q = stretched_boom(model, 1.5)
    kin.update(q)
    assert np.linalg.svd(kin.jacobian_tcp(), compute_uv=False)[-1] < 0.06
    sp = TcpState.at_rest(kin.tcp_position() + np.array([0.0, 0.3, 0.0]), kin.tcp_rotation())
    ctrl = Controller(model)
    out = ctrl.step(q, np.zeros(12), sp, free, DT)
    assert out.status is ControlStatus.DECELERATE_NEAR_SINGULARITY
    assert 0.0 < out.task_scale < 1.0 and out.info['damping'] > 0.0
    assert_command_in_limits(model, out)
    # exactly singular (found by minimising sigma_min(J_tcp)): beta2 = beta4 = beta5 = 0 and the slew,
    # wrist-yaw and tool-roll axes concurrent
    q_sing = np.array([0.028, 0.53, 0.532, 0.455, 0.571, 0.58, 0.548, 0.0, 1.384, 0.0, 0.0, 3.011])
    kin.update(q_sing)
    assert np.linalg.svd(kin.jacobian_tcp(), compute_uv=False)[-1] < 1e-3
    out = Controller(model).step(q_sing, np.zeros(12), TcpState.at_rest(
        kin.tcp_position() + 0.1, kin.tcp_rotation()), free, DT)
    assert out.status is ControlStatus.DECELERATE_NEAR_SINGULARITY
    assert_command_in_limits(model, out)


def test_controller_moves_away_from_the_singularity_when_asked(model, kin, free):
    """Setpoint: tool pitched back to beta3 = 0.8 (a regular pose): no lock at the singularity.
    (The first step's status can be JOINT_LIMIT, more severe: the PD's answer to a 0.7 rad step
    saturates an axis' acceleration; what matters here is that the singularity term slows it.)"""
    q = stretched_boom(model, 1.5)
    kin.update(stretched_boom(model, 0.8))
    sp = TcpState.at_rest(kin.tcp_position(), kin.tcp_rotation())
    ctrl = Controller(model)
    outs, _, _ = _closed_loop(ctrl, q, np.zeros(12), lambda t: sp, lambda q: free, 3000)
    assert outs[0].info['scale_singularity'] < 1.0
    assert outs[0].status in (ControlStatus.DECELERATE_NEAR_SINGULARITY, ControlStatus.JOINT_LIMIT)
    assert outs[-1].status is ControlStatus.OK
    assert outs[-1].info['pos_error'] < 0.01 and outs[-1].info['rot_error'] < 0.01


# ---------------------------------------------------------------- safety states

def _bad_inputs(model, free):
    q, qd = np.array(model.q_home), np.zeros(12)
    kin = Kinematics(model)
    kin.update(q)
    sp = TcpState.at_rest(kin.tcp_position(), kin.tcp_rotation())
    nan_q = q.copy()
    nan_q[4] = np.nan
    bad_sensors = SensorDistances(free.distance.copy(), free.vector.copy(), free.obstacle_id, free.flags)
    bad_sensors.distance[2] = np.inf
    reflect = TcpState.at_rest(sp.p, sp.R @ np.diag([1.0, 1.0, -1.0]))
    nan_sp = TcpState(0.0, sp.p, sp.R, np.array([0.0, np.nan, 0.0]), sp.a, sp.omega, sp.omega_dot)
    short = SensorDistances(free.distance[:5], free.vector[:5], free.obstacle_id[:5], free.flags[:5])
    return {
        'nan joint position': (nan_q, qd, sp, free, DT),
        'short velocity': (q, qd[:11], sp, free, DT),
        'string velocity': (q, 'fast', sp, free, DT),
        'nan setpoint velocity': (q, qd, nan_sp, free, DT),
        'reflection as rotation': (q, qd, reflect, free, DT),
        'setpoint of wrong type': (q, qd, (1, 2, 3), free, DT),
        'infinite sensor distance': (q, qd, sp, bad_sensors, DT),
        'wrong sensor count': (q, qd, sp, short, DT),
        'nan dt': (q, qd, sp, free, float('nan')),
        'negative dt': (q, qd, sp, free, -0.002),
        'denormal dt': (q, qd, sp, free, 1e-310),        # 1/dt overflows: refused, not NaN
    }


@pytest.mark.parametrize('case', list(_bad_inputs(load_model(), no_obstacles(16))))
def test_invalid_input_gives_invalid_status_and_a_finite_in_limit_hold(model, free, case):
    q, qd, sp, sensors, dt = _bad_inputs(model, free)[case]
    ctrl = Controller(model)
    moving = 0.5 * model.qd_max
    first = ctrl.step(model.q_home, moving, None, free, DT)    # establishes a moving reference
    out = ctrl.step(q, qd, sp, sensors, dt)
    assert out.status is ControlStatus.INVALID_INPUT
    assert_command_in_limits(model, out)
    assert np.all(np.abs(out.qd_cmd) <= np.abs(first.qd_cmd) + 1e-12)      # braking, not accelerating


def test_invalid_input_before_any_valid_state_still_returns_a_finite_command(model):
    out = Controller(model).step(np.full(12, np.nan), np.zeros(12), None, None, DT)
    assert out.status is ControlStatus.INVALID_INPUT and out.placeholder
    assert_command_in_limits(model, out)


def test_missing_joint_state_or_sensors_is_stale_and_brakes_to_rest_within_limits(model, free):
    ctrl = Controller(model)
    ctrl.step(model.q_home, 0.8 * model.qd_max, None, free, DT)
    prev = None
    for _i in range(1, 800):
        out = ctrl.step(None, None, None, free, DT)
        assert out.status is ControlStatus.STALE_INPUT
        assert_command_in_limits(model, out)
        if prev is not None:
            assert np.all(np.abs(out.qd_cmd) <= np.abs(prev.qd_cmd) + 1e-15)
        prev = out
    np.testing.assert_allclose(out.qd_cmd, 0.0, atol=1e-12)
    # the slowest axis needs qd / qdd_max = 0.8 * 0.15 / 0.2 = 0.6 s < 1.6 s
    out = ctrl.step(model.q_home, np.zeros(12), None, None, DT)
    assert out.status is ControlStatus.STALE_INPUT
    lenient = Controller(model, ControllerParams.from_dict({'require_sensors': False}))
    assert lenient.step(model.q_home, np.zeros(12), None, None, DT).status is ControlStatus.HOLD


def test_without_a_setpoint_the_controller_holds_the_tcp_pose_it_had(model, kin, free):
    ctrl = Controller(model)
    q = np.array(model.q_home)
    kin.update(q)
    p0 = kin.tcp_position()
    rng = np.random.default_rng(3)
    qd = rng.uniform(-0.1, 0.1, 12) * model.qd_max
    deviation = []
    for _i in range(2000):
        out = ctrl.step(q, qd, None, free, DT)
        assert out.status is ControlStatus.HOLD
        q, qd = out.q_cmd, out.qd_cmd
        kin.update(q)
        deviation.append(np.linalg.norm(kin.tcp_position() - p0))
    # the TCP was moving when the hold began: it is stopped and brought back to the latched pose
    assert max(deviation) > 1e-3
    assert deviation[-1] < 0.02 * max(deviation)
    assert np.linalg.norm(kin.jacobian_tcp() @ qd) < 1e-3


# ---------------------------------------------------------------- manual mode

def test_manual_twist_is_reached_and_limited_and_zero_twist_stops(model, kin, free):
    ctrl = Controller(model)
    q, qd = np.array(model.q_home), np.zeros(12)
    twist = np.array([0.1, -0.05, 0.02, 0.0, 0.0, 0.05])
    for _i in range(1500):
        out = ctrl.step_velocity(q, qd, twist, free, DT)
        assert out.status is ControlStatus.OK
        q, qd = out.q_cmd, out.qd_cmd
    kin.update(q)
    np.testing.assert_allclose(kin.jacobian_tcp() @ qd, twist, atol=2e-3)
    for _i in range(1500):
        out = ctrl.step_velocity(q, qd, np.array([5.0, 0, 0, 0, 0, 0]), free, DT)
        q, qd = out.q_cmd, out.qd_cmd
    kin.update(q)
    assert np.linalg.norm((kin.jacobian_tcp() @ qd)[:3]) == pytest.approx(model.tcp_limits['vel'], rel=0.02)
    for _i in range(1500):
        out = ctrl.step_velocity(q, qd, np.zeros(6), free, DT)
        q, qd = out.q_cmd, out.qd_cmd
    kin.update(q)
    assert np.linalg.norm(kin.jacobian_tcp() @ qd) < 1e-3
    bad = ctrl.step_velocity(q, qd, np.array([np.nan, 0, 0, 0, 0, 0]), free, DT)
    assert bad.status is ControlStatus.INVALID_INPUT


def test_a_stiff_pd_without_the_feedforward_is_warned_about():
    """Without inverse dynamics the paper loop diverged above kp 4 (docs/dynamics.md): the node warns."""
    from boom_core.control.params import KP_MAX_WITHOUT_FEEDFORWARD, feedforward_gain_warning
    stiff = ControllerParams.defaults()
    soft = ControllerParams.from_dict({'kp': [KP_MAX_WITHOUT_FEEDFORWARD] * 6, 'kd': [4.0] * 6})
    assert float(np.max(stiff.kp)) > KP_MAX_WITHOUT_FEEDFORWARD
    assert 'inverse_dynamics is off' in feedforward_gain_warning(stiff, inverse_dynamics=False)
    assert feedforward_gain_warning(stiff, inverse_dynamics=True) is None
    assert feedforward_gain_warning(soft, inverse_dynamics=False) is None


def test_the_pd_gains_blend_from_the_rest_gains_to_the_full_ones_with_the_setpoint_speed():
    """blended_gains: f kp, sqrt(f) kd at rest (damping ratio kept), linear in the speed up to
    rest_gain_speed, the full gains from there; off with rest_speed 0 or f 1."""
    from boom_core.control.task import blended_gains
    kp, kd = np.full(6, 16.0), np.full(6, 8.0)
    at_rest = blended_gains(kp, kd, 0.25, 0.05, 0.0)
    np.testing.assert_allclose(at_rest, (np.full(6, 4.0), np.full(6, 4.0)))
    assert at_rest[1][0] / (2 * np.sqrt(at_rest[0][0])) == pytest.approx(kd[0] / (2 * np.sqrt(kp[0])))
    half = blended_gains(kp, kd, 0.25, 0.05, 0.025)
    np.testing.assert_allclose(half, (np.full(6, 10.0), np.full(6, 6.0)))
    for speed in (0.05, 0.5):
        assert blended_gains(kp, kd, 0.25, 0.05, speed) == (kp, kd)
    assert blended_gains(kp, kd, 0.25, 0.0, 0.0) == (kp, kd) and blended_gains(kp, kd, 1.0, 0.05, 0.0) == (kp, kd)
