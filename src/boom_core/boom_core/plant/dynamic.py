"""The ``dynamic`` plant: the boom's rigid-body dynamics on 12 electro-hydraulic actuators (Fig. 9, last blocks).

State: positions q and velocities qd (12,) [m | rad, per s], chamber pressures (24,) [Pa abs],
spool positions x (12,) [-], supply-line pressure [Pa abs], the drives' load estimate (12,).
Equations: :mod:`boom_core.plant.hydraulics` (chambers, valves, drive control) and
:mod:`boom_core.robot.dynamics` (ABA in actuator coordinates, payload).

One fixed step h (``integration_step``, 1 ms), command held (zero-order hold):

1. drive control at the state of the step's start: spool command u (:func:`drive_control`);
2. spool, exact first order: :math:`x^+ = u + (x - u)e^{-h/\\tau}`;
3. mechanics, semi-implicit (symplectic) Euler: :math:`\\ddot q = ABA(q, \\dot q, F - F_f + F_s)`,
   :math:`\\dot q^+ = \\dot q + h\\ddot q`, :math:`q^+ = q + h\\dot q^+` (a jammed actuator: constrained
   dynamics with :math:`\\dot q_i = 0`);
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
    chamber_flows,
    chamber_volumes,
    compression,
    force_gain,
    full_opening_speed,
    hydraulic_stiffness,
    load_hydraulic_params,
)
from boom_core.plant.kinematic import compensate_deadband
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


def drive_control(p: HydraulicParams, kf: np.ndarray, q: np.ndarray, qd: np.ndarray, force: np.ndarray,
                  target: tuple, force_ref: np.ndarray, supply: float) -> np.ndarray:
    r"""Spool command u (12,) in [-1, 1] of the decentralised force controllers (hydraulics module doc):
    :math:`w = \\dot q_{cmd} + \\tau\\ddot q_{cmd} + k_p e + k_d\\dot e + k_f (F_{ff} - F)`,
    :math:`u = w / v_{max}(F)`, then the valve amplifier's deadband compensation.
    ``target`` = (q_cmd, qd_cmd, qdd_cmd, w_c) (12,) each with :math:`w_c = \dot F_{ff} / k_h` the flow that
    compresses the oil to the changing feedforward force; ``force_ref`` the feedforward force (12,)."""
    q_cmd, qd_cmd, qdd_cmd, comp = target
    w = qd_cmd + p.spool_tau * qdd_cmd + comp + p.kp * (q_cmd - q) + p.kd * (qd_cmd - qd) + kf * (force_ref - force)
    u = np.clip(w / full_opening_speed(p, force, w > 0.0, supply), -1.0, 1.0)
    return compensate_deadband(u, p)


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
        # the stability check on the lightest boom (no payload)
        self.dynamics.set_payload(Payload(0.0, model.tcp_offset))
        self._check_stability(np.diag(self.dynamics.mass_matrix(model.q_home)))
        self.dynamics.set_payload(payload or model.payload or Payload(0.0, model.tcp_offset))
        self._alpha = np.exp(-params.dt / params.spool_tau)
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
        self._last_effort = None                       # (time, effort) of the last new feedforward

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
            return None
        q = np.asarray(command.q, dtype=float)
        qd = np.asarray(command.qd, dtype=float)
        qdd = np.asarray(command.qdd, dtype=float)
        q_cmd = np.minimum(np.maximum(q, p.q_min), p.q_max)
        if status is CommandStatus.CLAMPED:
            clamped = q_cmd != q
            qd = np.where(clamped, 0.0, qd)
            qdd = np.where(clamped, 0.0, qdd)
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
        return (q_cmd, qd, qdd, comp), effort

    def _integrate(self, target, n: int) -> None:
        p, dyn = self.params, self.dynamics
        h = p.dt
        q, qd, pr, x = self._q, self._qd, self._p, self._x
        supply = self._supply
        speed = self.speed_factors()
        locked = None if speed is None or (speed > 0.0).all() else speed == 0.0
        alpha = self._alpha
        beta_h = p.bulk_modulus * h
        load_gain = h / LOAD_ESTIMATE_TIME
        pump_slope = p.pump_flow / p.compensator_band
        v = chamber_volumes(p, q)
        for _ in range(n):
            force = actuator_force(p, pr)
            self._load += load_gain * (force - self._load)
            if target is None:
                u = 0.0
            else:
                ref = target[1] if target[1] is not None else self._load
                u = drive_control(p, self.kf, q, qd, force, target[0], ref, supply)
            x = u + (x - u) * alpha
            total = force - friction_force(p, qd)
            if p.cushion.any() and ((q > p.q_max - p.cushion).any() or (q < p.q_min + p.cushion).any()):
                total = total + stop_force(p, q, qd)
            state = dyn.joint_state(q, qd)
            if locked is None:
                qdd = dyn.forward(q, qd, total, state)
            else:
                qdd = dyn.forward_locked(q, qd, total, locked, state)
            qd = qd + h * qdd
            if locked is not None:
                qd[locked] = 0.0
            dq = h * qd
            q = q + dq
            v_new = chamber_volumes(p, q)
            pr = pr + compression(p, v, v_new, np.concatenate((dq, dq)))
            v = v_new
            flow, slope, drawn, d_drawn = chamber_flows(p, pr, x, supply, speed)
            c = beta_h / v
            pr = pr + c * flow / (1.0 - c * slope)
            # supply line: pressure-compensated pump, system relief, the valves' draw (linearly implicit)
            pump = p.pump_flow * min(max((p.supply_pressure - supply) / p.compensator_band, 0.0), 1.0)
            d_pump = -pump_slope if 0.0 < pump < p.pump_flow else 0.0
            over = supply - p.system_relief
            k_sr = p.system_relief_flow / p.relief_override
            q_s = pump - drawn - (k_sr * over if over > 0.0 else 0.0)
            dq_s = d_pump - d_drawn - (k_sr if over > 0.0 else 0.0)
            cs = beta_h / p.supply_volume
            supply = supply + cs * q_s / (1.0 - cs * dq_s)
        self._q, self._qd, self._p, self._x, self._supply = q, qd, pr, x, supply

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
