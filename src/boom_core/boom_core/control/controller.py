"""One control step of the boom: TCP setpoint + measured state -> status + drive command (Fig. 9).

Per step (``Controller.step``):

1. validate every input (shapes, finiteness, rotation); bad input -> ``INVALID_INPUT``,
   missing input -> ``STALE_INPUT``, both answered with a joint-space brake (below);
2. penetration (proximity flag or clearance <= ``collision_distance``) -> ``HALT_FOR_COLLISION``, brake;
3. kinematics at the measured (q, qd): :math:`J_{tcp}`, :math:`\\dot J\\dot q`, sensor Jacobians :math:`J_i`;
4. task acceleration (PD on the TCP, world frame) on the time-scaled reference

   .. math::

       \\ddot w_{cmd} = s^2\\ddot w + \\dot s\\,\\dot w + s K_p e + K_d (s\\,\\dot w - \\dot w_{meas}),\\quad
       e = [p_{des} - p;\\ \\log(R_{des}R^T)],\\quad \\dot w_{meas} = J\\dot q,

   with :math:`(w, \\dot w, \\ddot w)` the setpoint at the trajectory time :math:`\\tau` and the task
   (time) scale :math:`s = d\\tau/dt` in [0, 1]: the callers advance their trajectory clock by
   ``ControlOutput.task_scale * dt`` (so the reference waits instead of running away), and
   :math:`s^2\\ddot w + \\dot s\\dot w` is then the acceleration of that reference (exact while no joint-limit
   scaling acts: the clock advances by s times the SNS scale, which is not rate-limited; after a brake,
   which stops the clock, the reference speed restarts at s times the setpoint's). s follows the
   target min(obstacle scale, singularity scale) with :math:`|\\dot s| \\le` ``scale_rate`` (during a
   brake, which stops the clock, it decays at that rate: a brief brake resumes at almost full
   speed, a long one ramps up from 0). s = 1 is the plain PD with feed-forward, s = 0
   brakes the TCP (:math:`\\ddot w_{cmd} = -K_d\\dot w_{meas}`);
5. p = P (a_limits + a_damping) + p_ext (:mod:`boom_core.control.redundancy`), eq. 3 solved under the
   joint-limit box by saturation in the nullspace with task scaling;
6. the command is integrated over the period from the *reference* (previous command) state,
   :math:`\\dot q_{cmd} = \\dot q_{ref} + \\ddot q\\,dt`, :math:`q_{cmd} = q_{ref} + \\dot q_{ref} dt + \\ddot q dt^2/2`,
   with a drift correction of the reference towards the measurement (time constant
   ``drift_time``, lead bounded by ``max_lead``). A lagging hydraulic drive then receives a smooth,
   consistent (q, qd, qdd) reference instead of one that restarts at its own lagging position;
   with a perfect drive reference and measurement coincide.

Brake (hold): :math:`\\ddot q = \\mathrm{clip}(-\\dot q_{ref}/dt)` inside the joint-limit box,
integrated the same way: the axes come to rest within their acceleration limits.
Nothing non-finite or outside [q_min, q_max], |qd| <= qd_max, |qdd| <= qdd_max is ever returned.
"""
from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
import pinocchio as pin

from boom_core.robot.kinematics import Kinematics
from boom_core.robot.model import BoomModel
from boom_core.world.proximity import ProximityFlag, SensorDistances
from boom_core.control.redundancy import (
    AccelerationBox,
    kkt_factor,
    LimitPush,
    repulsion_term,
    solve_saturated,
    weighting_diagonal,
)


class ControlStatus(enum.Enum):
    """Outcome of one control step (most safety-relevant condition wins)."""

    OK = 'OK'
    HOLD = 'HOLD'                                    # no setpoint: hold the TCP pose
    TRAJECTORY_DONE = 'TRAJECTORY_DONE'              # set by callers past the trajectory's end
    DECELERATE_NEAR_SINGULARITY = 'DECELERATE_NEAR_SINGULARITY'
    JOINT_LIMIT = 'JOINT_LIMIT'
    DECELERATE_NEAR_OBSTACLE = 'DECELERATE_NEAR_OBSTACLE'
    HALT_FOR_COLLISION = 'HALT_FOR_COLLISION'
    STALE_INPUT = 'STALE_INPUT'
    INVALID_INPUT = 'INVALID_INPUT'


class ControllerConfigError(ValueError):
    """Invalid controller parameters; the message names the field and the value."""


# ------------------------------------------------------------------ parameters

@dataclass(frozen=True)
class ParamSpec:
    """One controller parameter: default, units, inclusive bounds, array length (0 = scalar)."""

    name: str
    default: Any
    units: str
    description: str
    lo: float | None = None
    hi: float | None = None
    length: int = 0


