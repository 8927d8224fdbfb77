"""The ``kinematic`` plant: the 12 electro-hydraulic drives as massless velocity sources (Fig. 9, last block).

Every actuator ``i`` (``JOINT_NAMES`` order, eq. 1) is a proportional valve
with a first-order spool and an integrating actuator (cylinder or hydraulic
motor), closed by a decentralised position controller:

.. math::

    u &= \\operatorname{clip}\\Big(\\frac{\\dot q_{ff} + \\tau \\ddot q_{ff}
          + k_p (q_{cmd} - q)}{v_{sat}}, -1, 1\\Big)    &\\text{(spool command)}\\\\
    \\tau \\dot x &= u - x                              &\\text{(spool lag, } x \\in [-1, 1])\\\\
    \\dot q &= v_{sat}\\, \\phi(x) + v_{leak}            &\\text{(flow, saturates at } v_{sat})\\\\
    \\phi(x) &= \\operatorname{sign}(x) \\frac{\\max(|x| - d, 0)}{1 - d}
                                                        &\\text{(deadband } d)

and, in the valve amplifier, a calibrated deadband compensation of a fraction
``c`` of the deadband (``c = 0``: none), linear through zero inside
``|u| < u_s = DEADBAND_SMOOTHING * d`` so that it does not chatter:

.. math::

    u_c = \\operatorname{clip}\\big((1 - c d)\\,u + c d\\,\\operatorname{clip}(u / u_s, -1, 1), -1, 1\\big)

(``c = 1`` inverts the deadband exactly for ``|u| >= u_s``: ``phi(u_c) = u``), and
with end stops at ``[q_min, q_max]`` (position clamped, velocity zeroed while
pushing into the stop; moving away is free). The term ``tau * qdd_ff``
feeds the acceleration forward through the valve lag: in the linear region
the tracking error ``e = q_cmd - q`` then obeys
``tau e'' + e' + kp e = 0`` (no steady lag on ramps or parabolas).

Units: position [m] (s1..s6) or [rad] (beta1..beta6), velocity per second,
``tau`` [s], ``kp`` [1/s], deadband and spool normalised [-].

Load holding: with no valid command (``command=None``, a non-finite command,
a timeout or a stop decided by the caller) the spool command is 0 and the
spool closes **with its own dynamics** (time constant ``tau``): the actuator
coasts at most ``|qd0| * tau`` and then holds (plus the documented leakage
drift ``v_leak``, default 0).

Integration: fixed step ``dt`` (default 1 ms), exact for the spool lag with a
zero-order-hold command (``x+ = u + (x - u) a``, ``a = exp(-dt/tau)``); the
position uses the flow of the step-mean spool position
``xbar = u + (x - u) tau (1 - a) / dt``, exact in the linear region and
outside it except in the one step that crosses a deadband edge. Everything
is vectorised over the 12 actuators.
"""
from __future__ import annotations

import math
import os
import pathlib
from collections.abc import Mapping
from dataclasses import dataclass, field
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
from boom_core.robot.model import JOINT_NAMES, BoomModel, ModelError, default_config_dir, load_model, read_config_yaml

#: per-actuator fields of config/drives.yaml and their units
DRIVE_FIELDS = {'tau': 's', 'deadband': '-', 'v_sat': 'm/s or rad/s', 'kp': '1/s',
                'leak': 'm/s or rad/s'}
DEFAULT_DT = 1e-3
#: width of the linear zone of the deadband compensation, as a fraction of the deadband
DEADBAND_SMOOTHING = 0.1


class DriveConfigError(ModelError):
    """Invalid drive parameters; the message names the field and the value."""


