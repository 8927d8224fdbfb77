"""Electro-hydraulic drive model (boom_core.plant.kinematic) against analytic oracles.

Oracles: the closed-form solution of the spool lag + integrator, the
zero-order-hold discretisation of the same linear plant by scipy's matrix
exponential, the second-order error ODE ``tau e'' + e' + kp e = 0``, and the
bound on the tracking error derived in ``test_feedforward_tracking_error_*``.
"""
import copy
import math

import numpy as np
import pytest
import yaml
from boom_core.plant.kinematic import (
    CommandStatus,
    DriveCommand,
    DriveConfigError,
    DriveParams,
    advance,
    DEADBAND_SMOOTHING,
    check_command,
    compensate_deadband,
    drive_params_from_dict,
    flow,
    initial_state,
    load_drive_params,
    step,
)
from boom_core.robot.model import JOINT_NAMES, default_config_dir
from scipy.linalg import expm

N = len(JOINT_NAMES)
DT = 1e-3


@pytest.fixture(scope='module')
def drives_cfg():
    with open(default_config_dir() / 'drives.yaml', encoding='utf-8') as fh:
        return yaml.safe_load(fh)


def make_params(model, tau=0.05, kp=4.0, deadband=0.0, v_sat=None, leak=0.0, accel_ff=True, comp=0.0):
    """Test-local parameters (independent of config/drives.yaml)."""
    full = np.ones(N)
    v_sat = 1.2 * np.asarray(model.qd_max) if v_sat is None else v_sat * full
    return DriveParams(tau=tau * full, deadband=deadband * full, v_sat=v_sat, kp=kp * full,
                       leak=leak * full, q_min=model.q_min, q_max=model.q_max, dt=DT,
                       accel_feedforward=accel_ff, deadband_compensation=comp)


def cmd(q, qd=None, qdd=None):
    z = np.zeros(N)
    return DriveCommand(q=np.asarray(q, float), qd=z if qd is None else np.asarray(qd, float),
                        qdd=z if qdd is None else np.asarray(qdd, float))


def mid(model):
    return 0.5 * (np.asarray(model.q_min) + np.asarray(model.q_max))


def test_open_loop_spool_step_matches_closed_form_of_lag_plus_integrator(model):
    # kp ~ 0: the spool command is the feedforward alone, u0 = qd_ff / v_sat.
    tau, u0 = 0.05, 0.4
    p = make_params(model, tau=tau, kp=1e-12)
    s0 = initial_state(p, mid(model))
    c = cmd(mid(model), qd=u0 * p.v_sat)
    for t in (0.003, 0.02, 0.05, 0.17):
        s = advance(s0, c, p, t)
        # x(t) = u0 (1 - e^{-t/tau}),  q(t) = q0 + v_sat u0 (t - tau (1 - e^{-t/tau}))
        decay = 1.0 - math.exp(-t / tau)
        np.testing.assert_allclose(s.spool, u0 * decay, rtol=1e-9)
        np.testing.assert_allclose(s.q - s0.q, p.v_sat * u0 * (t - tau * decay), rtol=1e-7)
        np.testing.assert_allclose(s.qd, p.v_sat * u0 * decay, rtol=1e-9)


def test_open_loop_with_deadband_matches_piecewise_closed_form(model):
    tau, u0, d = 0.05, 0.5, 0.1
    p = make_params(model, tau=tau, kp=1e-12, deadband=d)
    s0 = initial_state(p, mid(model))
    t_db = -tau * math.log(1.0 - d / u0)        # the spool leaves the deadband
    s = advance(s0, cmd(mid(model), qd=u0 * p.v_sat), p, 0.9 * t_db)
    assert np.all(s.q == s0.q) and np.all(s.qd == 0.0)
    t = 0.2
    s = advance(s0, cmd(mid(model), qd=u0 * p.v_sat), p, t)
    # q - q0 = v_sat/(1-d) [ (u0 - d)(t - t_db) - u0 tau (e^{-t_db/tau} - e^{-t/tau}) ]
    expected = p.v_sat / (1 - d) * ((u0 - d) * (t - t_db)
                                    - u0 * tau * (math.exp(-t_db / tau) - math.exp(-t / tau)))
    np.testing.assert_allclose(s.q - s0.q, expected, rtol=1e-4)


