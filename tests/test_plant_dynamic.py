"""The 'dynamic' plant (boom_core.plant.dynamic / hydraulics, boom_core.robot.dynamics) against
independent references: virtual work, energy balance, the analytic hydraulic natural frequency, the
orifice equation, pressure bounds, load holding and the inverse-dynamics feedforward."""
import dataclasses
import math

import numpy as np
import pytest

from boom_core.control.inverse_dynamics import InverseDynamics
from boom_core.plant.base import DriveCommand, StuckActuator
from boom_core.plant.dynamic import DynamicPlant
from boom_core.plant.hydraulics import (
    HydraulicConfigError,
    chamber_flows,
    chamber_volumes,
    hydraulic_params_from_dict,
    hydraulic_stiffness,
    load_hydraulic_params,
    orifice,
)
from boom_core.robot.model import JOINT_NAMES, Payload, default_config_dir, read_config_yaml

G = 9.81


@pytest.fixture(scope='module')
def params(model):
    return load_hydraulic_params(model=model)


def _ideal(params, **extra):
    """No friction, no leakage, no cushion damping: a conservative boom on trapped oil."""
    z = np.zeros(12)
    return dataclasses.replace(params, friction=False, leakage=z, cushion_damping=z, **extra)


def _payload(mass, model):
    return Payload(mass, model.tcp_offset)


def _potential(model, kin, q, payload) -> float:
    """Potential energy [J] of the link centres of mass (capsule midpoints) and the payload, from FK."""
    kin.update(q)
    energy = 0.0
    for j in model.chain:
        energy += j.mass * G * kin.point_position(j.link, 0.5 * (j.capsule_from + j.capsule_to))[2]
    return energy + payload.mass * G * kin.point_position(model.tcp_link, payload.com)[2]


def _virtual_work_gravity(model, kin, q, payload, h=1e-6) -> np.ndarray:
    """Actuator gravity load F_g = dV/dq by central differences of the potential energy."""
    out = np.zeros(12)
    for i in range(12):
        dq = np.zeros(12)
        dq[i] = h
        out[i] = (_potential(model, kin, q + dq, payload) - _potential(model, kin, q - dq, payload)) / (2 * h)
    return out


@pytest.mark.parametrize('mass', [0.0, 500.0])
def test_static_hold_forces_equal_the_virtual_work_gravity_load(model, kin, params, mass):
    payload = _payload(mass, model)
    rng = np.random.default_rng(int(mass))
    for q0 in (model.q_home, model.q_min + rng.uniform(0.3, 0.7, 12) * (model.q_max - model.q_min)):
        plant = DynamicPlant(model, _ideal(params), q0, payload=payload)
        plant.advance(None, 0.5)                          # valves closed: the trapped oil holds the boom
        m = plant.measure()
        expected = _virtual_work_gravity(model, kin, m.q, payload)
        tol = 0.005 * np.abs(expected) + 1e-6 * np.abs(expected).max()
        assert np.all(np.abs(m.effort - expected) <= tol), (m.effort - expected) / (np.abs(expected) + 1e-9)
        assert np.abs(m.q - q0).max() < 1e-6 and np.abs(m.qd).max() < 1e-5     # at rest, no drift


def _oil_energy(params, q, pressures) -> float:
    """Compression energy [J] of the trapped oil relative to atmospheric pressure, closed form for a
    constant bulk modulus: stroke chambers beta (V_atm - V) - V (p - p0) with V_atm = V exp((p - p0)/beta),
    constant-volume (motor) chambers V (p - p0)^2 / (2 beta)."""
    beta, p0 = params.bulk_modulus, params.atmospheric_pressure
    v = chamber_volumes(params, q)
    g = np.concatenate((pressures[:, 0], pressures[:, 1])) - p0
    stroke = params.dvdq != 0.0
    e_stroke = beta * (v * np.exp(g / beta) - v) - v * g
    e_const = v * g * g / (2.0 * beta)
    return float(np.sum(np.where(stroke, e_stroke, e_const)))


def _total_energy(model, kin, plant, params, payload) -> float:
    m = plant.measure()
    kinetic = plant.dynamics.kinetic_energy(m.q, m.qd)
    return kinetic + _potential(model, kin, m.q, payload) + _oil_energy(params, m.q, m.pressures)


def _kick(plant, model, payload_mass=500.0):
    """Start at rest holding no payload, then carry ``payload_mass``: the boom oscillates on its oil."""
    plant.set_payload(_payload(payload_mass, model))