def _frozen(values: Any) -> np.ndarray:
    arr = np.array(values, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class DriveParams:
    """Per-actuator drive parameters, arrays of shape (12,) in eq. 1 order.

    ``tau`` [s] spool time constant, ``deadband`` [-] in ``[0, 1)``,
    ``v_sat`` [m/s | rad/s] saturated speed (full spool), ``kp`` [1/s]
    position gain, ``leak`` [m/s | rad/s] constant drift, ``q_min``/``q_max``
    end stops, ``dt`` [s] integration step, ``accel_feedforward`` enables
    the ``tau * qdd_ff`` term, ``deadband_compensation`` [-] in ``[0, 1]`` the
    compensated fraction of the deadband. ``alpha = exp(-dt/tau)`` and
    ``mean_weight = tau (1 - alpha) / dt`` are derived.
    """

    tau: np.ndarray
    deadband: np.ndarray
    v_sat: np.ndarray
    kp: np.ndarray
    leak: np.ndarray
    q_min: np.ndarray
    q_max: np.ndarray
    dt: float = DEFAULT_DT
    accel_feedforward: bool = True
    deadband_compensation: float = 0.0
    names: tuple[str, ...] = JOINT_NAMES
    alpha: np.ndarray = field(init=False, repr=False)
    mean_weight: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n = len(self.names)
        for name in ('tau', 'deadband', 'v_sat', 'kp', 'leak', 'q_min', 'q_max'):
            arr = _frozen(getattr(self, name))
            if arr.shape != (n,):
                raise DriveConfigError(f'{name}: expected shape ({n},), got {arr.shape}')
            bad = ~np.isfinite(arr)
            if bad.any():
                i = int(np.argmax(bad))
                raise DriveConfigError(f'actuators.{self.names[i]}.{name}: must be finite, got {float(arr[i])!r}')
            object.__setattr__(self, name, arr)
        _require(self, 'tau', self.tau > 0.0, 'must be > 0')
        _require(self, 'v_sat', self.v_sat > 0.0, 'must be > 0')
        _require(self, 'kp', self.kp > 0.0, 'must be > 0')
        _require(self, 'deadband', (self.deadband >= 0.0) & (self.deadband < 1.0), 'must be in [0, 1)')
        _require(self, 'q_max', self.q_max > self.q_min, 'must be > q_min')
        dt = float(self.dt)
        if not math.isfinite(dt) or dt <= 0.0:
            raise DriveConfigError(f'integration_step: must be finite and > 0, got {self.dt!r} s')
        if dt > float(self.tau.min()):
            raise DriveConfigError(f'integration_step: {dt!r} s exceeds the smallest tau '
                                   f'{float(self.tau.min())!r} s')
        object.__setattr__(self, 'dt', dt)
        comp = float(self.deadband_compensation)
        if not (math.isfinite(comp) and 0.0 <= comp <= 1.0):
            raise DriveConfigError(f'deadband_compensation: must be in [0, 1], got {self.deadband_compensation!r}')
        object.__setattr__(self, 'deadband_compensation', comp)
        alpha = np.exp(-dt / self.tau)
        object.__setattr__(self, 'alpha', _frozen(alpha))
        object.__setattr__(self, 'mean_weight', _frozen(self.tau * (1.0 - alpha) / dt))


def _require(p: DriveParams, name: str, ok: np.ndarray, what: str) -> None:
    if not np.all(ok):
        i = int(np.argmin(ok))
        raise DriveConfigError(f'actuators.{p.names[i]}.{name}: {what}, got {float(getattr(p, name)[i])!r}')


@dataclass(frozen=True)
class DriveState:
    """Simulation state: time ``t`` [s], positions ``q`` and velocities ``qd``
    (12,) [m | rad, per s], normalised spool positions ``spool`` (12,) [-]."""

    t: float
    q: np.ndarray
    qd: np.ndarray
    spool: np.ndarray


def initial_state(params: DriveParams, q0: Any, t: float = 0.0) -> DriveState:
    """A resting state at ``q0`` (12,); raises :class:`DriveConfigError` when
    ``q0`` has the wrong shape, is non-finite or lies outside the end stops."""
    q = initial_positions(q0, params.q_min, params.q_max, params.names, DriveConfigError)
    n = len(params.names)
    return DriveState(t=float(t), q=_frozen(q), qd=_frozen(np.zeros(n)), spool=_frozen(np.zeros(n)))


def feedforward(command: DriveCommand | None, params: DriveParams) -> tuple[np.ndarray, np.ndarray] | None:
    """The usable part of ``command``: ``(q_cmd, ff)`` or None (valves close).

    ``q_cmd`` is clamped to ``[q_min, q_max]``; ``ff = qd + tau * qdd``
    [per s] (``tau * qdd`` only with ``accel_feedforward``), zeroed on clamped
    actuators so that a clamped set point is a plain hold at the stop.
    """
    status = check_command(command, params.q_min, params.q_max)
    if status in (CommandStatus.NONE, CommandStatus.WRONG_SHAPE, CommandStatus.NON_FINITE):
        return None
    q = np.asarray(command.q, dtype=float)
    ff = np.asarray(command.qd, dtype=float)
    if params.accel_feedforward:
        ff = ff + params.tau * np.asarray(command.qdd, dtype=float)
    q_cmd = np.maximum(np.minimum(q, params.q_max), params.q_min)
    if status is CommandStatus.CLAMPED:
        ff = np.where(q_cmd != q, 0.0, ff)
    return q_cmd, ff


def compensate_deadband(u: np.ndarray, params: DriveParams) -> np.ndarray:
    """Valve amplifier: :math:`u_c = clip((1 - c d) u + c d\\,clip(u/u_s, -1, 1), -1, 1)` (module doc)."""
    cd = params.deadband_compensation * params.deadband
    if not cd.any():
        return u
    u_s = np.maximum(DEADBAND_SMOOTHING * params.deadband, 1e-12)
    return np.clip((1.0 - cd) * u + cd * np.clip(u / u_s, -1.0, 1.0), -1.0, 1.0)


def flow(x: np.ndarray, deadband: np.ndarray) -> np.ndarray:
    """Normalised flow ``phi(x) = sign(x) max(|x| - d, 0) / (1 - d)`` [-]."""
    return np.copysign(np.maximum(np.abs(x) - deadband, 0.0), x) / (1.0 - deadband)


def actuator_velocity(q: np.ndarray, spool: np.ndarray, params: DriveParams,
                      speed: np.ndarray | None = None) -> np.ndarray:
    """``qd = f (v_sat phi(x) + v_leak)``, zeroed where it pushes into an end stop; ``speed`` the
    per-actuator factor f of injected faults (None: 1)."""
    qd = params.v_sat * flow(spool, params.deadband) + params.leak
    if speed is not None:
        qd = qd * speed
    blocked = ((q >= params.q_max) & (qd > 0.0)) | ((q <= params.q_min) & (qd < 0.0))
    return np.where(blocked, 0.0, qd)


def _substeps(q: np.ndarray, x: np.ndarray, target: tuple[np.ndarray, np.ndarray] | None,
              params: DriveParams, n: int, dt: float, alpha: np.ndarray, weight: np.ndarray,
              speed: np.ndarray | None = None) -> None:
    """``n`` integration steps of length ``dt``, in place on ``q`` and ``x``; ``speed`` scales the
    actuator speed per actuator (fault injection; None: unscaled)."""
    db = params.deadband
    has_db = bool((db > 0.0).any())
    inv_vsat = 1.0 / params.v_sat
    gain = params.kp * inv_vsat
    flow_gain = dt * params.v_sat / (1.0 - db)
    drift = dt * params.leak
    if speed is not None:
        flow_gain = flow_gain * speed
        drift = drift * speed
    has_leak = bool(drift.any())
    u = np.zeros_like(q)
    if target is not None:
        q_cmd, ff = target
        bias = ff * inv_vsat + gain * q_cmd   # u = bias - gain q
    dx = np.empty_like(q)
    xbar = np.empty_like(q)
    # deadband compensation (compensate_deadband, in place): u_c = (1 - cd) u + cd clip(u / u_s, -1, 1);
    # |u| <= 1 gives |u_c| <= 1, so no second clip
    cd = params.deadband_compensation * db
    comp = target is not None and bool(cd.any())
    if comp:
        keep = 1.0 - cd
        inv_us = 1.0 / np.maximum(DEADBAND_SMOOTHING * db, 1e-12)
        ramp = np.empty_like(q)
    for _ in range(n):
        if target is not None:
            np.multiply(gain, q, out=u)
            np.subtract(bias, u, out=u)
            np.minimum(u, 1.0, out=u)
            np.maximum(u, -1.0, out=u)
            if comp:
                np.multiply(u, inv_us, out=ramp)
                np.minimum(ramp, 1.0, out=ramp)
                np.maximum(ramp, -1.0, out=ramp)
                ramp *= cd
                u *= keep
                u += ramp
        np.subtract(x, u, out=dx)
        np.multiply(dx, weight, out=xbar)
        xbar += u
        np.multiply(dx, alpha, out=x)
        x += u
        if has_db:
            np.abs(xbar, out=dx)
            dx -= db
            np.maximum(dx, 0.0, out=dx)
            np.copysign(dx, xbar, out=xbar)
        xbar *= flow_gain
        q += xbar
        if has_leak:
            q += drift
        np.minimum(q, params.q_max, out=q)
        np.maximum(q, params.q_min, out=q)


def step(state: DriveState, command: DriveCommand | None, params: DriveParams,
         dt: float | None = None) -> DriveState:
    """One integration step of length ``dt`` (default ``params.dt``) [s].

    A command that is None, mis-shaped or non-finite closes the valves; it is
    never integrated. Returns the new :class:`DriveState`.
    """
    h = params.dt if dt is None else float(dt)
    if not math.isfinite(h) or h <= 0.0:
        raise ValueError(f'step: dt must be finite and > 0, got {dt!r}')
    alpha = np.exp(-h / params.tau)
    return _integrate(state, command, params, 1, h, alpha, params.tau * (1.0 - alpha) / h)


def advance(state: DriveState, command: DriveCommand | None, params: DriveParams,
            duration: float, speed: np.ndarray | None = None) -> DriveState:
    """Hold ``command`` for ``floor(duration / dt)`` fixed steps of ``params.dt``.

    The remainder is not integrated (``state.t`` advances by whole steps
    only), so a caller advancing to a clock time keeps the 1 kHz grid
    regardless of its own rate. ``duration <= 0`` or NaN returns ``state``.
    """
    if not duration > 0.0:
        return state
    n = math.floor(duration / params.dt + 1e-9)
    if n == 0:
        return state
    return _integrate(state, command, params, n, params.dt, params.alpha, params.mean_weight, speed)


def _integrate(state: DriveState, command: DriveCommand | None, params: DriveParams,
               n: int, dt: float, alpha: np.ndarray, weight: np.ndarray,
               speed: np.ndarray | None = None) -> DriveState:
    q = np.array(state.q, dtype=float)
    x = np.array(state.spool, dtype=float)
    _substeps(q, x, feedforward(command, params), params, n, dt, alpha, weight, speed)
    qd = actuator_velocity(q, x, params, speed)
    return DriveState(t=state.t + n * dt, q=_frozen(q), qd=_frozen(qd), spool=_frozen(x))


# ---------------------------------------------------------------- config

def _number(mapping: Mapping, key: str, where: str) -> float:
    if key not in mapping:
        raise DriveConfigError(f'{where}.{key}: missing')
    value = mapping[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise DriveConfigError(f'{where}.{key}: expected a number, got {value!r}')
    value = float(value)
    if not math.isfinite(value):
        raise DriveConfigError(f'{where}.{key}: must be finite, got {value!r}')
    return value


def drive_params_from_dict(cfg: Any, model: BoomModel, source: str = 'drives') -> DriveParams:
    """Validate a drives mapping (layout of ``config/drives.yaml``).

    Every actuator of ``JOINT_NAMES`` needs ``tau, deadband, v_sat, kp``
    (``leak`` optional, default 0); ``v_sat`` must be at least the model's
    velocity limit ``qd_max``. Raises :class:`DriveConfigError`.
    """
    if not isinstance(cfg, Mapping):
        raise DriveConfigError(f'{source}: expected a mapping, got {cfg!r}')
    dt = _number(cfg, 'integration_step', source) if 'integration_step' in cfg else DEFAULT_DT
    accel_ff = cfg.get('accel_feedforward', True)
    if not isinstance(accel_ff, bool):
        raise DriveConfigError(f'{source}.accel_feedforward: expected a bool, got {accel_ff!r}')
    comp = _number(cfg, 'deadband_compensation', source) if 'deadband_compensation' in cfg else 0.0
    acts = cfg.get('actuators')
    if not isinstance(acts, Mapping):
        raise DriveConfigError(f'{source}.actuators: expected a mapping, got {acts!r}')
    unknown = sorted(set(acts) - set(JOINT_NAMES))
    if unknown:
        raise DriveConfigError(f'{source}.actuators: unknown actuator(s) {unknown}; valid: {list(JOINT_NAMES)}')
    values = {k: [] for k in DRIVE_FIELDS}
    for i, name in enumerate(JOINT_NAMES):
        where = f'{source}.actuators.{name}'
        if name not in acts:
            raise DriveConfigError(f'{where}: missing')
        row = acts[name]
        if not isinstance(row, Mapping):
            raise DriveConfigError(f'{where}: expected a mapping, got {row!r}')
        extra = sorted(set(row) - set(DRIVE_FIELDS))
        if extra:
            raise DriveConfigError(f'{where}: unknown field(s) {extra}; valid: {list(DRIVE_FIELDS)}')
        for key in DRIVE_FIELDS:
            values[key].append(_number(row, key, where) if key != 'leak' or key in row else 0.0)
        if values['v_sat'][-1] < model.qd_max[i]:
            raise DriveConfigError(f'{where}.v_sat: {values["v_sat"][-1]!r} is below the velocity limit '
                                   f'{float(model.qd_max[i])!r} of the robot description')
    try:
        return DriveParams(q_min=model.q_min, q_max=model.q_max, dt=dt, accel_feedforward=accel_ff,
                           deadband_compensation=comp, **{k: np.array(v) for k, v in values.items()})
    except DriveConfigError as exc:
        raise DriveConfigError(f'{source}.{exc}') from exc


def load_drive_params(path: str | os.PathLike | None = None, model: BoomModel | None = None) -> DriveParams:
    """Load and validate ``config/drives.yaml`` (default) against ``model``
    (default :func:`boom_core.robot.model.load_model`)."""
    path = pathlib.Path(path) if path is not None else default_config_dir() / 'drives.yaml'
    model = model if model is not None else load_model()
    cfg = read_config_yaml(path, 'drive parameters', DriveConfigError)
    return drive_params_from_dict(cfg, model, source=str(path))


# ---------------------------------------------------------------- plant

class KinematicPlant(Plant):
    """The velocity-source drives of this module behind the :class:`~boom_core.plant.base.Plant`
    interface (no masses, forces or pressures: ``effort`` and ``pressures`` are None)."""

    kind = 'kinematic'

    def __init__(self, params: DriveParams, q0: Any, t: float = 0.0):
        super().__init__()
        self.params = params
        self.reset(q0, t)

    @classmethod
    def from_config(cls, model: BoomModel, q0: Any, drives_file: str | os.PathLike | None = None,
                    t: float = 0.0) -> KinematicPlant:
        """The plant of ``config/drives.yaml`` (or ``drives_file``) for ``model``, at rest at ``q0``."""
        return cls(load_drive_params(drives_file, model), q0, t)

    @property
    def dt(self) -> float:
        return self.params.dt

    @property
    def state(self) -> DriveState:
        """The simulation state (positions, velocities, spools), without sensor offsets."""
        return self._state

    def reset(self, q0: Any, t: float = 0.0) -> None:
        try:
            self._state = initial_state(self.params, q0, t)
        except DriveConfigError as exc:
            raise PlantError(str(exc)) from exc

    def advance(self, command: DriveCommand | None, duration: float) -> float:
        t0 = self._state.t
        self._state = advance(self._state, command, self.params, duration, self.speed_factors())
        return self._state.t - t0

    def measure(self) -> PlantMeasurement:
        s = self._state
        offset = self.sensor_offsets()
        return PlantMeasurement(t=s.t, q=s.q if offset is None else s.q + offset, qd=s.qd)
