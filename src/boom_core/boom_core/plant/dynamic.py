"""The ``dynamic`` plant: the boom's rigid-body dynamics on 12 electro-hydraulic actuators (Fig. 9, last blocks).

State: positions q and velocities qd (12,) [m | rad, per s], chamber pressures (24,) [Pa abs],
spool positions x (12,) [-], supply-line pressure [Pa abs], the drives' load estimate (12,), their
position integrals (12,) [m/s | rad/s] (:func:`position_integral`).
Equations: :mod:`boom_core.plant.hydraulics` (chambers, valves, drive control) and
:mod:`boom_core.robot.dynamics` (ABA in actuator coordinates, payload).

One fixed step h (``integration_step``, 1 ms), command held (zero-order hold):

1. drive control at the state of the step's start: spool command u (:func:`drive_control`), the
   force reference the command's effort plus the drive's own friction :func:`friction_force` at
   the commanded velocity (without an effort: the load estimate, a low-pass of F while holding or
   commanded with an effort, frozen while commanded without one); then the position integral
   (:func:`position_integral`, reset when the mode hold / effort / no effort changes);
2. spool, exact first order: :math:`x^+ = u + (x - u)e^{-h/\\tau}`;
3. mechanics, semi-implicit (symplectic) Euler: :math:`\\ddot q = M_q^{-1}(F - F_f + F_s - b_q)`,
   :math:`\\dot q^+ = \\dot q + h\\ddot q`, :math:`q^+ = q + h\\dot q^+` with :math:`M_q^{-1}` and the bias
   forces :math:`b_q` (:meth:`~boom_core.robot.dynamics.RigidBodyDynamics.linearised`: gravity, Coriolis,
   the linkages' curvature) refreshed every ``mechanics_refresh`` steps (config/drives.yaml, 4) and
   :math:`b_q` extrapolated linearly in time from the last two refreshes in between (with 1: ABA
   at every step, to rounding; the error of 4 against 1 is measured in docs/dynamics.md); a jammed
   actuator: the inverse of the free block of :math:`M_q`, :math:`\\dot q_i = 0`;
4. pressures: the exact compression of the trapped oil from :math:`V(q)` to :math:`V(q^+)`
   (:func:`~boom_core.plant.hydraulics.compression`) to :math:`p^*`, then the flows linearly implicit
   per chamber, :math:`p^+ = p^* + \\frac{h\\beta/V\\,Q(p^*)}{1 - h\\beta/V\\,\\partial Q/\\partial p}` (every
   :math:`\\partial Q/\\partial p \\le 0`: unconditionally stable for the stiff orifice, relief and
   anti-cavitation flows); the supply line the same way.

With the valves closed and no relief, leakage or friction acting, the pressures are then exact
functions of q, the system is conservative and symplectic Euler keeps its energy without drift
(oscillating by O(h w)); it is stable for :math:`\\omega h < 2`: the loader refuses parameters whose
highest hydraulic, end-stop or friction rate at home exceeds ``max_w_dt`` / h.

Load holding: with no valid command the spool command is 0, the spools close with their lag and
the trapped oil holds the load; the position creeps only through the modelled leakage.
"""
from __future__ import annotations

import math
import os
from typing import Any

import numpy as np

from boom_core.plant.base import (
    CommandStatus,
    DriveCommand,
    Plant,
    PlantError,
    PlantMeasurement,
    check_command,
    initial_positions,
)
from boom_core.plant.hydraulics import (
    HydraulicConfigError,
    HydraulicParams,
    actuator_force,
    force_gain,
    full_opening_speed,
    hydraulic_stiffness,
    load_hydraulic_params,
)
from boom_core.plant.kinematic import DEADBAND_SMOOTHING, compensate_deadband
from boom_core.robot.dynamics import RigidBodyDynamics
from boom_core.robot.model import BoomModel, Payload

#: time constant [s] of the drives' own load estimate (the force reference when a command has no effort)
LOAD_ESTIMATE_TIME = 0.5


def friction_force(p: HydraulicParams, qd: np.ndarray) -> np.ndarray:
    """:math:`F_f = b\\dot q + F_c\\tanh(\\dot q / v_c)` (12,) [N | N m] (zeros with friction off)."""
    if not p.friction:
        return np.zeros_like(qd)
    return p.viscous * qd + p.coulomb * np.tanh(qd / p.coulomb_velocity)