def test_energy_is_conserved_with_valves_closed_and_decreases_with_friction(model, kin, params):
    payload = _payload(500.0, model)
    ideal = _ideal(params)
    plant = DynamicPlant(model, ideal, model.q_home, payload=_payload(0.0, model))
    _kick(plant, model)
    e0 = _total_energy(model, kin, plant, ideal, payload)
    energies = []
    for _ in range(500):                               # 10 s in 20 ms samples
        plant.advance(None, 0.02)
        energies.append(_total_energy(model, kin, plant, ideal, payload))
    energies = np.array(energies)
    moved = np.abs(plant.measure().q - model.q_home).max()
    assert moved > 1e-4                                # it really oscillated
    drift = np.abs(energies - e0).max()
    assert drift <= 1e-3 * abs(e0), drift / abs(e0)
    # with friction the energy decreases monotonically (viscous + Coulomb only remove energy)
    rubbing = dataclasses.replace(ideal, friction=True)
    plant = DynamicPlant(model, rubbing, model.q_home, payload=_payload(0.0, model))
    _kick(plant, model)
    prev = _total_energy(model, kin, plant, rubbing, payload)
    first = prev
    for _ in range(250):
        plant.advance(None, 0.02)
        e = _total_energy(model, kin, plant, rubbing, payload)
        assert e <= prev + 1e-6 * abs(first), (e - prev)
        prev = e
    assert prev < first


def test_one_cylinder_with_a_mass_oscillates_at_the_hydraulic_natural_frequency(model, params):
    """s6 (the telescope cylinder) with every other actuator jammed moves the rigid mass of the tool."""
    ideal = _ideal(params)
    q0 = np.array(model.q_home)
    q0[8] = 0.8                                         # wrist pitched: gravity acts along the telescope
    plant = DynamicPlant(model, ideal, q0, payload=_payload(0.0, model))
    for name in JOINT_NAMES:
        if name != 's6':
            plant.inject(StuckActuator(name))
    _kick(plant, model)
    ts, ys = [], []
    for _ in range(1500):
        plant.advance(None, 0.001)
        m = plant.measure()
        ts.append(m.t)
        ys.append(m.q[5])
    ts, ys = np.array(ts), np.array(ys)
    y = ys - 0.5 * (ys.max() + ys.min())
    cross = np.flatnonzero((y[:-1] < 0.0) & (y[1:] >= 0.0))
    t_cross = ts[cross] - y[cross] * (ts[cross + 1] - ts[cross]) / (y[cross + 1] - y[cross])
    assert len(t_cross) >= 5
    omega = 2 * math.pi * (len(t_cross) - 1) / (t_cross[-1] - t_cross[0])
    mass = sum(j.mass for j in model.chain if j.link in ('telescope', 'tool_pitch', 'brush')) + 500.0
    a_a, a_b = ideal.area_a[5], ideal.area_b[5]
    v = chamber_volumes(ideal, np.where(np.arange(12) == 5, 0.5 * (ys.max() + ys.min()), q0))
    analytic = math.sqrt((ideal.bulk_modulus * a_a ** 2 / v[5] + ideal.bulk_modulus * a_b ** 2 / v[17]) / mass)
    assert omega == pytest.approx(analytic, rel=0.02)


