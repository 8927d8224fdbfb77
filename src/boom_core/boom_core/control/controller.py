"""One control step of the boom: TCP setpoint + measured state -> status + drive command (Fig. 9).

The step assembles the units of :mod:`boom_core.control`; per step (:meth:`Controller.step`):

1. inputs (:mod:`.inputs`): bad input -> ``INVALID_INPUT``, missing input -> ``STALE_INPUT``, both
   answered with a joint-space brake (below); penetration (proximity flag or clearance <=
   ``collision_distance``) -> ``HALT_FOR_COLLISION``, brake;
2. kinematics at the measured (q, qd): :math:`J_{tcp}`, :math:`\\dot J\\dot q`, the near sensors'
   directional Jacobians; eq. 3 factorised once (:func:`.redundancy.kkt_factor`, its Schur
   complement gives the rank monitor :math:`\\sigma_{min}`) -> a :class:`.terms.StepState`;
3. the scale terms (:data:`.terms.SCALE_TERMS`: obstacle and singularity slow-down) -> the task
   (time) scale s, rate-limited (:class:`.task.TimeScale`): the callers advance their trajectory
   clock by ``ControlOutput.task_scale * dt``;
4. the task (:mod:`.task`): PD + time scaling on the setpoint (or the latched hold pose), or the
   manual twist;
5. p = the sum of the nullspace terms (:data:`.terms.NULLSPACE_TERMS`: joint-limit potential,
   damping, eq. 4 repulsion); eq. 3 solved under the joint-limit box (:mod:`.limits`) by saturation
   in the nullspace with task scaling (:func:`.redundancy.solve_saturated`);
6. status: the most severe of the task's, the active scale terms' and the box's
   (:func:`.status.most_severe`);
7. the command integrated from the reference state (:mod:`.reference`).

Brake (hold): :math:`\\ddot q = \\mathrm{clip}(-\\dot q_{ref}/dt)` inside the joint-limit box,
integrated the same way: the axes come to rest within their acceleration limits.
Nothing non-finite or outside [q_min, q_max], |qd| <= qd_max, |qdd| <= qdd_max is ever returned.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from boom_core.config.checks import finite_or_none
from boom_core.control.inputs import SensorParser, joint_state, near_sensors, valid_period
from boom_core.control.limits import LimitBox
from boom_core.control.params import ControllerParams
from boom_core.control.path_tolerance import PathTolerance
from boom_core.control.redundancy import kkt_factor, solve_saturated, weighting_diagonal
from boom_core.control.reference import Reference
from boom_core.control.status import ControlStatus, most_severe
from boom_core.control.task import TimeScale, TrackingTask, TwistTask, limit_twist
from boom_core.control.terms import SCALE_TERMS, PTerms, StepState
from boom_core.control.terms.protective_stop import ProtectiveStop
from boom_core.geometry.tcp_state import TcpState, checked_tcp_state
from boom_core.robot.kinematics import Kinematics
from boom_core.robot.model import BoomModel
from boom_core.world.proximity import SensorDistances

#: the period assumed before the first valid one [s]
_DT_START = 0.002


@dataclass(slots=True)
class ControlOutput:
    """Result of one step (treat as immutable: a slotted, non-frozen dataclass, because the 500 Hz loop
    builds one per step and a frozen one costs a microsecond more).

    ``status``; drive command ``q_cmd``, ``qd_cmd``, ``qdd_cmd`` (12,) each, finite and within the
    model limits; ``min_distance`` the smallest clearance of the sensors and link capsules [m] (None: no sensor data);
    ``task_scale`` in [0, 1] (advance the trajectory clock by task_scale * dt); ``placeholder``:
    no valid joint state was ever seen, the command is the home pose at rest and must not be sent
    to a drive; ``info`` diagnostics only (sigma_min, damping, scales, saturated axes, tracking
    errors, the reason of a brake, ...), nothing a caller acts on.
    """

    status: ControlStatus
    q_cmd: np.ndarray
    qd_cmd: np.ndarray
    qdd_cmd: np.ndarray
    min_distance: float | None
    task_scale: float
    info: dict
    placeholder: bool = False


class Controller:
    """Acceleration-level redundancy-resolved IK (eq. 3-4) with limits and safety states.

    Keeps the reference (last command) state, the latched hold pose and the time scale between
    steps; :meth:`reset` forgets them.
    """

    def __init__(self, model: BoomModel, params: ControllerParams | None = None,
                 kinematics: Kinematics | None = None):
        self.model = model
        self.kin = kinematics or Kinematics(model)
        self.n_sensors = len(model.sensors)
        # the units that keep state between steps (configured by set_params)
        self._reference = Reference(model)
        self._tracking = TrackingTask()
        self._scale = TimeScale()
        self._twist_task = TwistTask()
        self._path = PathTolerance()
        self.set_params(params or ControllerParams.defaults())
        self.reset()

    def set_params(self, params: ControllerParams) -> None:
        """Replace the parameters (takes effect at the next step; the reference, the hold pose and
        the time scale are kept)."""
        model = self.model
        self.params = params
        self._p_diag = weighting_diagonal(model.qdd_max, params.weight_scale)
        self._p_inv = 1.0 / self._p_diag
        self._p_terms = PTerms(model, params, self._p_diag)
        self._scale_terms = [(cls.build(model, params), f'scale_{cls.name}') for cls in SCALE_TERMS]
        self._box = LimitBox(model, params.brake_fraction, params.max_lead)
        self._sensors = SensorParser(model, params)
        self._stop = ProtectiveStop.build(model, params)
        self._zeros = np.zeros(12)
        for unit in (self._reference, self._tracking, self._scale, self._twist_task, self._path):
            unit.configure(params)

    def reset(self) -> None:
        """Forget the reference state, any latched hold pose and the time scale."""
        self._reference.reset()
        self._tracking.reset()
        self._scale.reset()
        self._path.reset()
        self._dt = _DT_START

    # -------------------------------------------------------------- public
    @property
    def path_stopped(self) -> bool:
        """The path tolerance monitor has stopped the task (PATH_TOLERANCE_VIOLATED, latched): the
        trajectory clock stands still until a setpoint within the tolerances arrives."""
        return self._path.tripped

    def step(self, q: np.ndarray | None, qd: np.ndarray | None, setpoint: TcpState | None,
             sensors: SensorDistances | None, dt: float, links: SensorDistances | None = None) -> ControlOutput:
        """One trajectory-tracking step over the period dt [s] (see module doc).

        ``q``/``qd`` None: no fresh measurement (STALE_INPUT, brake); ``setpoint`` None: hold the
        TCP pose latched at the first such step (HOLD); ``sensors`` None: STALE_INPUT unless
        ``require_sensors`` is False; ``links``: the closest point of every link capsule
        (:meth:`boom_core.world.proximity.ProximityWorld.link_distances`, one row per link with its
        ``points``; None: the capsules are not watched). Never raises on bad input.
        """
        return self._run(q, qd, sensors, dt, setpoint=setpoint, twist=None, links=links)

    def step_velocity(self, q: np.ndarray | None, qd: np.ndarray | None, twist_cmd: np.ndarray,
                      sensors: SensorDistances | None, dt: float, links: SensorDistances | None = None) -> ControlOutput:
        """Manual mode: a TCP twist [v (3) m/s; omega (3) rad/s] (world) replaces the trajectory,
        :math:`\\ddot w_{cmd} = K_v (s\\,\\dot w_{cmd} - \\dot w_{meas})`; the twist is limited to the model's
        tcp_limits (direction kept); nullspace collision avoidance and velocity scaling stay active."""
        return self._run(q, qd, sensors, dt, setpoint=None, twist=twist_cmd, links=links)

    # -------------------------------------------------------------- internals
    def _run(self, q, qd, sensors, dt, setpoint, twist, links=None) -> ControlOutput:
        dt_ok = valid_period(dt)
        if dt_ok:
            self._dt = float(dt)
        if q is None or qd is None:
            return self._brake(ControlStatus.STALE_INPUT, 'no joint state')
        x = joint_state(q, qd)
        if x is None or not dt_ok:
            return self._brake(ControlStatus.INVALID_INPUT, f'invalid {"dt" if x is not None else "joint state"}')
        self._reference.track(x, self._dt)
        if sensors is None and self.params.require_sensors:
            return self._brake(ControlStatus.STALE_INPUT, 'no sensor data')
        view = None
        if sensors is not None:
            view = self._sensors.parse(sensors)
            if view is None:
                return self._brake(ControlStatus.INVALID_INPUT, 'invalid sensor data')
            if links is not None and not self._sensors.parse_links(view, links):
                return self._brake(ControlStatus.INVALID_INPUT, 'invalid link clearance data')
            if view.penetrating is not None:
                return self._brake(ControlStatus.HALT_FOR_COLLISION, 'penetration', view.min_clearance,
                                   {'sensors': view.penetrating})
        target = None
        if twist is not None:
            tw = finite_or_none(twist, (6,))
            if tw is None:
                return self._brake(ControlStatus.INVALID_INPUT, 'invalid twist')
            lim = self.model.tcp_limits
            target = limit_twist(tw, lim['vel'], lim['ang_vel'])
        elif setpoint is not None:
            target = checked_tcp_state(setpoint)
            if target is None:
                return self._brake(ControlStatus.INVALID_INPUT, 'invalid setpoint')
        return self._solve(x, target, twist is not None, view)

    def _solve(self, x, target, manual, view) -> ControlOutput:
        prm, kin, dt = self.params, self.kin, self._dt
        q, qd = x[:12], x[12:]
        kin.update(q, qd)
        jac, bias = kin.tcp_jacobian_and_bias()
        factor = kkt_factor(self._p_diag, jac, prm.singular_threshold, prm.damping_max, p_inv=self._p_inv)
        near = near_sensors(kin, view, qd)
        state = StepState(q, qd, kin, jac, bias, jac @ qd, factor, near, dt)
        info: dict = {}
        if near is not None:
            info['approach_rate'] = min(near.rate)
            info['near_sensors'] = near.indices
        # scale terms -> the time scale
        statuses = []
        target_scale = 1.0
        for term, key in self._scale_terms:
            requested = term.scale(state)
            info[key] = requested
            if requested < 1.0:
                statuses.append(term.status)
            if requested < target_scale:
                target_scale = requested
        # the stop zone: the current or the intended motion approaches an obstacle too closely
        stop_at = None
        if near is not None:
            intended = target if manual else (target.twist if target is not None else None)
            nominal = factor.solve(self._zeros, intended)[0] if intended is not None else None
            stop_at = self._stop.check(state, nominal)
        if stop_at is not None:
            s, s_dot = self._scale.stop()
            statuses.append(ControlStatus.PROTECTIVE_STOP)
            info['protective_stop'] = near.indices[stop_at]
        else:
            s, s_dot = self._scale.follow(target_scale, dt)
        # the task
        if manual:
            self._tracking.reset()
            task = self._twist_task.acceleration(state, target, s)
        else:
            task = self._tracking.acceleration(state, target, s, s_dot)
            info['pos_error'], info['rot_error'] = task.pos_error, task.rot_error
            if target is not None and stop_at is None:    # (a protective stop holds the clock on purpose)
                lead = float(np.max(np.abs(self._reference.x[:12] - q)))
                info['lead'] = lead
                was_stopped = self._path.tripped
                violated = self._path.update(task.pos_error, task.rot_error, lead, dt, target.t)
                if violated is not None:      # controlled stop: the TCP brakes to rest and is held
                    if not was_stopped:       # from where the boom is, not from commands it did not follow
                        self._reference.snap(x)
                    s, s_dot = self._scale.stop()
                    task = self._tracking.acceleration(state, None, 0.0, 0.0)
                    statuses.append(ControlStatus.PATH_TOLERANCE_VIOLATED)
                    info['path_tolerance'] = violated
        # eq. 3 under the joint-limit box
        p = self._p_terms.assemble(state)
        lo, hi, interior = self._box.bounds(self._reference.x, dt)
        sol = solve_saturated(self._p_diag, jac, p, task.acceleration, bias, lo, hi, prm.singular_threshold,
                              prm.damping_max, prm.max_iterations, factor=factor)
        if sol.scale < 1.0 or sol.clamped or not (interior or self._box.inside_limits(q)):
            statuses.append(ControlStatus.JOINT_LIMIT)
        # (the first, unsaturated solve saturates nothing: skip the search of the all-False mask)
        saturated = np.flatnonzero(sol.saturated).tolist() if sol.iterations > 1 else []
        info.update(sigma_min=factor.sigma_min, damping=sol.damping, scale_time=s, scale_time_rate=s_dot,
                    scale_limits=sol.scale, saturated=saturated, clamped=sol.clamped, iterations=sol.iterations,
                    task_residual=sol.residual)
        min_dist = view.min_clearance if view is not None else None
        status = most_severe((task.status, *statuses)) if statuses else task.status
        return self._command(status, sol.qdd, lo, hi, min_dist, s * sol.scale, info)

    def _brake(self, status: ControlStatus, reason: str, min_dist: float | None = None,
               extra: dict | None = None) -> ControlOutput:
        """Decelerate every axis to rest within its limits from the reference state."""
        ref = self._reference
        placeholder = ref.x is None
        if placeholder:     # never saw a valid state: nothing to command but "stand still here"
            ref.placeholder()
        lo, hi, _ = self._box.bounds(ref.x, self._dt)
        # the trajectory clock stops (task_scale 0); the time scale decays at its rate limit
        self._scale.decay(self._dt)
        out = self._command(status, -ref.x[12:] / self._dt, lo, hi, min_dist, 0.0, {'reason': reason, **(extra or {})},
                            placeholder)
        if placeholder:
            ref.reset()     # a placeholder, not a reference: the first valid measurement initialises it
        return out

    def _command(self, status, qdd, lo, hi, min_dist, scale, info, placeholder=False) -> ControlOutput:
        q_cmd, qd_cmd, qdd, non_finite = self._reference.integrate(qdd, lo, hi, self._dt)
        if non_finite:
            info['non_finite_qdd'] = True
        return ControlOutput(status, q_cmd, qd_cmd, qdd, min_dist, min(1.0, max(0.0, float(scale))), info,
                             placeholder)