PARAM_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec('kp', [4.0] * 6, '1/s^2', 'TCP PD stiffness per axis [x y z rx ry rz]', 0.0, 1e4, 6),
    ParamSpec('kd', [4.0] * 6, '1/s', 'TCP PD damping per axis [x y z rx ry rz]', 0.0, 1e3, 6),
    ParamSpec('kv', [3.0] * 6, '1/s', 'manual mode: TCP velocity gain per axis', 0.0, 1e3, 6),
    ParamSpec('weight_scale', [1.0] * 12, '-',
              'factor w_i of P_ii = w_i / qdd_max_i^2 per coordinate (eq. 1 order)', 1e-6, 1e6, 12),
    ParamSpec('limit_margin', 0.05, '-', 'joint-limit potential margin, fraction of the range', 1e-3, 0.5),
    ParamSpec('limit_gain', 0.3, '-', 'joint-limit push at the limit, fraction of qdd_max', 0.0, 10.0),
    ParamSpec('nullspace_damping', [2.0] * 12, '1/s', 'self-motion damping D per coordinate (p = -P D qd)',
              0.0, 1e3, 12),
    ParamSpec('repulsion_gain', 0.05, 'm^3 (P-weighted)', 'Khatib gain k_i of eq. 4 (all sensors)', 0.0, 1e6),
    ParamSpec('influence_distance', 2.0, 'm', 'd0 of eq. 4: repulsion acts on clearances below it', 0.01, 100.0),
    ParamSpec('repulsion_min_distance', 0.1, 'm', 'clearance floor of kappa (keeps it finite)', 1e-4, 10.0),
    ParamSpec('slow_distance', 1.5, 'm', 'approaching sensors below this clearance scale the task down',
              0.0, 100.0),
    ParamSpec('stop_distance', 0.4, 'm', 'task scale reaches 0 at this clearance (approaching)', 0.0, 100.0),
    ParamSpec('approach_speed_min', 0.005, 'm/s', 'a sensor counts as approaching when its clearance '
              'decreases faster than this', 0.0, 10.0),
    ParamSpec('collision_distance', 0.0, 'm', 'clearance at or below which the step halts', -10.0, 10.0),
    ParamSpec('use_link_radius', True, '-', 'clearance = sensor distance - radius of its link', None, None),
    ParamSpec('require_sensors', True, '-', 'sensors=None is STALE_INPUT (False: no obstacles known)',
              None, None),
    ParamSpec('scale_rate', 1.0, '1/s', 'largest rate of change of the task (time) scale s; its rate is fed '
              'forward (s^2 a + s_dot v)', 1e-3, 1e3),
    ParamSpec('singular_threshold', 0.2, 'm/s^2 (weighted)',
              'sigma_min(J P^-1/2) below which the task is damped and scaled', 0.0, 100.0),
    ParamSpec('damping_max', 0.1, 'm/s^2 (weighted)', 'largest damping mu of the task at rank loss',
              0.0, 100.0),
    ParamSpec('singular_scale_min', 0.2, '-', 'task scale at rank loss (> 0: never a hard lock)', 0.0, 1.0),
    ParamSpec('brake_fraction', 0.9, '-', 'fraction of qdd_max assumed for braking before a position limit',
              0.05, 1.0),
    ParamSpec('drift_time', 0.1, 's', 'time constant pulling the reference to the measurement', 1e-4, 100.0),
    ParamSpec('max_lead', 0.05, 'm or rad', 'largest |reference - measurement| per coordinate', 1e-4, 10.0),
    ParamSpec('max_iterations', 12, '-', 'saturation-in-the-nullspace iterations', 1, 12),
)
_SPECS = {s.name: s for s in PARAM_SPECS}


def _validated(spec: ParamSpec, value: Any) -> Any:
    where = f'controller.{spec.name}'
    if isinstance(spec.default, bool):
        if not isinstance(value, bool):
            raise ControllerConfigError(f'{where}: expected a bool, got {value!r}')
        return value
    if spec.length:
        arr = np.asarray(value, dtype=float) if _is_numeric_seq(value) else None
        if arr is None or arr.shape != (spec.length,):
            raise ControllerConfigError(f'{where}: expected {spec.length} numbers, got {value!r}')
        vals = arr
    else:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ControllerConfigError(f'{where}: expected a number, got {value!r}')
        vals = np.array([float(value)])
    if not np.all(np.isfinite(vals)):
        raise ControllerConfigError(f'{where}: must be finite, got {value!r}')
    if spec.lo is not None and np.any(vals < spec.lo):
        raise ControllerConfigError(f'{where}: {value!r} is below the minimum {spec.lo!r} {spec.units}')
    if spec.hi is not None and np.any(vals > spec.hi):
        raise ControllerConfigError(f'{where}: {value!r} is above the maximum {spec.hi!r} {spec.units}')
    if spec.length:
        vals.setflags(write=False)
        return vals
    return int(value) if isinstance(spec.default, int) else float(value)


def _default(name: str) -> Any:
    """The validated default of parameter ``name`` (read-only array for per-axis parameters)."""
    return _validated(_SPECS[name], _SPECS[name].default)