def test_valve_flow_matches_the_orifice_equation_outside_the_laminar_region(params):
    rng = np.random.default_rng(3)
    n = 12
    ps, pt, dl = params.supply_pressure, params.tank_pressure, params.laminar_dp
    x = np.ones(n)                                      # P->A, B->T fully open
    p_a = ps - rng.uniform(dl, ps - pt - dl, n)
    p_b = pt + rng.uniform(dl, ps - pt - dl, n)
    pressures = np.concatenate((p_a, p_b))
    z = np.zeros(n)
    quiet = dataclasses.replace(params, leakage=z)
    flow, slope, drawn, _ = chamber_flows(quiet, pressures, x, ps)
    rated = params.valve_flow
    np.testing.assert_allclose(flow[:n], rated * np.sqrt((ps - p_a) / params.valve_dp), rtol=1e-12)
    np.testing.assert_allclose(flow[n:], -rated * np.sqrt((p_b - pt) / params.valve_dp), rtol=1e-12)
    assert drawn == pytest.approx(float(flow[:n].sum()), rel=1e-12)
    assert np.all(slope < 0.0)
    # the laminar region joins value and slope continuously and stays finite at dp = 0
    f_in, df_in = orifice(np.array([dl * (1 - 1e-9), 0.0]), dl)
    f_out, df_out = orifice(np.array([dl * (1 + 1e-9)]), dl)
    assert f_in[0] == pytest.approx(f_out[0], rel=1e-6) and df_in[0] == pytest.approx(df_out[0], rel=1e-6)
    assert f_in[1] == 0.0 and math.isfinite(df_in[1])
    # closed spool (inside the deadband): no valve flow
    flow, _, drawn, _ = chamber_flows(quiet, pressures, 0.5 * params.deadband, ps)
    assert np.all(flow == 0.0) and drawn == 0.0


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_no_chamber_pressure_leaves_zero_to_relief_plus_override_in_random_runs(model, params, seed):
    rng = np.random.default_rng(seed)
    plant = DynamicPlant(model, params, model.q_home, payload=_payload(rng.uniform(0, 500), model))
    hold = np.abs(plant.measure().effort) + 1e3
    p_max = params.pressure_max
    highest, lowest = 0.0, math.inf
    for _ in range(12):
        target = np.where(rng.uniform(size=12) < 0.5, model.q_min - 0.1, model.q_max + 0.1)
        effort = rng.uniform(-3.0, 3.0, 12) * hold
        command = DriveCommand(target, np.sign(target - model.q_home) * model.qd_max, np.zeros(12), effort)
        for k in range(50):                          # 0.3 s driven, then the valves close on the moving boom
            plant.advance(command if k < 30 else None, 0.01)
            p = plant.measure().pressures
            highest, lowest = max(highest, p.max()), min(lowest, p.min())
            assert 0.0 <= p.min() and p.max() <= p_max, (p.min(), p.max())
    assert highest > params.port_relief                  # the relief valves really were exercised


def _pick_up(model, kin, params, mass, seconds=6.0):
    """Hold at home without payload, then carry ``mass``: TCP sag (n, 3) every 10 ms and the linear
    prediction of the static sag, -(K_h + dF_g/dq)^-1 (F_g,mass - F_g,0) through J_tcp (oil springs
    and gravity stiffness)."""
    plant = DynamicPlant(model, params, model.q_home, payload=_payload(0.0, model))
    kin.update(model.q_home)
    p0, jac = kin.tcp_position(), kin.jacobian_tcp()[:3]
    dyn = plant.dynamics
    f0 = dyn.gravity(model.q_home)
    plant.set_payload(_payload(mass, model))
    f1 = dyn.gravity(model.q_home)
    grad = np.array([(dyn.gravity(model.q_home + 1e-6 * e) - dyn.gravity(model.q_home - 1e-6 * e)) / 2e-6
                     for e in np.eye(12)]).T
    predicted = jac @ -np.linalg.solve(np.diag(hydraulic_stiffness(params, model.q_home)) + grad, f1 - f0)
    sag, highest = [], 0.0
    for _ in range(int(seconds / 0.01)):
        plant.advance(None, 0.01)
        m = plant.measure()
        kin.update(m.q)
        sag.append(kin.tcp_position() - p0)
        highest = max(highest, m.pressures.max())
    return np.array(sag), predicted, highest


def test_a_payload_picked_up_while_holding_sags_by_the_oil_compliance_and_holds(model, kin, params):
    # small load: no chamber reaches tank pressure, the oil springs are linear
    sag, predicted, _ = _pick_up(model, kin, params, 100.0)
    mean = sag[-300:].mean(axis=0)                    # the last 3 s: the oscillation about the new rest
    assert mean[2] < 0.0 and abs(mean[2]) == pytest.approx(abs(predicted[2]), rel=0.1)
    # 500 kg: the rod chambers briefly reach tank pressure and are refilled by the anti-cavitation
    # valves (softer than linear), but nothing gives way: bounded sag, pressures below the relief
    sag, predicted, highest = _pick_up(model, kin, params, 500.0)
    assert np.abs(sag[:, 2]).max() <= 3.0 * abs(predicted[2])
    assert abs(sag[-300:, 2].mean()) <= 2.0 * abs(predicted[2])
    assert highest <= params.pressure_max