def test_closed_loop_small_step_matches_zoh_discretisation_and_second_order_ode(model):
    tau, kp = 0.05, 4.0
    p = make_params(model, tau=tau, kp=kp)
    v_sat = float(p.v_sat[0])
    e0 = 0.2 * v_sat / kp                         # |u| <= 0.2: linear region
    q0 = mid(model)
    target = q0 + e0
    # oracle 1: exact ZOH discretisation of q' = v_sat x, tau x' = u - x (scipy expm)
    a_c = np.array([[0.0, v_sat], [0.0, -1.0 / tau]])
    b_c = np.array([[0.0], [1.0 / tau]])
    aug = np.zeros((3, 3))
    aug[:2, :2], aug[:2, 2:] = a_c, b_c
    phi = expm(aug * DT)
    ad, bd = phi[:2, :2], phi[:2, 2]
    z = np.array([0.0, 0.0])                      # [q - q0, x] of actuator 0
    s = initial_state(p, q0)
    c = cmd(target)
    n = 400
    for _ in range(n):
        u = kp * (e0 - z[0]) / v_sat
        z = ad @ z + bd * u
        s = step(s, c, p)
    assert s.q[0] - q0[0] == pytest.approx(z[0], rel=1e-9)
    # oracle 2: the continuous loop tau e'' + e' + kp e = 0, e(0)=e0, e'(0)=0;
    # sampling at 1 kHz perturbs it by O(kp dt) = 0.4 %
    m = np.array([[0.0, 1.0], [-kp / tau, -1.0 / tau]])
    e_cont = (expm(m * n * DT) @ np.array([e0, 0.0]))[0]
    np.testing.assert_allclose(target - s.q, e_cont, atol=0.01 * e0)


@pytest.mark.parametrize('direction', [1.0, -1.0])
def test_command_beyond_flow_limit_moves_at_exactly_the_saturated_speed(model, direction):
    p = load_drive_params(model=model)
    start = np.asarray(model.q_min if direction > 0 else model.q_max)
    goal = np.asarray(model.q_max if direction > 0 else model.q_min)
    chunk, window = 0.01, 0.3
    states = [initial_state(p, start)]
    for _ in range(round((40.0 * float(p.tau.max()) + window) / chunk)):
        states.append(advance(states[-1], cmd(goal), p, chunk))
    for i, name in enumerate(JOINT_NAMES):
        k0 = math.ceil(40.0 * p.tau[i] / chunk)            # spool settled: e^{-40}
        k1 = k0 + round(window / chunk)
        s, s2 = states[k0], states[k1]
        assert abs(goal[i] - s2.q[i]) > p.v_sat[i] / p.kp[i], f'{name} left saturation'
        assert s2.qd[i] == pytest.approx(direction * p.v_sat[i], rel=1e-12), name
        assert s2.q[i] - s.q[i] == pytest.approx(direction * p.v_sat[i] * window, rel=1e-9), name


def test_end_stop_holds_position_and_zeroes_velocity_and_releases(model):
    p = make_params(model, leak=0.0)
    q0 = np.asarray(model.q_max) - 0.01
    push = cmd(model.q_max, qd=p.v_sat)          # full feedforward into the stop
    s = initial_state(p, q0)
    for _ in range(20):
        s = advance(s, push, p, 0.05)
        assert np.all(s.q <= model.q_max)
    np.testing.assert_array_equal(s.q, model.q_max)
    np.testing.assert_array_equal(s.qd, 0.0)
    assert np.all(s.spool > 0.9), 'the valve is open, the stop carries the load'
    back = advance(s, cmd(np.asarray(model.q_max) - 0.05), p, 0.5)
    assert np.all(back.q < model.q_max) and np.all(back.qd < 0.0)


def test_leakage_drifts_at_its_rate_until_the_end_stop(model):
    leak = -0.002
    p = make_params(model, leak=leak)
    q0 = np.asarray(model.q_min) + 0.003
    s = advance(initial_state(p, q0), None, p, 1.0)
    np.testing.assert_allclose(s.q - q0, leak * 1.0, rtol=1e-9)
    s = advance(s, None, p, 2.0)
    np.testing.assert_array_equal(s.q, model.q_min)
    np.testing.assert_array_equal(s.qd, 0.0)