def _is_numeric_seq(value: Any) -> bool:
    try:
        seq = list(value)
    except TypeError:
        return False
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in seq)


@dataclass(frozen=True, eq=False)
class ControllerParams:
    """Controller parameters (see ``PARAM_SPECS`` for units, bounds and meaning).

    Arrays are read-only; build with :meth:`from_dict` (validated) or ``ControllerParams()``;
    compare with :meth:`to_dict` (array fields make ``==`` identity).
    """

    kp: np.ndarray = field(default_factory=lambda: _default('kp'))
    kd: np.ndarray = field(default_factory=lambda: _default('kd'))
    kv: np.ndarray = field(default_factory=lambda: _default('kv'))
    weight_scale: np.ndarray = field(default_factory=lambda: _default('weight_scale'))
    limit_margin: float = _SPECS['limit_margin'].default
    limit_gain: float = _SPECS['limit_gain'].default
    nullspace_damping: np.ndarray = field(default_factory=lambda: _default('nullspace_damping'))
    repulsion_gain: float = _SPECS['repulsion_gain'].default
    influence_distance: float = _SPECS['influence_distance'].default
    repulsion_min_distance: float = _SPECS['repulsion_min_distance'].default
    slow_distance: float = _SPECS['slow_distance'].default
    stop_distance: float = _SPECS['stop_distance'].default
    approach_speed_min: float = _SPECS['approach_speed_min'].default
    collision_distance: float = _SPECS['collision_distance'].default
    use_link_radius: bool = _SPECS['use_link_radius'].default
    require_sensors: bool = _SPECS['require_sensors'].default
    scale_rate: float = _SPECS['scale_rate'].default
    singular_threshold: float = _SPECS['singular_threshold'].default
    damping_max: float = _SPECS['damping_max'].default
    singular_scale_min: float = _SPECS['singular_scale_min'].default
    brake_fraction: float = _SPECS['brake_fraction'].default
    drift_time: float = _SPECS['drift_time'].default
    max_lead: float = _SPECS['max_lead'].default
    max_iterations: int = _SPECS['max_iterations'].default

    @classmethod
    def from_dict(cls, mapping: Mapping[str, Any] | None) -> ControllerParams:
        """Validated parameters from a mapping (missing keys take their defaults).

        Raises :class:`ControllerConfigError` naming the key and value (unknown key,
        wrong type or length, non-finite, out of bounds, inconsistent distances).
        """
        mapping = dict(mapping or {})
        unknown = sorted(set(mapping) - set(_SPECS))
        if unknown:
            raise ControllerConfigError(f'controller: unknown parameter(s) {unknown}; known: {sorted(_SPECS)}')
        values = {s.name: _validated(s, mapping.get(s.name, s.default)) for s in PARAM_SPECS}
        if values['stop_distance'] >= values['slow_distance'] and values['slow_distance'] > 0.0:
            raise ControllerConfigError(
                f'controller.stop_distance: {values["stop_distance"]!r} must be below slow_distance '
                f'{values["slow_distance"]!r} m')
        if values['repulsion_min_distance'] >= values['influence_distance']:
            raise ControllerConfigError(
                f'controller.repulsion_min_distance: {values["repulsion_min_distance"]!r} must be below '
                f'influence_distance {values["influence_distance"]!r} m')
        return cls(**values)

    def to_dict(self) -> dict:
        """Plain-Python values (lists for arrays), the inverse of :meth:`from_dict`."""
        return {f.name: (getattr(self, f.name).tolist() if isinstance(getattr(self, f.name), np.ndarray)
                         else getattr(self, f.name)) for f in fields(self)}


# ------------------------------------------------------------------ data

@dataclass(frozen=True)
class TcpSetpoint:
    """Nominal TCP state [w, wd, wdd] in world (Fig. 9): position p (3,) [m], rotation R (3,3)
    world <- tcp, linear velocity v (3,) [m/s] and acceleration a (3,) [m/s^2], angular velocity
    omega (3,) [rad/s] and acceleration omega_dot (3,) [rad/s^2]."""

    p: np.ndarray
    R: np.ndarray
    v: np.ndarray
    a: np.ndarray
    omega: np.ndarray
    omega_dot: np.ndarray

    @classmethod
    def from_sample(cls, sample: tuple) -> TcpSetpoint:
        """From ``TcpTrajectory.sample(t)`` = (p, R, v, a, omega, omega_dot) (no validation here)."""
        p, rot, v, a, omega, omega_dot = sample
        return cls(*(np.asarray(x, dtype=float) for x in (p, rot, v, a, omega, omega_dot)))

    @classmethod
    def at_rest(cls, p: np.ndarray, rot: np.ndarray) -> TcpSetpoint:
        """A stationary setpoint at pose (p, R)."""
        z = np.zeros(3)
        return cls(np.asarray(p, dtype=float), np.asarray(rot, dtype=float), z, z, z, z)