def test_the_held_position_creeps_only_by_the_modelled_leakage(model, params):
    plant = DynamicPlant(model, params, model.q_home)
    m0 = plant.measure()
    plant.advance(None, 5.0)
    creep = np.abs(plant.measure().q - m0.q)
    dp = np.abs(m0.pressures[:, 0] - m0.pressures[:, 1])
    bound = params.leakage * dp / np.minimum(params.area_a, params.area_b) * 5.0
    assert np.all(creep <= 2.0 * bound + 1e-9), creep / (bound + 1e-12)
    leak_free = DynamicPlant(model, dataclasses.replace(params, leakage=np.zeros(12)), model.q_home)
    leak_free.advance(None, 5.0)
    assert np.abs(leak_free.measure().q - m0.q).max() < 1e-9


def test_a_bad_hydraulic_value_is_refused_naming_the_key(model):
    cfg = read_config_yaml(default_config_dir() / 'drives.yaml', 'drives')['hydraulic']
    bad = dict(cfg, bulk_modulus=3e9)
    with pytest.raises(HydraulicConfigError, match='bulk_modulus'):
        hydraulic_params_from_dict(bad, model)
    acts = {k: dict(v) for k, v in cfg['actuators'].items()}
    acts['s2']['rod'] = acts['s2']['bore']
    with pytest.raises(HydraulicConfigError, match='s2.rod'):
        hydraulic_params_from_dict(dict(cfg, actuators=acts), model)
    acts = {k: dict(v) for k, v in cfg['actuators'].items()}
    acts['beta3']['kind'] = 'piston'
    with pytest.raises(HydraulicConfigError, match='beta3.kind'):
        hydraulic_params_from_dict(dict(cfg, actuators=acts), model)


def _tracking(model, params, effort_of, seconds=6.0):
    """RMS position error of a smooth joint-space motion (all 12 actuators), effort from ``effort_of``."""
    plant = DynamicPlant(model, params, model.q_home, payload=_payload(500.0, model))
    q0 = np.array(model.q_home)
    amp = 0.08 * (model.q_max - model.q_min)
    w = 0.8
    err = []
    dt = 0.002
    for k in range(int(seconds / dt)):
        t = k * dt
        s, c = math.sin(w * t), math.cos(w * t)
        q = q0 + amp * (1 - c) / 2
        qd = amp * w * s / 2
        qdd = amp * w * w * c / 2
        plant.advance(DriveCommand(q, qd, qdd, effort_of(q, qd, qdd)), dt)
        err.append((plant.measure().q - (q0 + amp * (1 - math.cos(w * (t + dt))) / 2)) / amp)
    return float(np.sqrt(np.mean(np.square(err))))


def test_inverse_dynamics_feedforward_reduces_the_tracking_error_and_a_misestimate_degrades_gracefully(model, params):
    exact = InverseDynamics(model, _payload(500.0, model))
    wrong = InverseDynamics(model, _payload(400.0, model))          # 20 % payload misestimate
    with_ff = _tracking(model, params, exact.effort)
    without = _tracking(model, params, lambda q, qd, qdd: None)
    misest = _tracking(model, params, wrong.effort)
    assert with_ff < 0.7 * without, (with_ff, without)
    assert with_ff <= misest < without, (with_ff, misest, without)


def test_a_jammed_luffing_cylinder_holds_and_the_others_track(model, params):
    plant = DynamicPlant(model, params, model.q_home)
    plant.inject(StuckActuator('s2'))
    inverse = InverseDynamics(model, _payload(0.0, model))
    target = np.array(model.q_home) + 0.02 * (model.q_max - model.q_min)
    for _ in range(500):
        plant.advance(DriveCommand(target, np.zeros(12), np.zeros(12),
                                   inverse.effort(target, np.zeros(12), np.zeros(12))), 0.004)
    m = plant.measure()
    assert m.q[1] == model.q_home[1] and m.qd[1] == 0.0
    others = np.delete(np.arange(12), 1)
    travel = np.abs(m.q - model.q_home)[others] / np.abs(target - model.q_home)[others]
    assert np.all(travel > 0.5), travel               # the others track (up to the force-misfit error)
    assert m.pressures.max() <= params.pressure_max and m.pressures.min() >= 0.0


