"""Electro-hydraulic actuators of the ``dynamic`` plant: parameters, chamber pressures, valves, drive control.

Every actuator i (eq. 1 order) is two chambers A, B acting on its coordinate q (the piston
position of s1..s6 [m], the joint angle of beta1..beta6 [rad]) with the displacements
:math:`A_a, A_b` [m^2 | m^3/rad] (piston / annulus area of a differential cylinder; the
displacement of a rotary actuator; gear ratio x motor displacement of a geared motor) and

.. math::

    F = A_a (p_a - p_0) - A_b (p_b - p_0)   \\quad\\text{(actuator force [N | N m], } p_0 \\text{ atmosphere)}

    \\dot p_a = \\frac{\\beta_e}{V_a}(Q_a - A_a\\dot q), \\qquad \\dot p_b = \\frac{\\beta_e}{V_b}(Q_b + A_b\\dot q)

    V_a = V_{a0} + k A_a (q - q_{min}), \\qquad V_b = V_{b0} + k A_b (q_{max} - q)

with :math:`k = 1` for cylinders and rotary actuators (the chamber grows with the stroke) and
:math:`k = 0` for motors (the displaced oil passes through; the chamber is the line volume).
Chambers are stacked as 24-vectors ``[A of the 12 actuators, B of the 12]``.

Valve (proportional 4/3, closed centre, one spool per actuator, normalised spool x in [-1, 1],
first-order spool :math:`\\tau\\dot x = u - x`, deadband d as overlap): opening
:math:`o = \\max(|x| - d, 0)/(1 - d)`; x > 0 connects P->A and B->T, x < 0 P->B and A->T; per
metering edge

.. math::

    Q = K\\,o\\,f(\\Delta p), \\quad f(\\Delta p) = \\mathrm{sign}(\\Delta p)\\sqrt{|\\Delta p|}\\ (|\\Delta p| \\ge \\Delta p_l),

    f = \\frac{\\Delta p}{\\sqrt{\\Delta p_l}}\\Big(\\frac54 - \\frac{\\Delta p^2}{4\\Delta p_l^2}\\Big)
    \\ (|\\Delta p| < \\Delta p_l)

(the laminar region: value and slope continuous at :math:`\\Delta p_l`, finite slope at 0), with
:math:`K = Q_n/\\sqrt{\\Delta p_n}` from the rated flow :math:`Q_n` at :math:`\\Delta p_n` per edge.
Further flows into each chamber: port relief :math:`-K_r\\max(p - p_r, 0)` (rated flow at the
override :math:`\\Delta p_{ov}` above the setting), anti-cavitation check valve from tank
:math:`K_{ac}\\max(p_T - p, 0)`, internal leakage :math:`\\mp C_l (p_a - p_b)`. Supply: one line of
volume :math:`V_s` fed by a pressure-compensated pump :math:`Q_p = Q_{max}\\,\\mathrm{clip}((p_c - p_s)/\\Delta p_c, 0, 1)`
and capped by the system relief valve.

Friction :math:`F_f = b\\dot q + F_c\\tanh(\\dot q / v_c)`; end stops at the stroke ends: a
spring-damper contact (:math:`k_s`, :math:`c_s`) and cushioning (damping :math:`c_c` over the
last ``cushion`` of the stroke while moving towards the end).

Drive control (decentralised, per actuator, 1 kHz; :func:`drive_control`): the force reference
:math:`F_{ref} = F_{ff} + K_p e + K_d\\dot e` (feedforward force of the controller's inverse
dynamics with position / velocity feedback, :math:`e = q_{cmd} - q`) is realised by the valve:

.. math::

    w = \\dot q_{cmd} + \\tau\\ddot q_{ff} + k_f (F_{ref} - F), \\qquad
    x_{cmd} = \\frac{w}{v_{max}(F_{ref}, \\mathrm{sign}\\,w)}

(flow feedforward of the commanded velocity and, through the spool lag, of the commanded
acceleration filtered by a first-order lag :math:`\\ddot q_{ff}` (``accel_feedforward_time``,
:func:`boom_core.plant.dynamic.lowpass_step`), plus the force error, with
:math:`F_{ff}` the command's effort plus the drive's own friction :math:`F_f(\\dot q_{cmd})`; the
valve is linearised with its load-dependent full-opening speed, :func:`full_opening_speed`).
:math:`K_p = k_p / k_f` and :math:`K_d = k_d / k_f` so that :math:`k_p` [1/s] is the position
gain of the velocity loop; :math:`k_f = \\min(2\\zeta/(m\\omega_h), 1/(4\\tau k_h))` from the
hydraulic stiffness :math:`k_h = \\beta_e(A_a^2/V_a + A_b^2/V_b)` and the reflected inertia m
(damping ratio :math:`\\zeta` of the hydraulic mode by pressure feedback, bounded by the spool lag).
Position integral: :math:`w` also carries :math:`z = \\int k_i e\\,dt` (the force reference shifted
by :math:`z / k_f`), which removes the steady offset :math:`e = k_f \\Delta F / k_p` of a misestimated
feedforward; anti-windup: clamped at ``integral_limit`` of the stall force, frozen while the spool
command saturates towards the error, reset on hold and on a change between commands with and without
effort (:func:`boom_core.plant.dynamic.position_integral`; :math:`k_i` derived in docs/drives.md).
Velocity-limited position loop: the position correction :math:`k_p e + z` of :math:`w` is clamped
to :math:`\\pm c_v \\dot q_{max}` (``correction_limit`` :math:`c_v`, the model's velocity limits): a drive
that finds its command far from where it stands (resuming after a hold while the controller's
reference led) catches up at a bounded speed instead of lurching (:func:`boom_core.plant.dynamic.correction`).
"""
from __future__ import annotations