@dataclass(frozen=True)
class ControlOutput:
    """Result of one step: ``status``; drive command ``q_cmd``, ``qd_cmd``, ``qdd_cmd`` (12,) each, finite
    and within the model limits; ``min_distance`` the smallest sensor clearance [m] (None: no sensor
    data); ``task_scale`` in [0, 1] (advance the trajectory clock by task_scale * dt); ``info``
    diagnostics (sigma_min, damping, scales, saturated axes, tracking errors, ...)."""

    status: ControlStatus
    q_cmd: np.ndarray
    qd_cmd: np.ndarray
    qdd_cmd: np.ndarray
    min_distance: float | None
    task_scale: float
    info: dict


def _finite(x: Any, shape: tuple) -> np.ndarray | None:
    """``x`` as a float array of ``shape`` when it has that shape and is finite, else None.

    Finite test: :math:`x \\cdot x` is finite (one BLAS call; an entry above 1e154 counts as non-finite,
    far beyond any physical input)."""
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        return None
    if arr.shape != shape or not math.isfinite(np.vdot(arr, arr)):
        return None
    return arr


def _flags(x: Any, n: int) -> np.ndarray | None:
    """Sensor flags as an int array (n,), or None when not n finite numbers (integer arrays pass as is)."""
    arr = np.asarray(x)
    if arr.dtype.kind in 'iu' and arr.shape == (n,):
        return arr
    arr = _finite(x, (n,))
    return None if arr is None else arr.astype(int)


def _joint_state(q: Any, qd: Any) -> np.ndarray | None:
    """The stacked state :math:`[q; \\dot q]` (24,) when q and qd are 12 finite numbers each, else None
    (finite test as in :func:`_finite`)."""
    if np.shape(q) != (12,) or np.shape(qd) != (12,):
        return None
    try:
        x = np.concatenate((q, qd), dtype=float)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x @ x) else None


def _valid_setpoint(sp: Any) -> np.ndarray | None:
    """The setpoint packed as (p, R row-major, v, omega, a, omega_dot), shape (24,), when it is
    well-formed, finite and R is a rotation (columns orthonormal to 1e-6, det > 0); else None."""
    if not isinstance(sp, TcpSetpoint):
        return None
    p, rot, v, w, a, wd = sp.p, sp.R, sp.v, sp.omega, sp.a, sp.omega_dot
    shape = np.shape
    if not (shape(p) == shape(v) == shape(w) == shape(a) == shape(wd) == (3,) and shape(rot) == (3, 3)):
        return None
    try:
        flat = np.concatenate((p, np.reshape(rot, 9), v, w, a, wd), dtype=float)
    except (TypeError, ValueError):
        return None
    if not math.isfinite(flat @ flat):           # NaN/inf (or an absurd > 1e154 entry, see _finite)
        return None
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = flat[3:12].tolist()
    gram = (r00 * r00 + r10 * r10 + r20 * r20 - 1.0, r01 * r01 + r11 * r11 + r21 * r21 - 1.0,
            r02 * r02 + r12 * r12 + r22 * r22 - 1.0, r00 * r01 + r10 * r11 + r20 * r21,
            r00 * r02 + r10 * r12 + r20 * r22, r01 * r02 + r11 * r12 + r21 * r22)    # R^T R - I
    if max(gram) > 1e-6 or min(gram) < -1e-6:
        return None
    if r00 * (r11 * r22 - r12 * r21) - r01 * (r10 * r22 - r12 * r20) + r02 * (r10 * r21 - r11 * r20) <= 0.0:
        return None
    return flat


# packed setpoint (24,): p, R, then the twist [v; omega] and its rate [a; omega_dot]
_VEL = slice(12, 18)
_ACC = slice(18, 24)
_NO_OBSTACLE = int(ProximityFlag.NO_OBSTACLE_IN_RANGE)
#: smallest accepted control period [s] (below it 1/dt overflows the braking terms)
_DT_MIN = 1e-6
_PENETRATION = int(ProximityFlag.PENETRATION)


def no_obstacles(n_sensors: int, sensing_range: float = 10.0) -> SensorDistances:
    """Sensor data meaning "nothing within range" for every sensor (tests, obstacle-free sims)."""
    return SensorDistances(np.full(n_sensors, float(sensing_range)), np.zeros((n_sensors, 3)),
                           np.full(n_sensors, -1), np.full(n_sensors, int(ProximityFlag.NO_OBSTACLE_IN_RANGE)))


def obstacle_scale(clearance: float, rate: float, slow: float, stop: float, approach_speed: float = 0.0) -> float:
    """Direction-aware task scale of one sensor: :math:`\\mathrm{clip}((c - d_{stop})/(d_{slow} - d_{stop}), 0, 1)`
    where the clearance c [m] is below :math:`d_{slow}` *and* decreasing (:math:`\\dot d = n_i^T J_i \\dot q <`
    ``-approach_speed`` [m/s]); 1 otherwise (moving away, standing, or far)."""
    if slow <= 0.0 or clearance >= slow or rate >= -approach_speed:
        return 1.0
    ramp = (clearance - stop) / (slow - stop)
    return max(ramp, 0.0)