def test_a_drive_far_from_its_command_catches_up_below_the_velocity_limit(model, params):
    """A drive that resumes 0.05 m | rad away from its command (the controller's reference led while it
    held) catches up with its position correction clamped at correction_limit x the velocity limit:
    no axis exceeds the limit (unclamped, s6 reached 2.7x and five more axes 1.2-1.6x)."""
    assert params.correction_limit < 1.0
    q0 = np.array(model.q_home)
    plant = DynamicPlant(model, params, q0)
    inverse = InverseDynamics(model, model.payload)
    still = np.zeros(12)
    for _ in range(250):                              # settle holding the start
        plant.advance(DriveCommand(q0, still, still, inverse.effort(q0, still, still)), 0.002)
    target = np.clip(q0 + 0.05, model.q_min, model.q_max)
    peak = np.zeros(12)
    for _ in range(3000):
        plant.advance(DriveCommand(target, still, still, inverse.effort(target, still, still)), 0.002)
        peak = np.maximum(peak, np.abs(plant.measure().qd))
    assert np.all(peak <= model.qd_max), peak / model.qd_max
    np.testing.assert_allclose(plant.measure().q, target, atol=2e-3)        # and gets there (6 s: 0.67 mm)


def _reference_run(plant, params, target, n):
    """The integration scheme of boom_core.plant.dynamic written directly with the module functions
    (chamber_flows, compression, drive_control, ABA forward dynamics at every step): the reference
    of the plant's folded kernel."""
    from boom_core.plant.dynamic import (
        LOAD_ESTIMATE_TIME,
        drive_control,
        friction_force,
        position_gain,
        position_integral,
        stop_force,
    )
    from boom_core.plant.hydraulics import actuator_force, compression
    p, dyn = params, plant.dynamics
    h = p.dt
    q, qd, pr, x = plant._q.copy(), plant._qd.copy(), plant._p.copy(), plant._x.copy()
    load, supply = plant._load.copy(), plant._supply
    mode = None if target is None else ('own' if target[1] is None else 'effort')
    z = plant._z.copy() if mode == plant._mode else np.zeros(12)
    alpha = np.exp(-h / p.spool_tau)
    v = chamber_volumes(p, q)
    for _ in range(n):
        force = actuator_force(p, pr)
        if mode != 'own':                              # frozen without an effort: the force reference
            load = load + h / LOAD_ESTIMATE_TIME * (force - load)
        if target is None:
            u = 0.0
        else:
            ref = target[1] if target[1] is not None else load
            kp = position_gain(p, mode == 'effort')
            e = target[0][0] - q
            u = drive_control(p, plant.kf, q, qd, force, target[0], ref, supply, z, kp, plant.v_corr)
            z = position_integral(p, z, e, u, plant.z_max, np.abs(kp * e + z) > plant.v_corr)
        x = u + (x - u) * alpha
        total = force - friction_force(p, qd) + stop_force(p, q, qd)
        qd = qd + h * dyn.forward(q, qd, total)
        dq = h * qd
        q = q + dq
        v_new = chamber_volumes(p, q)
        pr = pr + compression(p, v, v_new, np.concatenate((dq, dq)))
        v = v_new
        flow, slope, drawn, d_drawn = chamber_flows(p, pr, x, supply)
        c = p.bulk_modulus * h / v
        pr = pr + c * flow / (1.0 - c * slope)
        pump = p.pump_flow * min(max((p.supply_pressure - supply) / p.compensator_band, 0.0), 1.0)
        d_pump = -p.pump_flow / p.compensator_band if 0.0 < pump < p.pump_flow else 0.0
        over = supply - p.system_relief
        k_sr = p.system_relief_flow / p.relief_override
        q_s = pump - drawn - (k_sr * over if over > 0.0 else 0.0)
        dq_s = d_pump - d_drawn - (k_sr if over > 0.0 else 0.0)
        cs = p.bulk_modulus * h / p.supply_volume
        supply = supply + cs * q_s / (1.0 - cs * dq_s)
    return q, qd, pr, supply