import math
import os
import pathlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from boom_core.robot.model import JOINT_NAMES, BoomModel, ModelError, default_config_dir, load_model, read_config_yaml

#: actuator kinds: chamber volumes change with the stroke (cylinder, rotary) or not (motor)
KINDS = ('cylinder', 'rotary', 'motor')
LITRE_PER_MIN = 1e-3 / 60.0


class HydraulicConfigError(ModelError):
    """Invalid hydraulic parameters; the message names the key and the value."""


#: global keys of ``hydraulic:``: (unit, lower bound, upper bound) (bounds inclusive)
GLOBAL_SPEC = {
    'integration_step': ('s', 1e-5, 2e-3),
    'bulk_modulus': ('Pa', 7e8, 1.4e9),
    'atmospheric_pressure': ('Pa', 9e4, 1.1e5),
    'tank_pressure': ('Pa', 1e5, 1e6),
    'supply_pressure': ('Pa', 2e7, 3.5e7),
    'system_relief': ('Pa', 2e7, 3.8e7),
    'system_relief_flow': ('m^3/s', 1e-4, 0.1),
    'compensator_band': ('Pa', 1e5, 5e6),
    'pump_flow': ('m^3/s', 1e-4, 0.1),
    'supply_volume': ('m^3', 1e-4, 1.0),
    'port_relief': ('Pa', 2e7, 3.8e7),
    'relief_override': ('Pa', 1e5, 5e6),
    'valve_dp': ('Pa', 1e5, 1e7),
    'laminar_dp': ('Pa', 1e3, 1e6),
    'hold_pressure': ('Pa', 1e5, 1e7),
    'max_w_dt': ('-', 0.01, 1.0),
    'mechanics_refresh': ('steps', 1, 10),
    'rated_payload': ('kg', 0.0, 1e4),
    'integral_limit': ('-', 0.0, 1.0),
    'own_load_kp_factor': ('-', 0.05, 1.0),
    'correction_limit': ('-', 0.05, 10.0),
    'accel_feedforward_time': ('s', 0.0, 0.2),
}
#: per-actuator keys: (unit, lower bound, upper bound); geometry depends on the kind
ACTUATOR_SPEC = {
    'bore': ('m', 0.01, 0.6),              # cylinder piston diameter
    'rod': ('m', 0.005, 0.5),              # cylinder rod diameter (< bore)
    'displacement': ('m^3/rad', 1e-7, 0.1),  # rotary actuator / motor, per rad of its shaft
    'gear': ('-', 1.0, 1000.0),            # motor -> joint ratio (motor only)
    'dead_volume_a': ('m^3', 1e-5, 0.1),
    'dead_volume_b': ('m^3', 1e-5, 0.1),
    'valve_flow': ('m^3/s', 1e-6, 0.05),   # rated flow per edge at valve_dp, full spool
    'spool_tau': ('s', 1e-3, 0.2),
    'deadband': ('-', 0.0, 0.5),
    'relief_flow': ('m^3/s', 1e-6, 0.1),   # port relief flow at relief_override
    'anticavitation_flow': ('m^3/s', 1e-6, 0.1),   # check valve from tank, flow at 1 bar
    'leakage': ('m^3/(s Pa)', 0.0, 1e-10),
    'viscous': ('N s/m | N m s/rad', 0.0, 1e8),
    'coulomb': ('N | N m', 0.0, 1e6),
    'coulomb_velocity': ('m/s | rad/s', 1e-4, 1.0),
    'stop_stiffness': ('N/m | N m/rad', 1e3, 1e11),
    'stop_damping': ('N s/m | N m s/rad', 0.0, 1e9),
    'cushion': ('m | rad', 0.0, 0.5),
    'cushion_damping': ('N s/m | N m s/rad', 0.0, 1e9),
    'kp': ('1/s', 0.1, 50.0),
    'kd': ('-', 0.0, 2.0),
    'ki': ('1/s^2', 0.0, 100.0),
    'damping_ratio': ('-', 0.0, 2.0),
}
_GEOMETRY = {'cylinder': ('bore', 'rod'), 'rotary': ('displacement',), 'motor': ('displacement', 'gear')}
_COMMON = tuple(k for k in ACTUATOR_SPEC if k not in ('bore', 'rod', 'displacement', 'gear'))