def trapezoid(a, n_acc, n_cruise, dt=DT):
    """Samples (r, r', r'') of a trapezoidal velocity profile (peak a n_acc dt);
    the acceleration switches on the sample grid."""
    acc = np.r_[np.full(n_acc, a), np.zeros(n_cruise), np.full(n_acc, -a), np.zeros(200)]
    rd = np.r_[0.0, np.cumsum(acc) * dt][:-1]
    r = np.r_[0.0, np.cumsum(rd[:-1] * dt + 0.5 * acc[:-1] * dt * dt)]
    return r, rd, acc


@pytest.mark.parametrize('accel_ff', [True, False])
def test_feedforward_tracking_error_on_a_ramp_stays_below_the_derived_bound(model, accel_ff):
    """Bound: with u held over each step (ZOH) the loop sees a velocity
    disturbance ``d = r'(t_k) - r'(t)``, ``|d| <= a dt``; the error obeys
    ``tau e'' + e' + kp e = -d`` whose impulse response is >= 0 for
    ``kp tau <= 1/4`` (zeta >= 1), so ``|e| <= ||h||_1 a dt = a dt / kp``.
    Without the ``tau qdd`` term the steady error in the ramp-up is
    ``tau a / kp`` (the static gain of the same ODE driven by ``tau a``)."""
    tau, kp = 0.05, 4.0                           # kp tau = 0.2 -> zeta = 1.12
    p = make_params(model, tau=tau, kp=kp, accel_ff=accel_ff)
    a, v = np.asarray(model.qdd_max), np.asarray(model.qd_max)
    n_acc = round(float(np.min(v / a)) / DT)
    profile = [trapezoid(ai, n_acc, 1000) for ai in a]   # peak speed <= qd_max
    r = np.array([pr[0] for pr in profile]).T
    rd = np.array([pr[1] for pr in profile]).T
    rdd = np.array([pr[2] for pr in profile]).T
    q0 = np.asarray(model.q_min) + 0.05 * (np.asarray(model.q_max) - model.q_min)
    s = initial_state(p, q0)
    err = np.zeros(N)
    for k in range(len(r)):
        err = np.maximum(err, np.abs(q0 + r[k] - s.q))
        s = step(s, cmd(q0 + r[k], rd[k], rdd[k]), p)
    assert np.all(np.abs(s.spool) < 1.0)
    bound = a * DT / kp
    if accel_ff:
        assert np.all(err <= bound), (err, bound)
    else:
        assert np.all(err >= 0.5 * tau * a / kp) and np.all(err > 20 * bound)


def test_after_timeout_velocity_decays_and_position_stays(model):
    tau = 0.05
    p = make_params(model, tau=tau)
    q0 = mid(model)
    s = initial_state(p, q0)
    s = advance(s, cmd(np.asarray(model.q_max), ), p, 1.0)    # moving at saturated speed
    qd0 = s.qd.copy()
    assert np.all(qd0 > 0.0)
    for t in (0.02, 0.1, 0.3):
        h = advance(s, None, p, t)
        # no deadband: coast = qd0 tau (1 - e^{-t/tau}), qd = qd0 e^{-t/tau}
        np.testing.assert_allclose(h.qd, qd0 * math.exp(-t / tau), rtol=1e-9)
        np.testing.assert_allclose(h.q - s.q, qd0 * tau * (1 - math.exp(-t / tau)), rtol=1e-7)
    # with a deadband the valve closes completely in finite time: the position stays put
    pd = make_params(model, tau=tau, deadband=0.01)
    hold1 = advance(s, None, pd, 0.5)
    hold2 = advance(hold1, None, pd, 2.0)
    np.testing.assert_array_equal(hold1.qd, 0.0)
    np.testing.assert_array_equal(hold2.q, hold1.q)
    assert np.all(hold1.q - s.q <= qd0 * tau)