@pytest.mark.parametrize('with_effort', [True, False])
def test_the_folded_kernel_with_mechanics_every_step_equals_the_scheme_written_with_the_module_functions(
        model, params, with_effort):
    """mechanics_refresh = 1: the plant's step is the scheme of its module doc (to rounding); the
    shipped refresh (every 4 steps, bias forces extrapolated) stays within 1 mm | mrad / 0.5 bar of it
    on this violent test (a step, then the valves closing on the moving boom: beta5 with 500 kg rings
    at 46 rad/s; measured 0.77 mrad, 0.36 bar)."""
    exact = dataclasses.replace(params, mechanics_refresh=1)
    payload = _payload(500.0, model)
    inverse = InverseDynamics(model, payload)
    target = np.array(model.q_home) + 0.03 * (model.q_max - model.q_min)
    qd_cmd = 0.3 * np.asarray(model.qd_max) * np.sign(target - model.q_home)
    effort = inverse.effort(target, qd_cmd, np.zeros(12)) if with_effort else None
    command = DriveCommand(target, qd_cmd, np.zeros(12), effort)
    plant = DynamicPlant(model, exact, model.q_home, payload=payload)
    fast = DynamicPlant(model, params, model.q_home, payload=payload)
    assert params.mechanics_refresh > 1
    dev_q = dev_p = 0.0
    for k in range(30):                                # 0.3 s driven, 0.3 s with the valves closing
        cmd = command if k < 15 else None
        ref = _reference_run(plant, exact, plant._target(cmd), 20)
        plant.advance(cmd, 0.02)
        fast.advance(cmd, 0.02)
        m, mf = plant.measure(), fast.measure()
        np.testing.assert_allclose(m.q, ref[0], rtol=0, atol=1e-9)
        np.testing.assert_allclose(m.qd, ref[1], rtol=0, atol=1e-7)
        np.testing.assert_allclose(np.concatenate((m.pressures[:, 0], m.pressures[:, 1])), ref[2], rtol=1e-9)
        assert plant.supply_pressure == pytest.approx(ref[3], rel=1e-9)
        dev_q = max(dev_q, np.abs(mf.q - m.q).max())
        dev_p = max(dev_p, np.abs(mf.pressures - m.pressures).max())
    assert np.abs(m.q - model.q_home).max() > 1e-3     # it moved
    print(f'refresh {params.mechanics_refresh} vs 1: max |dq| {dev_q:.3g}, max |dp| {dev_p:.3g} Pa')
    assert dev_q < 1e-3 and dev_p < 5e4, (dev_q, dev_p)


def test_the_position_integral_integrates_clamps_and_freezes_while_the_valve_saturates_towards_the_error(params):
    from boom_core.plant.dynamic import position_integral
    h, ki = params.dt, params.ki
    z_max = np.full(12, 1e-3)
    e = np.array([1e-2, -1e-2, 1e-2, -1e-2, 1e-2, 1.0, 0.0, 1.0, -1.0, 2e-3, 2e-3, 2e-3])
    u = np.array([0.3, -0.3, 1.0, -1.0, -1.0, 0.5, 0.5, 0.2, 0.2, 0.999, -1.0, 1.0])
    z = np.array([0.0, 0.0, 2e-4, -2e-4, 2e-4, 9e-4, 1e-4, 0.0, 0.0, 0.0, 0.0, 0.0])
    out = position_integral(params, z, e, u, z_max)
    expect = z + h * ki * e
    np.testing.assert_allclose(out[[0, 1, 6, 9, 10]], expect[[0, 1, 6, 9, 10]], rtol=1e-12, atol=0)
    assert out[2] == z[2] and out[3] == z[3] and out[11] == 0.0     # saturated towards e: frozen
    assert out[4] == pytest.approx(z[4] + h * ki[4] * e[4])          # saturated against e: integrates
    assert out[5] == 1e-3 and out[7] == 1e-3 and out[8] == -1e-3     # clamped at +-z_max
    assert z[5] + h * ki[5] * e[5] > 1e-3 and abs(h * ki[7] * e[7]) > 1e-3


def _hold_target(plant, model, effort_of, seconds):
    target = np.array(model.q_home) + 0.02 * (model.q_max - model.q_min)
    zero = np.zeros(12)
    for _ in range(int(seconds / 0.004)):
        plant.advance(DriveCommand(target, zero, zero, effort_of(target, zero, zero)), 0.004)
    return target