def singularity_scale(sigma_min: float, threshold: float, scale_min: float) -> float:
    """Task scale near rank loss: 1 above the threshold, ramping to ``scale_min`` (> 0) at sigma = 0."""
    if threshold <= 0.0 or sigma_min >= threshold:
        return 1.0
    return scale_min + (1.0 - scale_min) * sigma_min / threshold


def tcp_error(p_des: np.ndarray, rot_des: np.ndarray, p: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """Pose error :math:`e = [p_{des} - p;\\ \\log(R_{des} R^T)]` (world; rotation vector) [m, rad], (6,).

    The log map is pinocchio's ``log3`` (C++, ~0.3 us; tested against
    :func:`boom_core.geometry.orientation.log_so3`).
    """
    return np.concatenate((p_des - p, pin.log3(rot_des @ rot.T)))


# ------------------------------------------------------------------ controller

class Controller:
    """Acceleration-level redundancy-resolved IK (eq. 3-4) with limits and safety states.

    Keeps the reference (last command) state :math:`x_{ref} = [q_{ref}; \\dot q_{ref}]` (24,) between
    steps; :meth:`reset` forgets it.
    """

    def __init__(self, model: BoomModel, params: ControllerParams | None = None,
                 kinematics: Kinematics | None = None):
        self.model = model
        self.kin = kinematics or Kinematics(model)
        self.n_sensors = len(model.sensors)
        radius = dict(zip(model.link_names, model.link_radii))
        self._sensor_radius = np.array([radius[s.link] for s in model.sensors], dtype=float)
        self._lim = (model.q_min, model.q_max, model.qd_max, model.qdd_max)
        self._neg_qd_max, self._neg_qdd_max = -model.qd_max, -model.qdd_max
        #: limits of the stacked state [q; qd]
        self._x_lo = np.concatenate((model.q_min, -model.qd_max))
        self._x_hi = np.concatenate((model.q_max, model.qd_max))
        self.set_params(params or ControllerParams())
        self.reset()

    def set_params(self, params: ControllerParams) -> None:
        """Replace the parameters (takes effect at the next step)."""
        self.params = params
        self._p_diag = weighting_diagonal(self.model.qdd_max, params.weight_scale)
        self._p_inv = 1.0 / self._p_diag
        self._box = AccelerationBox.of(*self._lim, params.brake_fraction)
        self._limit_push = LimitPush.of(self.model.q_min, self.model.q_max, self.model.qdd_max,
                                        params.limit_margin, params.limit_gain)
        self._neg_damping = -params.nullspace_damping          # a_damping = -D qd
        self._radius_list = (self._sensor_radius if params.use_link_radius else np.zeros(self.n_sensors)).tolist()
        #: clearance below which a sensor enters the repulsion or the scaling
        self._reach = max(params.influence_distance, params.slow_distance)
        n = self.n_sensors
        self._obstacle_args = ((params.slow_distance,) * n, (params.stop_distance,) * n,
                               (params.approach_speed_min,) * n)
        #: drift correction lead of the stacked state: max_lead on q, none on qd
        self._lead = np.concatenate((np.full(12, params.max_lead), np.full(12, np.inf)))
        self._interior = None                  # (dt, centre, half width) of interior_test, per dt

    def reset(self) -> None:
        """Forget the reference state and any latched hold pose."""
        self._ref: np.ndarray | None = None           # [q_ref; qd_ref] (24,)
        self._hold_pose: np.ndarray | None = None     # packed stationary setpoint (24,)
        self._dt = 0.002
        self._s = 1.0                                 # task (time) scale of the last step

    # -------------------------------------------------------------- public
    def step(self, t: float, q: np.ndarray | None, qd: np.ndarray | None, setpoint: TcpSetpoint | None,
             sensors: SensorDistances | None, dt: float) -> ControlOutput:
        """One trajectory-tracking step at time t [s] over the period dt [s] (see module doc).

        ``q``/``qd`` None: no fresh measurement (STALE_INPUT, brake); ``setpoint`` None: hold the
        TCP pose latched at the first such step (HOLD); ``sensors`` None: STALE_INPUT unless
        ``require_sensors`` is False. Never raises on bad input.
        """
        return self._run(q, qd, sensors, dt, setpoint=setpoint, manual=False, twist=None)

    def step_velocity(self, t: float, q: np.ndarray | None, qd: np.ndarray | None, twist_cmd: np.ndarray,
                      sensors: SensorDistances | None, dt: float) -> ControlOutput:
        """Manual mode: a TCP twist [v (3) m/s; omega (3) rad/s] (world) replaces the trajectory,
        :math:`\\ddot w_{cmd} = K_v (s\\,\\dot w_{cmd} - \\dot w_{meas})`; the twist is limited to the model's
        tcp_limits (direction kept); nullspace collision avoidance and velocity scaling stay active."""
        return self._run(q, qd, sensors, dt, setpoint=None, manual=True, twist=twist_cmd)

    # -------------------------------------------------------------- internals
    def _run(self, q, qd, sensors, dt, setpoint, manual, twist) -> ControlOutput:
        dt_ok = isinstance(dt, (int, float)) and _DT_MIN <= dt <= 1.0   # also False for NaN
        if dt_ok:
            self._dt = float(dt)
        if q is None or qd is None:
            return self._brake(ControlStatus.STALE_INPUT, {'reason': 'no joint state'})
        x = _joint_state(q, qd)
        if x is None or not dt_ok:
            why = 'dt' if x is not None else 'joint state'
            return self._brake(ControlStatus.INVALID_INPUT, {'reason': f'invalid {why}'})
        self._track_reference(x)
        if sensors is None and self.params.require_sensors:
            return self._brake(ControlStatus.STALE_INPUT, {'reason': 'no sensor data'})
        parsed = None
        if sensors is not None:
            parsed = self._parse_sensors(sensors)
            if parsed is None:
                return self._brake(ControlStatus.INVALID_INPUT, {'reason': 'invalid sensor data'})
            if parsed[3] is not None:
                return self._brake(ControlStatus.HALT_FOR_COLLISION,
                                   {'reason': 'penetration', 'sensors': parsed[3]}, min(parsed[0]))
        if manual:
            tw = _finite(twist, (6,))
            if tw is None:
                return self._brake(ControlStatus.INVALID_INPUT, {'reason': 'invalid twist'})
            target = self._limit_twist(tw)
        elif setpoint is None:
            target = None
        else:
            target = _valid_setpoint(setpoint)
            if target is None:
                return self._brake(ControlStatus.INVALID_INPUT, {'reason': 'invalid setpoint'})
        return self._solve(x, target, manual, parsed)

    def _parse_sensors(self, s: Any):
        """(clearance (ns,) list, near (k,) list, normals (k,) list of 3-tuples, penetrating) or None when
        malformed / non-finite.

        Clearance = distance - link radius (``use_link_radius``), raised to at least
        ``influence_distance`` for sensors with nothing in range; ``near``: indices of the in-range
        sensors with clearance below the reach of the repulsion or the scaling and a non-zero vector,
        ``normals`` their n_i = -vector/distance (unit vector obstacle -> sensor, both outside and
        inside, boom_core.world.proximity convention); ``penetrating``: None, or the list of sensors with
        the PENETRATION flag or an in-range clearance <= ``collision_distance``. One pass on Python
        floats over the sensors (a handful of them are near).
        """
        ns = self.n_sensors
        if not isinstance(s, SensorDistances):
            return None
        d, vec = _finite(s.distance, (ns,)), _finite(s.vector, (ns, 3))
        flags = _flags(s.flags, ns)
        if d is None or vec is None or flags is None:
            return None
        prm = self.params
        collision, d0, reach = prm.collision_distance, prm.influence_distance, self._reach
        clear, near, normals, pen = [], [], [], []
        for i, (di, ri, fi) in enumerate(zip(d.tolist(), self._radius_list, flags.tolist())):
            c = di - ri
            if fi & _NO_OBSTACLE:
                if fi & _PENETRATION:
                    pen.append(i)
                clear.append(c if c > d0 else d0)
                continue
            if fi & _PENETRATION or c <= collision:
                pen.append(i)
            clear.append(c)
            if c < reach:
                x, y, z = vec[i].tolist()
                norm = math.sqrt(x * x + y * y + z * z)
                if norm > 1e-12:
                    f = (1.0 if di < 0.0 else -1.0) / norm
                    near.append(i)
                    normals.append((x * f, y * f, z * f))
        return clear, near, normals, (pen or None)

    def _limit_twist(self, tw: np.ndarray) -> np.ndarray:
        """Twist with |v| <= tcp_limits['vel'] and |omega| <= tcp_limits['ang_vel'] (directions kept)."""
        lim = self.model.tcp_limits
        v, w = tw[:3], tw[3:]
        nv, nw = float(np.linalg.norm(v)), float(np.linalg.norm(w))
        if nv > lim['vel']:
            v = v * (lim['vel'] / nv)
        if nw > lim['ang_vel']:
            w = w * (lim['ang_vel'] / nw)
        return np.concatenate((v, w))

    def _track_reference(self, x: np.ndarray) -> None:
        """Drift correction of the stacked reference :math:`x_{ref} = [q_{ref}; \\dot q_{ref}]` towards the
        measurement :math:`x = [q; \\dot q]`: :math:`x_{ref} \\leftarrow x_{ref} + \\min(1, dt/\\tau)(x - x_{ref})`,
        then :math:`|q_{ref} - q| \\le` ``max_lead`` and the reference clipped into the limits.
        The first valid measurement initialises the reference."""
        lo, hi = self._x_lo, self._x_hi
        if self._ref is None:
            self._ref = np.minimum(np.maximum(x, lo), hi)
            return
        ref = self._ref
        ref = ref + min(1.0, self._dt / self.params.drift_time) * (x - ref)
        lead = self._lead
        ref = np.minimum(np.maximum(ref, x - lead), x + lead)
        self._ref = np.minimum(np.maximum(ref, lo), hi)

    def _interior_test(self) -> tuple[np.ndarray, np.ndarray]:
        """(centre, half width) (24,) each: a reference with :math:`|x_{ref} - centre| \\le` half width
        everywhere is far from every position limit and has :math:`|\\dot q_{ref}| \\le \\dot q_{max}`.

        "Far": room to each limit :math:`\\ge 2\\dot q_{max} dt_c + \\dot q_{max}^2/a_{b2}` with a cached
        :math:`dt_c \\ge dt` (the condition of
        :meth:`AccelerationBox.bounds` under which its bounds are the velocity bounds alone, for any
        :math:`|\\dot q| \\le \\dot q_{max}`) and :math:`\\ge` ``max_lead`` (then the measured q, within
        ``max_lead`` of the clipped reference, is inside its limits too)."""
        dt = self._dt
        if self._interior is None or dt > self._interior[0]:
            # computed for a period 25 % above this one: a larger period's margin holds for every
            # shorter one, so the node's measured, jittering periods reuse it
            m, box, dt_c = self.model, self._box, 1.25 * dt
            margin = np.maximum(2.0 * m.qd_max * dt_c + box.stop_room, self.params.max_lead) * (1.0 + 1e-9)
            centre = np.concatenate((0.5 * (m.q_max + m.q_min), np.zeros(12)))
            half = np.concatenate((0.5 * (m.q_max - m.q_min) - margin, m.qd_max))
            self._interior = (dt_c, centre, half)
        return self._interior[1], self._interior[2]

    def _bounds(self) -> tuple[np.ndarray, np.ndarray, bool]:
        """(lo, hi) of :meth:`AccelerationBox.bounds` at the reference and whether the reference is
        interior (:meth:`_interior_test`); for an interior reference the box is the velocity bound
        alone, :math:`\\ddot q_{hi} = \\min((\\dot q_{max} - \\dot q)/dt, \\ddot q_{max})` and
        :math:`\\ddot q_{lo} = -\\min((\\dot q_{max} + \\dot q)/dt, \\ddot q_{max})` (the other clip is inactive)."""
        ref = self._ref
        centre, half = self._interior_test()
        qd = ref[12:]
        if np.count_nonzero(np.abs(ref - centre) > half):
            return *self._box.bounds(ref[:12], qd, self._dt), False
        qd_max, qdd_max, inv_dt = self._box.qd_max, self._box.qdd_max, 1.0 / self._dt
        return (-np.minimum((qd_max + qd) * inv_dt, qdd_max), np.minimum((qd_max - qd) * inv_dt, qdd_max),
                True)

    def _solve(self, x, target, manual, parsed) -> ControlOutput:
        prm, kin = self.params, self.kin
        q, qd = x[:12], x[12:]
        kin.update(q, qd)
        jac, bias = kin.tcp_jacobian_and_bias()
        wd_meas = jac @ qd
        info: dict = {}
        status = ControlStatus.OK
        # eq. 3 factorised once; its Schur complement also gives the singularity monitor sigma_min(J P^-1/2)
        factor = kkt_factor(self._p_diag, jac, prm.singular_threshold, prm.damping_max, p_inv=self._p_inv)
        sig = factor.sigma_min
        s_sing = singularity_scale(sig, prm.singular_threshold, prm.singular_scale_min)
        # obstacles: repulsion (eq. 4, sensor Jacobians) and direction-aware scaling
        s_obs, p_ext, min_dist = 1.0, None, None
        if parsed is not None:
            clear, near, normals, _ = parsed
            min_dist = min(clear)
            if near:
                rows = kin.sensor_normal_rows(near, normals)                # n_i^T J_i, (k, 12)
                rate = (rows @ qd).tolist()                                 # distance rates [m/s]
                d_near = [clear[i] for i in near]
                s_obs = min(map(obstacle_scale, d_near, rate, *self._obstacle_args))
                p_ext = repulsion_term(rows, d_near, prm.influence_distance,
                                       prm.repulsion_gain, prm.repulsion_min_distance)
                info['approach_rate'] = min(rate)
                info['near_sensors'] = near
        s_prev, s = self._s, self._time_scale(s_obs if s_obs < s_sing else s_sing)
        s_dot = (s - s_prev) / self._dt
        # task acceleration
        if manual:
            task = prm.kv * (s * target - wd_meas)
            self._hold_pose = None
        else:
            if target is None:
                if self._hold_pose is None:
                    self._hold_pose = np.concatenate((kin.tcp_position(), kin.tcp_rotation().reshape(-1),
                                                      np.zeros(12)))
                target, status = self._hold_pose, ControlStatus.HOLD
            else:
                self._hold_pose = None
            err = tcp_error(target[:3], target[3:12].reshape(3, 3), kin.tcp_position(), kin.tcp_rotation())
            vel = target[_VEL]
            if s == 1.0 and s_dot == 0.0:
                task = target[_ACC] + prm.kp * err + prm.kd * (vel - wd_meas)
            else:
                task = (s * s) * target[_ACC] + s_dot * vel + s * (prm.kp * err) + prm.kd * (s * vel - wd_meas)
            e0, e1, e2, e3, e4, e5 = err.tolist()
            info['pos_error'] = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
            info['rot_error'] = math.sqrt(e3 * e3 + e4 * e4 + e5 * e5)
        # p = P (a_limits + a_damping) + p_ext
        p = self._p_diag * (self._limit_push.acceleration(q) + self._neg_damping * qd)
        if p_ext is not None:
            p += p_ext
        lo, hi, interior = self._bounds()
        sol = solve_saturated(self._p_diag, jac, p, task, bias, lo, hi, prm.singular_threshold,
                              prm.damping_max, prm.max_iterations, factor=factor)
        if s_obs < 1.0:
            status = ControlStatus.DECELERATE_NEAR_OBSTACLE
        elif sol.scale < 1.0 or sol.clamped or not (interior or self._inside_limits(q)):
            status = ControlStatus.JOINT_LIMIT
        elif s_sing < 1.0:
            status = ControlStatus.DECELERATE_NEAR_SINGULARITY
        info.update(sigma_min=sig, damping=sol.damping, scale_obstacle=s_obs, scale_singularity=s_sing,
                    scale_time=s, scale_time_rate=s_dot, scale_limits=sol.scale, saturated=np.flatnonzero(sol.saturated).tolist(),
                    clamped=sol.clamped, iterations=sol.iterations, task_residual=sol.residual)
        return self._command(status, sol.qdd, lo, hi, min_dist, s * sol.scale, info)

    def _time_scale(self, target: float) -> float:
        """The task scale of this step: the last one moved towards ``target`` by at most
        ``scale_rate * dt`` (rate-limited, so that its rate can be fed forward)."""
        step = self.params.scale_rate * self._dt
        s = self._s
        s = target if abs(target - s) <= step else (s + step if target > s else s - step)
        self._s = s
        return s

    def _inside_limits(self, q: np.ndarray) -> bool:
        return not (np.count_nonzero(q < self.model.q_min) or np.count_nonzero(q > self.model.q_max))

    def _brake(self, status, info, min_dist=None) -> ControlOutput:
        """Decelerate every axis to rest within its limits from the reference state."""
        placeholder = self._ref is None
        if placeholder:     # never saw a valid state: nothing to command but "stand still here"
            self._ref = np.concatenate((np.clip(self.model.q_home, self.model.q_min, self.model.q_max),
                                        np.zeros(12)))
            info = {**info, 'no_reference': True}
        lo, hi, _ = self._bounds()
        # the trajectory clock stops (task_scale 0); the time scale decays at its rate limit, so that a
        # brief brake resumes at almost full speed and a long one (the boom at rest) ramps up from 0
        self._s = max(0.0, self._s - self.params.scale_rate * self._dt)
        out = self._command(status, -self._ref[12:] / self._dt, lo, hi, min_dist, 0.0, info)
        if placeholder:
            # a placeholder, not a reference: the first valid measurement initialises it
            self._ref = None
        return out

    def _command(self, status, qdd, lo, hi, min_dist, scale, info) -> ControlOutput:
        """Integrate qdd, clipped into the box [lo, hi] of :meth:`_bounds`, over dt from the reference.

        The box keeps :math:`|\\ddot q| \\le \\ddot q_{max}` and :math:`|\\dot q_{ref} + \\ddot q\\,dt| \\le
        \\dot q_{max}` (:func:`boom_core.control.redundancy.acceleration_bounds`), so the velocity clip below
        only removes round-off and the returned qdd is the one integrated into qd; the position clip
        holds an axis at its end stop when even full braking cannot keep it inside (then q_cmd is not the
        integral)."""
        q_min, q_max, qd_max, _ = self._lim
        dt = self._dt
        if not math.isfinite(qdd @ qdd):        # NaN/inf (or an absurd > 1e154 entry, clipped below anyway)
            qdd = np.nan_to_num(qdd, nan=0.0, posinf=0.0, neginf=0.0)
            info['non_finite_qdd'] = True
        ref = self._ref
        q_ref, qd_ref = ref[:12], ref[12:]
        qdd = np.minimum(np.maximum(qdd, lo), hi)
        qd_cmd = np.minimum(np.maximum(qd_ref + qdd * dt, self._neg_qd_max), qd_max)
        q_cmd = np.minimum(np.maximum(q_ref + (qd_ref + qd_cmd) * (0.5 * dt), q_min), q_max)
        self._ref = np.concatenate((q_cmd, qd_cmd))     # a copy: the returned arrays are the caller's
        return ControlOutput(status, q_cmd, qd_cmd, qdd, min_dist, min(1.0, max(0.0, float(scale))), info)