@pytest.mark.parametrize('bad', [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize('field', ['q', 'qd', 'qdd'])
def test_non_finite_command_is_never_integrated_and_closes_the_valves(model, bad, field):
    p = make_params(model)
    s = advance(initial_state(p, mid(model)), cmd(np.asarray(model.q_max)), p, 0.3)
    good = cmd(np.asarray(model.q_max))
    arrays = {'q': good.q.copy(), 'qd': good.qd.copy(), 'qdd': good.qdd.copy()}
    arrays[field][4] = bad
    c = DriveCommand(**arrays)
    assert check_command(c, p.q_min, p.q_max) is CommandStatus.NON_FINITE
    for nxt, ref in ((step(s, c, p), step(s, None, p)), (advance(s, c, p, 0.1), advance(s, None, p, 0.1))):
        assert np.all(np.isfinite(nxt.q)) and np.all(np.isfinite(nxt.qd)) and np.all(np.isfinite(nxt.spool))
        np.testing.assert_array_equal(nxt.q, ref.q)
        np.testing.assert_array_equal(nxt.spool, ref.spool)


def test_wrong_shape_command_is_refused(model):
    p = make_params(model)
    c = DriveCommand(q=np.zeros(11), qd=np.zeros(11), qdd=np.zeros(11))
    assert check_command(c, p.q_min, p.q_max) is CommandStatus.WRONG_SHAPE
    s = initial_state(p, mid(model))
    np.testing.assert_array_equal(step(s, c, p).q, s.q)


def test_out_of_limit_position_command_is_clamped_to_the_stop(model):
    p = make_params(model)
    beyond = np.asarray(model.q_max) + 1.0
    c = cmd(beyond, qd=np.ones(N))
    assert check_command(c, p.q_min, p.q_max) is CommandStatus.CLAMPED
    s = advance(initial_state(p, mid(model)), c, p, 60.0)
    np.testing.assert_allclose(s.q, model.q_max, atol=1e-9)
    assert np.all(s.q <= model.q_max)


def test_closed_loop_with_deadband_stalls_inside_the_stall_band(model):
    d, kp = 0.02, 4.0
    p = make_params(model, kp=kp, deadband=d)
    target = mid(model) + 0.1 * (np.asarray(model.q_max) - model.q_min)
    s = advance(initial_state(p, mid(model)), cmd(target), p, 10.0)
    err = np.abs(target - s.q)
    # flow stops when |u| = kp |e| / v_sat <= d
    assert np.all(err <= d * p.v_sat / kp + 1e-12)
    assert np.all(err > 0.0)
    assert np.all(np.abs(s.qd) < 1e-9 * p.v_sat), 'creeping to the edge of the stall band'


def test_advance_equals_repeated_steps_and_keeps_the_integration_grid(model):
    p = make_params(model, deadband=0.01)
    rng = np.random.default_rng(3)
    q0 = np.asarray(model.q_min) + rng.uniform(0.2, 0.8, N) * (np.asarray(model.q_max) - model.q_min)
    c = cmd(q0 + 0.05 * rng.standard_normal(N), 0.05 * rng.standard_normal(N))
    s_step = initial_state(p, q0)
    for _ in range(37):
        s_step = step(s_step, c, p)
    s_adv = advance(initial_state(p, q0), c, p, 0.0375)           # 37.5 steps -> 37
    assert s_adv.t == pytest.approx(0.037, abs=1e-12)
    np.testing.assert_allclose(s_adv.q, s_step.q, rtol=0, atol=1e-14)
    np.testing.assert_allclose(s_adv.spool, s_step.spool, rtol=0, atol=1e-14)
    assert advance(s_adv, c, p, 0.0004) is s_adv


def test_flow_is_odd_continuous_and_saturates_at_one():
    d = np.full(5, 0.1)
    x = np.array([-1.0, -0.1, 0.0, 0.1, 1.0])
    np.testing.assert_allclose(flow(x, d), [-1.0, 0.0, 0.0, 0.0, 1.0])
    np.testing.assert_allclose(flow(-x, d), -flow(x, d))


def test_config_file_loads_and_every_v_sat_exceeds_the_velocity_limit(model):
    p = load_drive_params(model=model)
    assert p.dt == pytest.approx(1e-3)
    assert np.all(p.v_sat > model.qd_max)
    assert np.all(p.kp * p.tau <= 0.25 + 1e-12), 'loops at least critically damped'


@pytest.mark.parametrize('mutate, needle', [
    (lambda c: c['actuators']['s3'].pop('tau'), 'actuators.s3.tau: missing'),
    (lambda c: c['actuators']['beta2'].update(tau=0.0), 'actuators.beta2.tau: must be > 0, got 0.0'),
    (lambda c: c['actuators']['s1'].update(kp=float('nan')), 'actuators.s1.kp: must be finite, got nan'),
    (lambda c: c['actuators']['s6'].update(kp='fast'), "actuators.s6.kp: expected a number, got 'fast'"),
    (lambda c: c['actuators']['beta6'].update(deadband=1.0), 'beta6.deadband: must be in [0, 1), got 1.0'),
    (lambda c: c['actuators']['s2'].update(v_sat=0.1), 's2.v_sat: 0.1 is below the velocity limit 0.15'),
    (lambda c: c['actuators'].pop('beta4'), 'actuators.beta4: missing'),
    (lambda c: c['actuators'].update(s7={}), "unknown actuator(s) ['s7']"),
    (lambda c: c['actuators']['s1'].update(gain=1.0), "s1: unknown field(s) ['gain']"),
    (lambda c: c.update(integration_step=0.5), 'integration_step: 0.5 s exceeds the smallest tau'),
    (lambda c: c.update(integration_step=-1e-3), 'integration_step: must be finite and > 0, got -0.001'),
])
def test_invalid_drive_config_is_refused_naming_field_and_value(model, drives_cfg, mutate, needle):
    cfg = copy.deepcopy(drives_cfg)
    mutate(cfg)
    with pytest.raises(DriveConfigError) as info:
        drive_params_from_dict(cfg, model)
    assert needle in str(info.value)


def test_initial_state_outside_limits_is_refused(model):
    p = make_params(model)
    q = np.asarray(model.q_home).copy()
    q[6] = 99.0
    with pytest.raises(DriveConfigError, match='beta1: 99.0'):
        initial_state(p, q)


def test_full_deadband_compensation_inverts_the_deadband_outside_its_linear_zone(model):
    d = 0.05
    p = make_params(model, deadband=d, comp=1.0)
    u = np.linspace(-1.0, 1.0, 4001)
    u = u[np.abs(u) >= DEADBAND_SMOOTHING * d]
    out = np.array([flow(compensate_deadband(np.full(N, ui), p), p.deadband)[0] for ui in u])
    np.testing.assert_allclose(out, u, atol=1e-12)


def test_deadband_compensation_shrinks_the_stall_band_and_the_ramp_lag(model):
    """Without compensation the steady error sits at the stall band d v_sat / kp; with a
    compensated fraction c the residual band is (1 - c) d + (a share of) the linear zone."""
    d, kp, rate = 0.02, 4.0, 0.2
    target = mid(model) + 0.1 * (np.asarray(model.q_max) - model.q_min)
    errors = {}
    for comp in (0.0, 0.9, 1.0):
        p = make_params(model, kp=kp, deadband=d, comp=comp)
        s = advance(initial_state(p, mid(model)), cmd(target), p, 10.0)
        errors[comp] = np.abs(target - s.q)
        assert np.all(np.abs(s.qd) < 1e-6 * p.v_sat)
    band = d * make_params(model).v_sat / kp
    assert np.all(errors[0.9] <= (0.1 + DEADBAND_SMOOTHING) * band + 1e-12)
    assert np.all(errors[1.0] <= DEADBAND_SMOOTHING * band + 1e-12)
    assert np.all(errors[0.0] > 0.5 * band)
    # a ramp at half the flow limit: the velocity feed-forward loses d of spool without compensation
    lag = {}
    for comp in (0.0, 1.0):
        p = make_params(model, kp=kp, deadband=d, comp=comp)
        v = rate * p.v_sat
        s = initial_state(p, mid(model))
        for k in range(3000):
            t = (k + 1) * DT
            s = step(s, cmd(mid(model) + v * t, v), p)
        lag[comp] = np.abs(mid(model) + v * 3.0 - s.q)
    assert np.all(lag[1.0] < 0.3 * lag[0.0])


def test_deadband_compensation_outside_zero_one_is_refused(model):
    with pytest.raises(DriveConfigError, match='deadband_compensation'):
        make_params(model, deadband=0.01, comp=1.5)