def test_the_position_integral_removes_the_offset_of_a_misestimated_payload_and_resets_on_hold(model, params):
    """Without the integral a force loop holding the feedforward of a 20 % too light payload settles
    at e = k_f dF / k_p (the closed form, dF the gravity misfit); with it the error goes to 0; holding
    (no command) and a change of mode (effort / none) reset the integral."""
    wrong = InverseDynamics(model, _payload(400.0, model))
    right = InverseDynamics(model, _payload(500.0, model))
    no_ki = DynamicPlant(model, dataclasses.replace(params, ki=np.zeros(12), friction=False), model.q_home,
                         payload=_payload(500.0, model))
    target = _hold_target(no_ki, model, wrong.effort, 30.0)
    d_f = right.effort(target, np.zeros(12), np.zeros(12)) - wrong.effort(target, np.zeros(12), np.zeros(12))
    offset = no_ki.kf * d_f / params.kp
    luff = slice(0, 5)
    np.testing.assert_allclose((target - no_ki.measure().q)[luff], offset[luff], rtol=0.05)
    assert np.abs(offset[luff]).max() > 5e-4                             # a visible offset without it
    plant = DynamicPlant(model, dataclasses.replace(params, friction=False), model.q_home,
                         payload=_payload(500.0, model))
    _hold_target(plant, model, wrong.effort, 30.0)
    err = np.abs(target - plant.measure().q)[luff]
    assert np.all(err < 0.1 * np.abs(offset[luff])), (err, offset[luff])     # measured 3-6 %
    assert np.abs(plant._z).max() > 0.0
    plant.advance(None, 0.004)
    assert not plant._z.any()                                            # hold: reset
    plant.advance(DriveCommand(target, np.zeros(12), np.zeros(12), None), 0.1)
    z_own = plant._z.copy()
    assert z_own.any()
    plant.advance(DriveCommand(target, np.zeros(12), np.zeros(12), wrong.effort(target, np.zeros(12),
                                                                                np.zeros(12))), 0.004)
    assert np.abs(plant._z).max() < np.abs(z_own).max()                 # mode change: restarted from 0


def test_the_acceleration_feedforward_filter_is_the_exact_first_order_lag():
    """lowpass_step over held inputs of varying durations equals scipy's solution of T y' = u - y."""
    from scipy.integrate import solve_ivp

    from boom_core.plant.dynamic import lowpass_step
    rng = np.random.default_rng(3)
    T = 0.02
    spans = rng.uniform(0.001, 0.012, 40)
    inputs = rng.normal(0.0, 1.5, (40, 3))
    y = np.zeros(3)
    state = np.zeros(3)
    for span, u in zip(spans, inputs):
        y = lowpass_step(y, u, span, T)
        state = solve_ivp(lambda _t, s, u=u: (u - s) / T, (0.0, span), state, rtol=1e-11, atol=1e-13).y[:, -1]
        np.testing.assert_allclose(y, state, atol=1e-9)
    np.testing.assert_array_equal(lowpass_step(y, inputs[0], 0.004, 0.0), inputs[0])     # T = 0: no filter


def _qdd_response(model, params, frequency, seconds=2.0, amplitude=1.5, joint=7):
    """RMS velocity [rad/s] of ``joint`` (beta2) after 0.5 s when the command holds q, qd at home and
    its acceleration alone oscillates (``amplitude`` rad/s^2 at ``frequency`` Hz), 250 Hz commands."""
    inverse = InverseDynamics(model, model.payload)
    plant = DynamicPlant(model, params, model.q_home)
    q0, still = np.array(model.q_home), np.zeros(12)
    effort = inverse.effort(q0, still, still)
    out = []
    for k in range(int(seconds / 0.004)):
        qdd = np.zeros(12)
        qdd[joint] = amplitude * math.sin(2.0 * math.pi * frequency * k * 0.004)
        plant.advance(DriveCommand(q0, still, qdd, effort), 0.004)
        if k * 0.004 > 0.5:
            out.append(plant.measure().qd[joint])
    return float(np.sqrt(np.mean(np.square(out))))


def test_the_acceleration_feedforward_passes_slow_accelerations_and_blocks_those_at_the_wrist_mode(model, params):
    """The command's acceleration carries the controller's feedback; fed forward unfiltered through
    the spool lag it moved beta2 at its hydraulic mode (18-20 Hz in fault 12's recording). With the
    shipped filter (accel_feedforward_time) an acceleration oscillating at 19 Hz moves beta2 at most
    0.3x as much as unfiltered (measured 0.14x), one at 5 Hz at least 0.7x (measured 0.84x)."""
    assert params.accel_feedforward_time > 0.0
    unfiltered = dataclasses.replace(params, accel_feedforward_time=0.0)
    for frequency, low, high in ((19.0, 0.0, 0.3), (5.0, 0.7, 1.0)):
        ratio = _qdd_response(model, params, frequency) / _qdd_response(model, unfiltered, frequency)
        assert low <= ratio <= high, (frequency, ratio)