def stop_force(p: HydraulicParams, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """End stops (12,) [N | N m]: contact spring-damper beyond ``[q_min, q_max]`` and cushioning
    damping over the last ``cushion`` of the stroke while moving towards its end."""
    over = np.maximum(q - p.q_max, 0.0) - np.maximum(p.q_min - q, 0.0)
    contact = over != 0.0
    cush = np.maximum(p.cushion, 1e-9)
    depth_hi = np.clip((q - (p.q_max - p.cushion)) / cush, 0.0, 1.0) * (qd > 0.0)
    depth_lo = np.clip(((p.q_min + p.cushion) - q) / cush, 0.0, 1.0) * (qd < 0.0)
    return -p.stop_stiffness * over - (p.stop_damping * contact + p.cushion_damping * (depth_hi + depth_lo)) * qd


def correction(kp: np.ndarray, e: np.ndarray, z: Any, v_max: np.ndarray | None) -> np.ndarray:
    """The position correction of the flow demand :math:`c = \\mathrm{clip}(k_p e + z, -v_{max}, v_{max})`
    (12,) [m/s | rad/s]; ``v_max`` None: not clamped."""
    c = kp * e + z
    return c if v_max is None else np.clip(c, -v_max, v_max)


def correction_bound(p: HydraulicParams, qd_max: np.ndarray) -> np.ndarray:
    """:math:`v_{max} = c_v \\dot q_{max}` (12,) [m/s | rad/s] of :func:`correction` (``correction_limit``)."""
    return p.correction_limit * np.asarray(qd_max, dtype=float)


def lowpass_step(y: np.ndarray, u: np.ndarray, elapsed: float, time_constant: float) -> np.ndarray:
    r"""The first-order lag :math:`T\dot y = u - y` after ``elapsed`` [s] with the input u held,
    exactly: :math:`y^+ = u + (y - u)\,e^{-elapsed/T}` (shapes (n,), u's unit); :math:`T \le 0`: u."""
    if not time_constant > 0.0:
        return u
    return u + (y - u) * math.exp(-max(elapsed, 0.0) / time_constant)


def drive_control(p: HydraulicParams, kf: np.ndarray, q: np.ndarray, qd: np.ndarray, force: np.ndarray,
                  target: tuple, force_ref: np.ndarray, supply: float, integral: Any = 0.0,
                  kp: np.ndarray | None = None, v_corr: np.ndarray | None = None) -> np.ndarray:
    r"""Spool command u (12,) in [-1, 1] of the decentralised force controllers (hydraulics module doc):
    :math:`w = \\dot q_{cmd} + \\tau\\ddot q_{ff} + c + k_d\\dot e + k_f (F_{ff} - F)` with the
    position correction :math:`c = \\mathrm{clip}(k_p e + z, \\pm v_{corr})` (:func:`correction`),
    :math:`u = w / v_{max}(F)`, then the valve amplifier's deadband compensation.
    ``target`` = (q_cmd, qd_cmd, qdd_ff, w_c) (12,) each with :math:`\ddot q_{ff}` the commanded
    acceleration through the feedforward filter (:func:`lowpass_step`), :math:`w_c = \dot F_{ff} / k_h` the flow that
    compresses the oil to the changing feedforward force; ``force_ref`` the feedforward force (12,);
    ``integral`` z (12,) the integral of the position error (:func:`position_integral`); ``kp`` the
    position gain (default ``p.kp``; :func:`position_gain`); ``v_corr`` the bound of the correction
    (:func:`correction_bound`; None: not clamped)."""
    q_cmd, qd_cmd, qdd_cmd, comp = target
    kp = p.kp if kp is None else kp
    w = (qd_cmd + p.spool_tau * qdd_cmd + comp + correction(kp, q_cmd - q, integral, v_corr)
         + p.kd * (qd_cmd - qd) + kf * (force_ref - force))
    u = np.clip(w / full_opening_speed(p, force, w > 0.0, supply), -1.0, 1.0)
    return compensate_deadband(u, p)


def position_gain(p: HydraulicParams, with_effort: bool) -> np.ndarray:
    """Position gain (12,) [1/s]: ``kp``, times ``own_load_kp_factor`` for commands without an effort
    (the force reference then is the drive's frozen load estimate; docs/drives.md)."""
    return p.kp if with_effort else p.kp * p.own_load_kp_factor


def integral_limit(p: HydraulicParams, kf: np.ndarray) -> np.ndarray:
    """Clamp :math:`z_{max} = k_f\\,c_I\\,\\max(A_a, A_b)(p_s - p_0)` (12,) [m/s | rad/s] of the position
    integral: it may shift the force reference by at most ``integral_limit`` (:math:`c_I`) of the stall force."""
    return kf * p.integral_limit * np.maximum(p.area_a, p.area_b) * (p.supply_pressure - p.atmospheric_pressure)


def position_integral(p: HydraulicParams, z: np.ndarray, e: np.ndarray, u: np.ndarray,
                      z_max: np.ndarray, clamped: Any = False) -> np.ndarray:
    r"""One step of the drives' position integral z (12,) [m/s | rad/s] with anti-windup:
    :math:`z^+ = \\mathrm{clip}(z + h k_i e, -z_{max}, z_{max})`, frozen (:math:`z^+ = z`, then clamped)
    where the spool command ``u`` of this step is saturated (:math:`|u| \\ge 1`) or the position
    correction is ``clamped`` (:func:`correction`, its bound reached) in the direction of the error e
    (conditional integration); e = q_cmd - q at the step's start. The plant resets z to 0 when the
    drive's mode changes (hold, command with / without effort)."""
    free = ((np.abs(u) < 1.0) & ~np.asarray(clamped, dtype=bool)) | (u * e <= 0.0)
    return np.clip(z + p.dt * p.ki * e * free, -z_max, z_max)


class _Kernel:
    """Constants of the integration step, built once from :class:`HydraulicParams` (the same
    expressions as :func:`actuator_force`, :func:`chamber_volumes`, :func:`compression`,
    :func:`chamber_flows`, :func:`full_opening_speed` and :func:`drive_control`, folded into
    matrices and per-chamber vectors)."""

    def __init__(self, p: HydraulicParams):
        n = len(p.names)
        eye = np.eye(n)
        self.f_of_p = np.hstack((np.diag(p.area_a), -np.diag(p.area_b)))        # F = f_of_p @ pr + f_0
        self.f_0 = -(p.area_a - p.area_b) * p.atmospheric_pressure
        self.dv = np.vstack((np.diag(p.dvdq[:n]), np.diag(p.dvdq[n:])))        # V = v_const + dv @ q
        self.v_const = p.v0 - p.dvdq * np.concatenate((p.q_min, p.q_max))
        stroke = p.dvdq != 0.0
        self.beta = p.bulk_modulus * stroke                                    # beta ln(V/V+), stroke chambers
        a24 = np.concatenate((p.area_a, -p.area_b))
        self.motor = -p.bulk_modulus * np.vstack((eye, eye)) * (a24 * ~stroke)[:, None]
        self.beta_h = p.bulk_modulus * p.dt
        self.deadband24 = np.tile(p.deadband, 2)
        self.o_gain = p.k_valve / (1.0 - self.deadband24)
        self.inv_dl2 = 1.0 / (p.laminar_dp * p.laminar_dp)
        self.sl = 1.0 / math.sqrt(p.laminar_dp)
        leak = np.diag(p.leakage)
        self.leak = np.block([[-leak, leak], [leak, -leak]])                  # leakage flows = leak @ pr
        self.leak_slope = -np.tile(p.leakage, 2)
        self.pump_slope = p.pump_flow / p.compensator_band
        self.k_sr = p.system_relief_flow / p.relief_override
        self.cs = p.bulk_modulus * p.dt / p.supply_volume
        self.aa, self.ab = p.area_a, p.area_b
        g_t = p.tank_pressure - p.atmospheric_pressure
        self.c_ext = -p.area_b * g_t
        self.c_ret = -p.area_a * g_t
        self.floor = 0.05 * (p.area_a + p.area_b) * 0.5
        self.k_speed = p.k_valve[:n] / np.sqrt(p.area_a ** 3 + p.area_b ** 3)
        cd = p.deadband_compensation * p.deadband
        self.cd = cd if cd.any() else None
        self.one_m_cd = 1.0 - cd
        self.kd_any = bool(p.kd.any())
        self.ones = np.ones(n)
        self.inv_us = 1.0 / np.maximum(DEADBAND_SMOOTHING * p.deadband, 1e-12)
        self.stop_mid = 0.5 * (p.q_min + p.q_max)
        self.stop_free = 0.5 * (p.q_max - p.q_min) - p.cushion     # |q - mid| beyond this: cushion or stop


class DynamicPlant(Plant):
    """Rigid-body boom on hydraulic actuators behind the :class:`~boom_core.plant.base.Plant` interface
    (module doc). ``measure()`` reports the actuator forces (``effort``) and the chamber pressures."""

    kind = 'dynamic'

    def __init__(self, model: BoomModel, params: HydraulicParams, q0: Any, t: float = 0.0,
                 payload: Payload | None = None):
        super().__init__()
        self.model = model
        self.params = params
        # drive gains from the nominal configuration (home, rated payload at the TCP): the drives know
        # only their own pressures and position, so their gains are constants
        self.dynamics = RigidBodyDynamics(model, Payload(params.rated_payload, model.tcp_offset))
        self.nominal_inertia = np.diag(self.dynamics.mass_matrix(model.q_home))
        self.kf = force_gain(params, model.q_home, self.nominal_inertia)
        self.z_max = integral_limit(params, self.kf)
        self.v_corr = correction_bound(params, model.qd_max)
        # the stability check on the lightest boom (no payload)
        self.dynamics.set_payload(Payload(0.0, model.tcp_offset))
        self._check_stability(np.diag(self.dynamics.mass_matrix(model.q_home)))
        self.dynamics.set_payload(payload or model.payload or Payload(0.0, model.tcp_offset))
        self._alpha = np.exp(-params.dt / params.spool_tau)
        self._kernel = _Kernel(params)
        self.reset(q0, t)

    @classmethod
    def from_config(cls, model: BoomModel, q0: Any, drives_file: str | os.PathLike | None = None,
                    t: float = 0.0) -> DynamicPlant:
        """The plant of the ``hydraulic:`` section of config/drives.yaml (or ``drives_file``), at rest at q0."""
        try:
            params = load_hydraulic_params(drives_file, model)
        except HydraulicConfigError as exc:
            raise PlantError(str(exc)) from exc
        return cls(model, params, q0, t)

    def _check_stability(self, inertia: np.ndarray) -> None:
        """Refuse parameters whose fastest rate at home breaks the explicit mechanics (w h <= max_w_dt)."""
        p = self.params
        h = p.dt
        rates = {
            'hydraulic natural frequency': np.sqrt(hydraulic_stiffness(p, self.model.q_home) / inertia) * h,
            'end stop (stop_stiffness)': np.sqrt(p.stop_stiffness / inertia) * h,
            'damping (viscous + coulomb / coulomb_velocity + stop_damping + cushion_damping)':
                (p.viscous + p.coulomb / p.coulomb_velocity + p.stop_damping + p.cushion_damping) / inertia * h,
        }
        for what, wdt in rates.items():
            i = int(np.argmax(wdt))
            if wdt[i] > p.max_w_dt:
                raise PlantError(f'hydraulic.actuators.{p.names[i]}: {what} times integration_step is '
                                 f'{wdt[i]:.3f} > max_w_dt {p.max_w_dt} (reflected inertia {inertia[i]:.4g} '
                                 f'at home): unstable at h = {h} s')

    @property
    def dt(self) -> float:
        return self.params.dt

    @property
    def payload(self) -> Payload:
        """The payload the boom carries (the truth)."""
        return self.dynamics.payload

    def set_payload(self, payload: Payload) -> None:
        """The carried payload from now on (a load picked up or dropped while the boom moves or holds)."""
        self.dynamics.set_payload(payload)
        self._since_refresh = 0                        # the mass matrix changed: refresh at the next step

    # ------------------------------------------------------------------ state
    def holding_pressures(self, q: np.ndarray) -> np.ndarray:
        """Chamber pressures (24,) [Pa] that hold the boom at rest at q: the lower chamber at
        ``hold_pressure``, the other balancing the gravity load :math:`F_g(q)`."""
        p = self.params
        force = self.dynamics.gravity(q)
        g_hold = p.hold_pressure - p.atmospheric_pressure
        push = force >= 0.0
        g_a = np.where(push, (force + p.area_b * g_hold) / p.area_a, g_hold)
        g_b = np.where(push, g_hold, (p.area_a * g_hold - force) / p.area_b)
        return np.concatenate((g_a, g_b)) + p.atmospheric_pressure

    def reset(self, q0: Any, t: float = 0.0) -> None:
        p = self.params
        n = len(self.names)
        q = initial_positions(q0, p.q_min, p.q_max, self.names)
        pressures = self.holding_pressures(q)
        worst = int(np.argmax(pressures))
        if pressures[worst] > p.port_relief:
            raise PlantError(f'initial positions: actuator {self.names[worst % n]} needs {pressures[worst]:.4g} Pa '
                             f'to hold the load, above the port relief {p.port_relief:.4g} Pa')
        self._t = float(t)
        self._steps = 0
        self._t0 = float(t)
        self._q = q
        self._qd = np.zeros(n)
        self._p = pressures
        self._x = np.zeros(n)
        self._supply = p.supply_pressure
        self._load = actuator_force(p, pressures)      # the drives' load estimate (low-pass of F)
        self._z = np.zeros(n)                          # the position integral (position_integral)
        self._mode = None                              # None hold, 'effort', 'own' (no effort: own load)
        self._last_effort = None                       # (time, effort) of the last new feedforward
        self._qdd_ff = None                            # (time, filtered qdd_cmd) of the spool-lag feedforward
        self._since_refresh = 0                        # steps since the mechanics (M^-1, bias) were refreshed
        self._locked_key = None
        self._bias = None
        self._bias_step = None

    @property
    def time(self) -> float:
        return self._t

    def advance(self, command: DriveCommand | None, duration: float) -> float:
        if not duration > 0.0:
            return 0.0
        n = math.floor(duration / self.params.dt + 1e-9)
        if n == 0:
            return 0.0
        self._integrate(self._target(command), n)
        self._steps += n
        self._t = self._t0 + self._steps * self.params.dt
        return n * self.params.dt

    def _target(self, command: DriveCommand | None):
        """(q_cmd clamped into the stops, qd_cmd, qdd_cmd, effort or None), or None (valves close)."""
        p = self.params
        status = check_command(command, p.q_min, p.q_max)
        if status in (CommandStatus.NONE, CommandStatus.WRONG_SHAPE, CommandStatus.NON_FINITE):
            self._qdd_ff = None                        # holding: no acceleration fed forward
            return None
        q = np.asarray(command.q, dtype=float)
        qd = np.asarray(command.qd, dtype=float)
        qdd = np.asarray(command.qdd, dtype=float)
        q_cmd = np.minimum(np.maximum(q, p.q_min), p.q_max)
        if status is CommandStatus.CLAMPED:
            clamped = q_cmd != q
            qd = np.where(clamped, 0.0, qd)
            qdd = np.where(clamped, 0.0, qdd)
        # the spool-lag feedforward tau qdd through the drive's first-order filter (from 0 after a hold):
        # the command's acceleration carries the controller's feedback, which the lead of tau qdd would
        # pass to the valve at the hydraulic modes (docs/drives.md)
        last_t, last = self._qdd_ff if self._qdd_ff is not None else (self._t, np.zeros_like(qdd))
        qdd = lowpass_step(last, qdd, self._t - last_t, p.accel_feedforward_time)
        self._qdd_ff = (self._t, qdd)
        if command.effort is None:
            self._last_effort = None
            return (q_cmd, qd, qdd, 0.0), None
        effort = np.asarray(command.effort, dtype=float)
        # compressibility feedforward: the oil column shortens by dF/k_h when the force rises by dF
        comp = 0.0
        last = self._last_effort
        if last is not None and self._t > last[0] and not np.array_equal(effort, last[1]):
            comp = (effort - last[1]) / ((self._t - last[0]) * hydraulic_stiffness(p, self._q))
        if last is None or not np.array_equal(effort, last[1]):
            self._last_effort = (self._t, effort)
        # the force reference: the rigid-body feedforward plus the drive's own friction at the commanded
        # velocity (each drive knows its seals; without it the force loop fights the friction and the
        # position loop settles at e = k_f F_f / k_p: 2.8 mrad on beta6)
        return (q_cmd, qd, qdd, comp), effort + friction_force(p, qd)

    def _integrate(self, target, n: int) -> None:
        """n steps of the scheme of the module doc with the constants of :class:`_Kernel` (one
        array expression per quantity over the 12 actuators / 24 chambers, no Python loop over them;
        hot constants bound to locals)."""
        p, kn, dyn = self.params, self._kernel, self.dynamics
        h = p.dt
        q, qd, pr, x, load = self._q, self._qd, self._p, self._x, self._load
        supply = self._supply
        speed = self.speed_factors()
        locked = None if speed is None or (speed > 0.0).all() else speed == 0.0
        o_gain = kn.o_gain if speed is None else kn.o_gain * np.concatenate((speed, speed))
        alpha = self._alpha
        kf = self.kf
        refresh = p.mechanics_refresh
        mode = None if target is None else ('own' if target[1] is None else 'effort')
        kp = position_gain(p, mode != 'own')
        if mode != self._mode:                         # hold or a change of the force reference: reset
            self._z, self._mode = np.zeros(len(q)), mode
        z, ki_h, z_max, v_corr = self._z, p.dt * p.ki, self.z_max, self.v_corr
        # the load estimate follows F while holding or with an effort; without one it is frozen (the
        # force reference of that mode) and the position integral supplies the change of the load
        load_gain = 0.0 if mode == 'own' else refresh * h / LOAD_ESTIMATE_TIME   # updated at the refresh
        if target is not None:
            (q_cmd, qd_cmd, qdd_cmd, comp), ref = target
            # w = w0 + clip(kp (q_cmd - q) + z) - kd qd - kf F (drive_control with the command's constant
            # part folded)
            w0 = qd_cmd + p.spool_tau * qdd_cmd + comp + p.kd * qd_cmd
            if ref is not None:
                w0 = w0 + kf * ref
        f_of_p, f_0, dv, v_const, beta, motor = kn.f_of_p, kn.f_0, kn.dv, kn.v_const, kn.beta, kn.motor
        kd = p.kd if kn.kd_any else None
        cd, one_m_cd, inv_us = kn.cd, kn.one_m_cd, kn.inv_us
        aa, ab, c_ext, c_ret, floor, k_speed = kn.aa, kn.ab, kn.c_ext, kn.c_ret, kn.floor, kn.k_speed
        deadband24, leak, leak_slope, beta_h = kn.deadband24, kn.leak, kn.leak_slope, kn.beta_h
        p_atm, p_tank, dl, p_relief = p.atmospheric_pressure, p.tank_pressure, p.laminar_dp, p.port_relief
        ones = kn.ones
        x24 = np.empty(2 * len(q))
        nq = len(q)
        v = v_const + dv @ q
        key = None if locked is None else locked.tobytes()
        if key != self._locked_key:                    # a jam injected or cleared: refresh now
            self._since_refresh, self._locked_key = 0, key
        for _ in range(n):
            force = f_of_p @ pr + f_0
            k = self._since_refresh % refresh
            if k == 0:
                previous = self._bias
                self._minv, self._bias = dyn.linearised(q, qd, locked)
                # the bias forces between refreshes: linear in time from the last two refreshes
                self._bias_step = None if previous is None or self._since_refresh == 0 else \
                    (self._bias - previous) / refresh
                self._near_stop = bool(np.any(np.abs(q - kn.stop_mid) > kn.stop_free - (2.0 * refresh * h) *
                                              (np.abs(qd) + 0.1)))
                load += load_gain * (force - load)
            minv = self._minv
            bias = self._bias if k == 0 or self._bias_step is None else self._bias + k * self._bias_step
            self._since_refresh += 1
            if target is None:
                u = 0.0
            else:
                e = q_cmd - q
                c = kp * e + z
                clamped = np.abs(c) > v_corr
                np.minimum(np.maximum(c, -v_corr, out=c), v_corr, out=c)
                w = w0 + c - kf * (force if ref is not None else force - load)
                if kd is not None:
                    w -= kd * qd
                # u = w / v_max(F) (full_opening_speed), then the deadband compensation
                g_s = supply - p_atm
                drive = np.where(w > 0.0, aa * g_s + c_ext - force, ab * g_s + c_ret + force)
                u = w / (k_speed * np.sqrt(np.maximum(drive, floor * g_s)))
                np.minimum(np.maximum(u, -ones, out=u), ones, out=u)
                if cd is not None:
                    us = u * inv_us
                    np.minimum(np.maximum(us, -ones, out=us), ones, out=us)
                    u *= one_m_cd
                    u += cd * us
                    np.minimum(np.maximum(u, -ones, out=u), ones, out=u)
                # position_integral: conditional integration (frozen while saturated or the correction
                # clamped towards e), clamp
                z = z + ki_h * e * (((np.abs(u) < 1.0) & ~clamped) | (u * e <= 0.0))
                np.minimum(np.maximum(z, -z_max, out=z), z_max, out=z)
            x = u + (x - u) * alpha
            total = force - friction_force(p, qd) if p.friction else force
            if self._near_stop:
                total = total + stop_force(p, q, qd)
            qd = qd + h * (minv @ (total - bias))
            if locked is not None:
                qd[locked] = 0.0
            dq = h * qd
            q = q + dq
            v_new = v_const + dv @ q
            pr = pr + beta * np.log(v / v_new) + (motor @ dq) / v_new
            v = v_new
            # chamber flows (chamber_flows): the valve edges over the 24 chambers with x24 = [x; -x]
            x24[:nq] = x
            np.negative(x, out=x24[nq:])
            o24 = np.maximum(np.abs(x24) - deadband24, 0.0)
            o24 *= o_gain
            to_supply = (x24 > 0.0) * 1.0
            dp = (p_tank + (supply - p_tank) * to_supply) - pr
            a = np.abs(dp)
            r = np.sqrt(np.maximum(a, dl))
            f = np.copysign(r, dp)
            df = 0.5 / r
            inside = a < dl
            if inside.any():
                x2 = (dp * dp) * kn.inv_dl2
                f = np.where(inside, dp * kn.sl * (1.25 - 0.25 * x2), f)
                df = np.where(inside, kn.sl * (1.25 - 0.75 * x2), df)
            q_valve = o24 * f
            odf = o24 * df
            flow = q_valve + leak @ pr
            slope = leak_slope - odf
            if pr.max() > p_relief or pr.min() < p_tank:
                over = pr - p_relief
                under = p_tank - pr
                flow = flow - p.k_relief * np.maximum(over, 0.0) + p.k_anticav * np.maximum(under, 0.0)
                slope = slope - p.k_relief * (over > 0.0) - p.k_anticav * (under > 0.0)
            c = beta_h / v
            pr = pr + c * flow / (1.0 - c * slope)
            drawn = float(q_valve @ to_supply)
            d_drawn = float(odf @ to_supply)
            # supply line: pressure-compensated pump, system relief, the valves' draw (linearly implicit)
            pump = p.pump_flow * min(max((p.supply_pressure - supply) / p.compensator_band, 0.0), 1.0)
            d_pump = -kn.pump_slope if 0.0 < pump < p.pump_flow else 0.0
            over_s = supply - p.system_relief
            q_s = pump - drawn - (kn.k_sr * over_s if over_s > 0.0 else 0.0)
            dq_s = d_pump - d_drawn - (kn.k_sr if over_s > 0.0 else 0.0)
            supply = supply + kn.cs * q_s / (1.0 - kn.cs * dq_s)
        self._q, self._qd, self._p, self._x, self._supply, self._load, self._z = q, qd, pr, x, supply, load, z

    def measure(self) -> PlantMeasurement:
        offset = self.sensor_offsets()
        n = len(self.names)
        q = self._q.copy() if offset is None else self._q + offset
        return PlantMeasurement(t=self._t, q=q, qd=self._qd.copy(), effort=actuator_force(self.params, self._p),
                                pressures=np.stack((self._p[:n], self._p[n:]), axis=1))

    @property
    def supply_pressure(self) -> float:
        """Pressure of the supply line [Pa abs]."""
        return self._supply

    @property
    def spools(self) -> np.ndarray:
        """Spool positions (12,) [-]."""
        return self._x.copy()