def _frozen(values: Any) -> np.ndarray:
    arr = np.array(values, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class HydraulicParams:
    """Validated hydraulic parameters; per-actuator arrays (12,) in eq. 1 order, chamber arrays (24,)
    ``[A; B]``. Build with :func:`hydraulic_params_from_dict` / :func:`load_hydraulic_params`.

    Derived: ``area`` (24,) :math:`[A_a; A_b]`, ``dvdq`` (24,) :math:`[k A_a; -k A_b]`,
    ``v0`` (24,) the chamber volume at q = q_min (A) / q = q_max (B) plus the dead volumes,
    ``k_valve`` (24,) :math:`K = Q_n/\\sqrt{\\Delta p_n}` (both edges of a chamber),
    ``k_relief`` (24,), ``k_anticav`` (24,)."""

    kinds: tuple[str, ...]
    area_a: np.ndarray
    area_b: np.ndarray
    volume_scale: np.ndarray          # k of the module doc: 1 cylinder / rotary, 0 motor
    dead_volume_a: np.ndarray
    dead_volume_b: np.ndarray
    valve_flow: np.ndarray
    spool_tau: np.ndarray
    deadband: np.ndarray
    relief_flow: np.ndarray
    anticavitation_flow: np.ndarray
    leakage: np.ndarray
    viscous: np.ndarray
    coulomb: np.ndarray
    coulomb_velocity: np.ndarray
    stop_stiffness: np.ndarray
    stop_damping: np.ndarray
    cushion: np.ndarray
    cushion_damping: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    ki: np.ndarray
    damping_ratio: np.ndarray
    q_min: np.ndarray
    q_max: np.ndarray
    dt: float = 1e-3
    bulk_modulus: float = 1.0e9
    atmospheric_pressure: float = 1.0e5
    tank_pressure: float = 2.0e5
    supply_pressure: float = 2.8e7
    system_relief: float = 3.0e7
    system_relief_flow: float = 0.02
    compensator_band: float = 1.0e6
    pump_flow: float = 0.015
    supply_volume: float = 0.02
    port_relief: float = 3.3e7
    relief_override: float = 2.0e6
    valve_dp: float = 1.0e6
    laminar_dp: float = 2.0e5
    hold_pressure: float = 3.0e6
    max_w_dt: float = 0.5
    mechanics_refresh: int = 1
    rated_payload: float = 0.0
    integral_limit: float = 0.5
    own_load_kp_factor: float = 0.5
    correction_limit: float = 0.5
    accel_feedforward_time: float = 0.0
    friction: bool = True
    deadband_compensation: float = 1.0
    names: tuple[str, ...] = JOINT_NAMES
    area: np.ndarray = field(init=False, repr=False)
    dvdq: np.ndarray = field(init=False, repr=False)
    v0: np.ndarray = field(init=False, repr=False)
    k_valve: np.ndarray = field(init=False, repr=False)
    k_relief: np.ndarray = field(init=False, repr=False)
    k_anticav: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        k = self.volume_scale
        object.__setattr__(self, 'area', _frozen(np.concatenate((self.area_a, self.area_b))))
        object.__setattr__(self, 'dvdq', _frozen(np.concatenate((k * self.area_a, -k * self.area_b))))
        object.__setattr__(self, 'v0', _frozen(np.concatenate((self.dead_volume_a, self.dead_volume_b))))
        object.__setattr__(self, 'k_valve', _frozen(np.tile(self.valve_flow / math.sqrt(self.valve_dp), 2)))
        object.__setattr__(self, 'k_relief', _frozen(np.tile(self.relief_flow / self.relief_override, 2)))
        object.__setattr__(self, 'k_anticav', _frozen(np.tile(self.anticavitation_flow / 1e5, 2)))

    @property
    def pressure_max(self) -> float:
        """Highest admissible chamber pressure: port relief setting + override [Pa]."""
        return self.port_relief + self.relief_override


def chamber_volumes(p: HydraulicParams, q: np.ndarray) -> np.ndarray:
    """:math:`[V_a; V_b]` (24,) [m^3] at q (12,): :math:`V_a = V_{a0} + k A_a (q - q_{min})`,
    :math:`V_b = V_{b0} + k A_b (q_{max} - q)`."""
    return p.v0 + p.dvdq * np.concatenate((q - p.q_min, q - p.q_max))


def actuator_force(p: HydraulicParams, pressures: np.ndarray) -> np.ndarray:
    """:math:`F = A_a (p_a - p_0) - A_b (p_b - p_0)` (12,) [N | N m] from chamber pressures (24,) [Pa]."""
    g = pressures - p.atmospheric_pressure
    n = len(p.names)
    return p.area_a * g[:n] - p.area_b * g[n:]


def hydraulic_stiffness(p: HydraulicParams, q: np.ndarray) -> np.ndarray:
    """:math:`k_h = \\beta_e (A_a^2 / V_a + A_b^2 / V_b)` (12,) [N/m | N m/rad] of the trapped oil at q."""
    v = chamber_volumes(p, q)
    n = len(p.names)
    return p.bulk_modulus * (p.area_a ** 2 / v[:n] + p.area_b ** 2 / v[n:])


def natural_frequencies(p: HydraulicParams, q: np.ndarray, inertia: np.ndarray) -> np.ndarray:
    """:math:`\\omega_h = \\sqrt{k_h / m}` (12,) [rad/s] with ``inertia`` m (12,) [kg | kg m^2] the reflected
    inertia of each actuator (the diagonal of :math:`M_q`: the others held)."""
    return np.sqrt(hydraulic_stiffness(p, q) / inertia)


def force_gain(p: HydraulicParams, q: np.ndarray, inertia: np.ndarray) -> np.ndarray:
    """:math:`k_f = \\min(2\\zeta / (m\\omega_h), 1/(4\\tau k_h))` (12,) [m/(s N) | rad/(s N m)] (module doc)."""
    kh = hydraulic_stiffness(p, q)
    wh = np.sqrt(kh / inertia)
    return np.minimum(2.0 * p.damping_ratio / (inertia * wh), 0.25 / (p.spool_tau * kh))


def orifice(dp: np.ndarray, laminar_dp: float) -> tuple[np.ndarray, np.ndarray]:
    """Orifice law :math:`f(\\Delta p)` [sqrt(Pa)] and its slope :math:`f'` [1/sqrt(Pa)] (module doc):
    turbulent :math:`\\mathrm{sign}(\\Delta p)\\sqrt{|\\Delta p|}` outside the laminar region, a C1 cubic inside."""
    a = np.abs(dp)
    r = np.sqrt(np.maximum(a, laminar_dp))
    inside = a < laminar_dp
    x2 = (dp * dp) * (1.0 / (laminar_dp * laminar_dp))
    sl = 1.0 / math.sqrt(laminar_dp)
    f = np.where(inside, dp * sl * (1.25 - 0.25 * x2), np.copysign(r, dp))
    df = np.where(inside, sl * (1.25 - 0.75 * x2), 0.5 / r)
    return f, df


def valve_opening(x: np.ndarray, deadband: np.ndarray) -> np.ndarray:
    """Normalised metering opening :math:`o = \\max(|x| - d, 0) / (1 - d)` (12,) [-]."""
    return np.maximum(np.abs(x) - deadband, 0.0) / (1.0 - deadband)


def chamber_flows(p: HydraulicParams, pressures: np.ndarray, x: np.ndarray, supply: float,
                  speed: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Flows into the 24 chambers [m^3/s], their slopes :math:`\\partial Q/\\partial p` (24,) [m^3/(s Pa)]
    (all <= 0), and the flow drawn from the supply line with its slope in the supply pressure.

    Valve edges (P->A, B->T for x > 0; P->B, A->T for x < 0), port relief, anti-cavitation, internal
    leakage (module doc); ``speed`` (12,) scales the valve opening (a clogged valve, fault injection)."""
    n = len(p.names)
    o = valve_opening(x, p.deadband)
    if speed is not None:
        o = o * speed
    o24 = np.concatenate((o, o)) * p.k_valve
    to_supply = np.concatenate((x > 0.0, x < 0.0))
    upstream = np.where(to_supply, supply, p.tank_pressure)
    f, df = orifice(upstream - pressures, p.laminar_dp)
    q_valve = o24 * f
    dq = -o24 * df
    over = pressures - p.port_relief
    relief = over > 0.0
    under = p.tank_pressure - pressures
    cav = under > 0.0
    q = q_valve - p.k_relief * np.maximum(over, 0.0) + p.k_anticav * np.maximum(under, 0.0)
    dq -= p.k_relief * relief + p.k_anticav * cav
    if p.leakage.any():
        leak = p.leakage * (pressures[:n] - pressures[n:])
        q += np.concatenate((-leak, leak))
        dq -= np.tile(p.leakage, 2)
    drawn = float(q_valve @ to_supply)
    d_drawn = float(o24 @ (df * to_supply))
    return q, dq, drawn, d_drawn


def compression(p: HydraulicParams, v_old: np.ndarray, v_new: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """Pressure change of trapped oil over a step [Pa] (24,), exact for a constant bulk modulus:
    :math:`\\beta\\ln(V_{old}/V_{new})` where the chamber volume follows the stroke (k = 1) and
    :math:`-\\beta\\,\\partial V/\\partial q\\,\\Delta q / V` for a motor's constant line volume (k = 0);
    ``dq`` (24,) the stroke change tiled for both chambers."""
    stroke = p.dvdq != 0.0
    return p.bulk_modulus * np.where(stroke, np.log(v_old / v_new),
                                     -np.concatenate((p.area_a, -p.area_b)) * dq / v_new)


def full_opening_speed(p: HydraulicParams, force: np.ndarray, extend: np.ndarray, supply: float) -> np.ndarray:
    """Steady speed at full opening :math:`v_{max}` (12,) [m/s | rad/s] against the load force ``force``
    (both edges of a symmetric spool, meter-in and meter-out):
    extending :math:`v = K\\sqrt{(A_a p_s - A_b p_T - F)/(A_a^3 + A_b^3)}`, retracting
    :math:`v = K\\sqrt{(A_b p_s - A_a p_T + F)/(A_a^3 + A_b^3)}`, the drive floored at 5 % of the supply."""
    aa, ab = p.area_a, p.area_b
    pa = p.atmospheric_pressure
    g_s, g_t = supply - pa, p.tank_pressure - pa
    drive = np.where(extend, aa * g_s - ab * g_t - force, ab * g_s - aa * g_t + force)
    floor = 0.05 * g_s * (aa + ab) * 0.5
    k = p.k_valve[:len(p.names)]
    return k * np.sqrt(np.maximum(drive, floor) / (aa ** 3 + ab ** 3))


# ---------------------------------------------------------------- config

def _num(mapping: Mapping, key: str, where: str, spec: tuple) -> float:
    if key not in mapping:
        raise HydraulicConfigError(f'{where}.{key}: missing')
    value = mapping[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise HydraulicConfigError(f'{where}.{key}: expected a number [{spec[0]}], got {value!r}')
    value = float(value)
    unit, lo, hi = spec
    if not (math.isfinite(value) and lo <= value <= hi):
        raise HydraulicConfigError(f'{where}.{key}: {value!r} {unit} outside [{lo:g}, {hi:g}] {unit}')
    return value


def hydraulic_params_from_dict(cfg: Any, model: BoomModel, source: str = 'drives') -> HydraulicParams:
    """Validate the ``hydraulic:`` section of config/drives.yaml (layout in docs/drives.md): every key of
    :data:`GLOBAL_SPEC` and, per actuator of ``JOINT_NAMES``, ``kind`` with its geometry and every
    common key of :data:`ACTUATOR_SPEC`, each inside its bounds. :class:`HydraulicConfigError` names
    the key and the value."""
    where = f'{source}.hydraulic'
    if not isinstance(cfg, Mapping):
        raise HydraulicConfigError(f'{where}: expected a mapping, got {cfg!r}')
    known = set(GLOBAL_SPEC) | {'actuators', 'friction', 'deadband_compensation'}
    extra = sorted(set(cfg) - known)
    if extra:
        raise HydraulicConfigError(f'{where}: unknown key(s) {extra}; valid: {sorted(known)}')
    glob = {k: _num(cfg, k, where, s) for k, s in GLOBAL_SPEC.items()}
    if not glob['mechanics_refresh'].is_integer():
        raise HydraulicConfigError(f'{where}.mechanics_refresh: expected a whole number of steps, got '
                                   f'{cfg["mechanics_refresh"]!r}')
    glob['mechanics_refresh'] = int(glob['mechanics_refresh'])
    friction = cfg.get('friction', True)
    if not isinstance(friction, bool):
        raise HydraulicConfigError(f'{where}.friction: expected a bool, got {friction!r}')
    comp = _num(cfg, 'deadband_compensation', where, ('-', 0.0, 1.0)) if 'deadband_compensation' in cfg else 1.0
    if glob['system_relief'] <= glob['supply_pressure']:
        raise HydraulicConfigError(f'{where}.system_relief: {glob["system_relief"]!r} Pa must exceed '
                                   f'supply_pressure {glob["supply_pressure"]!r} Pa')
    if glob['port_relief'] <= glob['supply_pressure']:
        raise HydraulicConfigError(f'{where}.port_relief: {glob["port_relief"]!r} Pa must exceed '
                                   f'supply_pressure {glob["supply_pressure"]!r} Pa')
    acts = cfg.get('actuators')
    if not isinstance(acts, Mapping):
        raise HydraulicConfigError(f'{where}.actuators: expected a mapping, got {acts!r}')
    unknown = sorted(set(acts) - set(JOINT_NAMES))
    if unknown:
        raise HydraulicConfigError(f'{where}.actuators: unknown actuator(s) {unknown}; valid: {list(JOINT_NAMES)}')
    kinds, aa, ab, vs = [], [], [], []
    cols = {k: [] for k in _COMMON}
    for name in JOINT_NAMES:
        w = f'{where}.actuators.{name}'
        row = acts.get(name)
        if not isinstance(row, Mapping):
            raise HydraulicConfigError(f'{w}: missing or not a mapping, got {row!r}')
        kind = row.get('kind')
        if kind not in KINDS:
            raise HydraulicConfigError(f'{w}.kind: expected one of {list(KINDS)}, got {kind!r}')
        allowed = {'kind', *_GEOMETRY[kind], *_COMMON}
        extra = sorted(set(row) - allowed)
        if extra:
            raise HydraulicConfigError(f'{w}: unknown field(s) {extra} for a {kind}; valid: {sorted(allowed)}')
        geo = {k: _num(row, k, w, ACTUATOR_SPEC[k]) for k in _GEOMETRY[kind]}
        if kind == 'cylinder':
            if geo['rod'] >= geo['bore']:
                raise HydraulicConfigError(f'{w}.rod: {geo["rod"]!r} m must be smaller than bore {geo["bore"]!r} m')
            a = math.pi / 4.0 * geo['bore'] ** 2
            aa.append(a)
            ab.append(a - math.pi / 4.0 * geo['rod'] ** 2)
            vs.append(1.0)
        elif kind == 'rotary':
            aa.append(geo['displacement'])
            ab.append(geo['displacement'])
            vs.append(1.0)
        else:
            aa.append(geo['displacement'] * geo['gear'])
            ab.append(geo['displacement'] * geo['gear'])
            vs.append(0.0)
        kinds.append(kind)
        for k in _COMMON:
            cols[k].append(_num(row, k, w, ACTUATOR_SPEC[k]))
    params = HydraulicParams(
        kinds=tuple(kinds), area_a=_frozen(aa), area_b=_frozen(ab), volume_scale=_frozen(vs),
        q_min=_frozen(model.q_min), q_max=_frozen(model.q_max), friction=friction,
        deadband_compensation=comp, dt=glob.pop('integration_step'),
        **{k: _frozen(v) for k, v in cols.items()}, **glob)
    # the port reliefs must pass what the valve delivers into a blocked chamber
    for i, name in enumerate(JOINT_NAMES):
        if params.relief_flow[i] < params.valve_flow[i]:
            raise HydraulicConfigError(f'{where}.actuators.{name}.relief_flow: {params.relief_flow[i]!r} m^3/s '
                                       f'below valve_flow {params.valve_flow[i]!r} m^3/s (the relief must '
                                       f'pass what the valve delivers)')
    return params


def load_hydraulic_params(path: str | os.PathLike | None = None, model: BoomModel | None = None) -> HydraulicParams:
    """The ``hydraulic:`` section of config/drives.yaml (default) for ``model`` (default config/boom.yaml)."""
    path = pathlib.Path(path) if path is not None else default_config_dir() / 'drives.yaml'
    model = model if model is not None else load_model()
    cfg = read_config_yaml(path, 'drive parameters', HydraulicConfigError)
    if not isinstance(cfg, Mapping) or 'hydraulic' not in cfg:
        raise HydraulicConfigError(f'{path}.hydraulic: missing (the dynamic plant needs it)')
    return hydraulic_params_from_dict(cfg['hydraulic'], model, source=str(path))
