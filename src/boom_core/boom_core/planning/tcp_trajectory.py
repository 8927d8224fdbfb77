r"""Time-stamped TCP trajectory [w, wd, wdd] published by the planner and sampled by the controller.

Samples k = 0..n-1 at times ``t0 + times[k]`` carry the pose (position, quaternion xyzw), linear
velocity/acceleration and angular velocity/acceleration, all in WORLD. Between samples
:meth:`TcpTrajectory.sample` interpolates so that velocity and acceleration are continuous and
the sample values are reproduced exactly:

* position: quintic Hermite through (p, v, a) at both ends of the interval;
* orientation: :math:`R(\tau) = R_k \exp(\phi(\tau))` with a quintic Hermite body rotation vector
  :math:`\phi`: :math:`\phi(0) = 0`, :math:`\phi(h) = \log(R_k^T R_{k+1})`, and rates from
  :math:`\omega_b = J_r(\phi)\dot\phi`, :math:`\dot\omega_b = J_r\ddot\phi + \dot J_r\dot\phi`
  (body rates :math:`\omega_b = R^T\omega`, :math:`\dot\omega_b = R^T\dot\omega`).

Outside the samples (documented safe holds): before the first sample the FIRST pose is held at
rest (velocity and acceleration 0, even if the first sample moves); after the last sample the
FINAL pose is held with zero velocity and acceleration.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from boom_core.config.checks import finite_array, finite_number
from boom_core.geometry.orientation import (
    Geodesic,
    cross3,
    exp_so3,
    log_so3,
    matrix_to_quat,
    quat_to_matrix,
    right_jacobian,
    right_jacobian_dot,
    right_jacobian_inv,
)
from boom_core.geometry.tcp_state import TcpState
from boom_core.planning.spline import BezierSpline
from boom_core.planning.timing import TimeLaw, path_velocity_acceleration

#: Largest rotation between consecutive samples [rad] (J_r^-1 stays well conditioned below it).
MAX_SAMPLE_ROTATION = 0.5 * np.pi


def quintic_coefficients(p0, v0, a0, p1, v1, a1, h: float) -> np.ndarray:
    r"""Coefficients (6, d) of the quintic through (p, v, a) at tau = 0 and tau = h (rows c0..c5, each (d,)).

    :math:`p(\tau) = \sum_j c_j\tau^j` with c0 = p0, c1 = v0, c2 = a0/2 and c3..c5 from the end conditions.
    """
    dp = p1 - p0
    c3 = (20.0 * dp - (8.0 * v1 + 12.0 * v0) * h - (3.0 * a0 - a1) * h * h) / (2.0 * h ** 3)
    c4 = (-30.0 * dp + (14.0 * v1 + 16.0 * v0) * h + (3.0 * a0 - 2.0 * a1) * h * h) / (2.0 * h ** 4)
    c5 = (12.0 * dp - 6.0 * (v1 + v0) * h - (a0 - a1) * h * h) / (2.0 * h ** 5)
    return np.array([p0, v0, 0.5 * a0, c3, c4, c5], dtype=float)


def quintic_basis(tau: float) -> np.ndarray:
    """(3, 6) rows [tau^j], [d/dtau tau^j], [d2/dtau2 tau^j] for j = 0..5: ``basis @ coefficients`` =
    (p, dp/dtau, d2p/dtau2)."""
    t2 = tau * tau
    t3 = t2 * tau
    return np.array([[1.0, tau, t2, t3, t3 * tau, t3 * t2],
                     [0.0, 1.0, 2.0 * tau, 3.0 * t2, 4.0 * t3, 5.0 * t3 * tau],
                     [0.0, 0.0, 2.0, 6.0 * tau, 12.0 * t2, 20.0 * t3]])


def quintic_hermite(p0, v0, a0, p1, v1, a1, h: float, tau):
    r"""Quintic through (p, v, a) at tau = 0 and tau = h; returns (p, dp/dtau, d2p/dtau2) at tau
    (:func:`quintic_coefficients` evaluated with :func:`quintic_basis`)."""
    out = quintic_basis(float(tau)) @ quintic_coefficients(p0, v0, a0, p1, v1, a1, h)
    return out[0], out[1], out[2]


@dataclass(frozen=True)
class TcpTrajectory:
    """Samples of the TCP motion; ``times`` (n,) [s] relative to ``t0`` [s], starting at 0, increasing.

    positions (n,3) [m], quaternions (n,4) xyzw, velocities (n,3) [m/s], accelerations (n,3) [m/s^2],
    angular_velocities (n,3) [rad/s], angular_accelerations (n,3) [rad/s^2], all world frame.
    """

    t0: float
    times: np.ndarray
    positions: np.ndarray
    quaternions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    angular_velocities: np.ndarray
    angular_accelerations: np.ndarray

    def __post_init__(self):
        t = np.array(self.times, dtype=float)
        n = t.shape[0] if t.ndim == 1 else -1
        if n < 1 or not np.all(np.isfinite(t)) or t[0] != 0.0 or np.any(np.diff(t) <= 0.0):
            raise ValueError(f'times: expected a finite increasing (n >= 1,) array starting at 0, got {t!r}')
        if not np.isfinite(self.t0):
            raise ValueError(f't0: expected a finite start time, got {self.t0!r}')
        t.setflags(write=False)
        object.__setattr__(self, 'times', t)
        object.__setattr__(self, 't0', float(self.t0))
        for name, width in (('positions', 3), ('quaternions', 4), ('velocities', 3), ('accelerations', 3),
                            ('angular_velocities', 3), ('angular_accelerations', 3)):
            object.__setattr__(self, name, finite_array(getattr(self, name), name, (n, width)))
        rots = quat_to_matrix(self.quaternions)
        phi = log_so3(np.swapaxes(rots[:-1], -1, -2) @ rots[1:])
        big = np.linalg.norm(phi, axis=-1) > MAX_SAMPLE_ROTATION
        if np.any(big):
            raise ValueError(f'quaternions: rotation between samples {np.flatnonzero(big)[:5]} exceeds '
                             f'{MAX_SAMPLE_ROTATION:.3f} rad; sample more densely')
        # per-interval Hermite data of the body rotation vector (see module docstring)
        wb = np.einsum('nji,nj->ni', rots, self.angular_velocities)
        wdb = np.einsum('nji,nj->ni', rots, self.angular_accelerations)
        jinv = right_jacobian_inv(phi)
        phid1 = np.einsum('nij,nj->ni', jinv, wb[1:])
        phidd1 = np.einsum('nij,nj->ni', jinv, wdb[1:] - right_jacobian_dot(phi, phid1))
        for name, val in (('_rots', rots), ('_phi1', phi), ('_phid1', phid1), ('_phidd1', phidd1),
                          ('_wb', wb), ('_wdb', wdb)):
            val.setflags(write=False)
            object.__setattr__(self, name, val)
        object.__setattr__(self, '_coefficients', {})   # interval k -> (6, 6) quintic coefficients

    def _interval_coefficients(self, k: int) -> np.ndarray:
        """(6, 6) quintic coefficients of interval k: columns 0-2 the position, 3-5 the body rotation
        vector (computed once per interval: a controller samples each interval many times)."""
        c = self._coefficients.get(k)
        if c is None:
            h = float(self.times[k + 1] - self.times[k])
            z = np.zeros(3)
            c = np.hstack((
                quintic_coefficients(self.positions[k], self.velocities[k], self.accelerations[k],
                                     self.positions[k + 1], self.velocities[k + 1], self.accelerations[k + 1], h),
                quintic_coefficients(z, self._wb[k], self._wdb[k], self._phi1[k], self._phid1[k],
                                     self._phidd1[k], h)))
            self._coefficients[k] = c
        return c

    @property
    def n(self) -> int:
        """Number of samples."""
        return self.times.size

    @property
    def duration(self) -> float:
        """times[-1] [s]."""
        return float(self.times[-1])

    def _sample_state(self, k: int) -> TcpState:
        return TcpState(self.t0 + float(self.times[k]), self.positions[k].copy(), self._rots[k].copy(),
                        self.velocities[k].copy(), self.accelerations[k].copy(),
                        self.angular_velocities[k].copy(), self.angular_accelerations[k].copy())

    def state_at(self, t: float) -> TcpState:
        """Interpolated setpoint at absolute time t [s] (module docstring; holds outside the samples)."""
        tt = float(t) - self.t0
        z = np.zeros(3)
        if tt < 0.0 or tt > self.times[-1]:              # hold first / final pose at rest
            s = self._sample_state(0 if tt < 0.0 else self.n - 1)
            return TcpState(float(t), s.p, s.R, z, z.copy(), z.copy(), z.copy())
        if tt == self.times[-1]:
            return self._sample_state(self.n - 1)
        k = int(np.searchsorted(self.times, tt, side='right')) - 1
        tau = tt - float(self.times[k])
        out = quintic_basis(tau) @ self._interval_coefficients(k)      # (3, 6): value, d/dt, d2/dt2
        p, v, a = out[0, :3], out[1, :3], out[2, :3]
        phi, phid, phidd = out[0, 3:], out[1, 3:], out[2, 3:]
        rot = self._rots[k] @ exp_so3(phi)
        jr = right_jacobian(phi)
        w_body = jr @ phid
        wd_body = jr @ phidd + right_jacobian_dot(phi, phid)
        return TcpState(float(t), p, rot, v, a, rot @ w_body, rot @ wd_body)

    def extended_at_rest(self, duration: float, dt: float) -> TcpTrajectory:
        """This trajectory held at its final pose until ``duration`` [s] after t0 (samples at most ``dt``
        apart); it must end at rest (ValueError otherwise)."""
        extra = float(duration) - self.duration
        if extra <= 0.0:
            return self
        last = np.concatenate((self.velocities[-1], self.accelerations[-1], self.angular_velocities[-1],
                               self.angular_accelerations[-1]))
        if np.any(np.abs(last) > 1e-9):
            raise ValueError('extended_at_rest: the trajectory does not end at rest')
        if not (np.isfinite(dt) and dt > 0.0):
            raise ValueError(f'dt: expected a sample period > 0 s, got {dt!r}')
        k = max(int(np.ceil(extra / dt - 1e-9)), 1)
        times = np.concatenate((self.times, self.duration + extra * np.arange(1, k + 1) / k))
        z = np.zeros((k, 3))
        return TcpTrajectory(t0=self.t0, times=times,
                             positions=np.vstack([self.positions, np.repeat(self.positions[-1:], k, 0)]),
                             quaternions=np.vstack([self.quaternions, np.repeat(self.quaternions[-1:], k, 0)]),
                             velocities=np.vstack([self.velocities, z]),
                             accelerations=np.vstack([self.accelerations, z]),
                             angular_velocities=np.vstack([self.angular_velocities, z]),
                             angular_accelerations=np.vstack([self.angular_accelerations, z]))

    def from_state_at(self, t: float) -> TcpTrajectory:
        """The rest of this trajectory from absolute time t: first sample = the setpoint at t (t0 = t)."""
        tt = float(t) - self.t0
        s = self.state_at(t)
        keep = np.flatnonzero(self.times > tt + 1e-9)
        times = np.concatenate([[0.0], self.times[keep] - tt])
        return TcpTrajectory(
            t0=float(t), times=times,
            positions=np.vstack([s.p, self.positions[keep]]),
            quaternions=np.vstack([matrix_to_quat(s.R), self.quaternions[keep]]),
            velocities=np.vstack([s.v, self.velocities[keep]]),
            accelerations=np.vstack([s.a, self.accelerations[keep]]),
            angular_velocities=np.vstack([s.omega, self.angular_velocities[keep]]),
            angular_accelerations=np.vstack([s.omega_dot, self.angular_accelerations[keep]]))

    @classmethod
    def from_plan(cls, spline: BezierSpline, law: TimeLaw, geodesic: Geodesic, dt: float) -> TcpTrajectory:
        """Sample w(t) = (r(mu(t)), R(mu(t))) with eq. 16-18 and 26-27 from law.t0 to law.t_end.

        Uniform spacing duration / ceil(duration / dt) <= dt [s] (no short last interval, whose
        quintic would carry a large jerk); the last sample is at t_end exactly (at rest).
        """
        if not (np.isfinite(dt) and dt > 0.0):
            raise ValueError(f'dt: expected a sample period > 0 s, got {dt!r}')
        n = max(int(np.ceil(law.duration / dt - 1e-9)), 1)
        times = np.linspace(0.0, law.duration, n + 1) if law.duration > 0.0 else np.zeros(1)
        mu, mu_dot, mu_ddot = law.evaluate(law.t0 + times)
        vel, acc = path_velocity_acceleration(spline, mu, mu_dot, mu_ddot)
        return cls(t0=law.t0, times=times, positions=spline(mu), quaternions=matrix_to_quat(geodesic.rotation(mu)),
                   velocities=vel, accelerations=acc, angular_velocities=geodesic.angular_velocity(mu_dot),
                   angular_accelerations=geodesic.angular_acceleration(mu_ddot))

    @classmethod
    def hold(cls, t0: float, position: np.ndarray, rotation: np.ndarray) -> TcpTrajectory:
        """A single-sample trajectory holding a pose at rest from t0."""
        z = np.zeros((1, 3))
        return cls(t0=t0, times=np.zeros(1), positions=np.reshape(position, (1, 3)),
                   quaternions=matrix_to_quat(np.asarray(rotation, dtype=float)[None]),
                   velocities=z, accelerations=z, angular_velocities=z, angular_accelerations=z)


def blend_start_angular_velocity(traj: TcpTrajectory, omega_start: np.ndarray, blend_time: float,
                                  dt: float = 0.1) -> TcpTrajectory:
    r"""``traj`` with its orientation bent near the start so that its angular velocity starts at
    ``omega_start`` (the trajectory it replaces), and unchanged from :math:`t_0 + T` on.

    With :math:`\Delta\omega = \omega_{start} - \omega(t_0)` and :math:`f(\tau) = \tau(1 - \tau/T)^3` on
    [0, T] (0 after; :math:`f(0) = 0`, :math:`f'(0) = 1`, :math:`f(T) = f'(T) = f''(T) = 0`) every sample
    becomes

    .. math::

        R' = E R,\quad E = \exp(\Delta\omega f),\quad
        \omega' = \Delta\omega f' + E\omega,\quad
        \dot\omega' = \Delta\omega f'' + (\Delta\omega f') \times (E\omega) + E\dot\omega

    (world frame; E turns about the fixed axis of :math:`\Delta\omega`, so its angular velocity is
    exactly :math:`\Delta\omega f'`). The pose at :math:`t_0` and the positions are unchanged; the
    largest deviation from ``traj`` is :math:`|\Delta\omega|\,27T/256` [rad], the blend's own angular
    acceleration at most :math:`6|\Delta\omega|/T` and :math:`f'` lies in [-1/4, 1], so the angular speed
    exceeds the larger of the two trajectories' by at most :math:`|\Delta\omega|/4`. T = ``blend_time``
    [s]; a ``traj`` shorter than T (it must end at rest) is first extended at rest to T
    (:meth:`TcpTrajectory.extended_at_rest`, samples at most ``dt`` apart): the TCP arrives as planned
    and its orientation settles by t0 + T.
    """
    dw = np.asarray(omega_start, dtype=float) - traj.angular_velocities[0]
    T = float(blend_time)
    if not (T > 0.0) or not np.any(dw):
        return traj
    if T > traj.duration:
        traj = traj.extended_at_rest(T, dt)
    k = np.flatnonzero(traj.times < T)
    tau = traj.times[k]
    x = 1.0 - tau / T
    f, f1, f2 = tau * x ** 3, x * x * (x - 3.0 * tau / T), 6.0 * x * (tau / T - x) / T
    e = exp_so3(f[:, None] * dw)
    w = np.einsum('nij,nj->ni', e, traj.angular_velocities[k])
    w_blend = f1[:, None] * dw
    quats, omega, omega_dot = (np.array(traj.quaternions), np.array(traj.angular_velocities),
                               np.array(traj.angular_accelerations))
    quats[k] = matrix_to_quat(e @ traj._rots[k])
    omega[k] = w_blend + w
    omega_dot[k] = (f2[:, None] * dw + np.cross(w_blend, w)
                    + np.einsum('nij,nj->ni', e, traj.angular_accelerations[k]))
    return TcpTrajectory(t0=traj.t0, times=traj.times, positions=traj.positions, quaternions=quats,
                         velocities=traj.velocities, accelerations=traj.accelerations,
                         angular_velocities=omega, angular_accelerations=omega_dot)


def start_offset(trajectory: TcpTrajectory, position) -> float:
    """Distance [m] from ``position`` (3,) to the trajectory's first position: how far the boom would
    have to jump to start it."""
    return float(np.linalg.norm(trajectory.positions[0] - np.asarray(position, dtype=float)))


#: offsets below these (position [m], velocity [m/s], rotation [rad], angular velocity [rad/s]) are not
#: blended at a trajectory switch: an on-time switch continues the old trajectory (the planner's rule)
SWITCH_TOLERANCE = (1e-6, 1e-5, 1e-6, 1e-5)
#: max over s in [0, 1] of |d2/ds2| of the quintic Hermite basis functions that start at (1, 0, 0) and at
#: (0, 1, 0) and end at (0, 0, 0): 10/sqrt(3) and 3.9402 (the blend acceleration bound of SwitchBlend)
_H0_DD, _H1_DD = 10.0 / np.sqrt(3.0), 3.9402340


def blend_time(offset: np.ndarray, rate: np.ndarray, limit: float, min_time: float) -> float:
    r"""The shortest T >= ``min_time`` [s] at which the quintic from (offset, rate, 0) to rest adds at
    most ``limit`` of acceleration: :math:`H_0''|e|/T^2 + H_1''|\dot e|/T \le` limit (the basis
    maxima :data:`_H0_DD`, :data:`_H1_DD`), i.e. :math:`1/T` the positive root of
    :math:`H_0''|e| x^2 + H_1''|\dot e| x - limit = 0`."""
    e, ed = float(np.linalg.norm(offset)), float(np.linalg.norm(rate))
    a, b = _H0_DD * e, _H1_DD * ed
    if a <= 0.0:
        return max(min_time, b / limit)
    x = (-b + np.sqrt(b * b + 4.0 * a * limit)) / (2.0 * a)
    return max(min_time, 1.0 / x)


@dataclass(frozen=True)
class SwitchBlend:
    r"""The offset between the setpoint commanded before a trajectory switch and the new trajectory's
    state at the switch, blended out to zero over ``duration`` [s] from ``start`` (trajectory time).

    Position: :math:`p = p_n + \delta(\tau)`, :math:`\delta` the quintic Hermite from
    :math:`(e, \dot e, \ddot e) = (p_o - p_n, v_o - v_n, a_o - a_n)` at :math:`\tau = 0` to rest at
    :math:`\tau = T` (so v and a carry :math:`\dot\delta, \ddot\delta`). Orientation:
    :math:`R = E R_n`, :math:`E = \exp(\phi(\tau))` with the quintic :math:`\phi` from
    :math:`\phi_0 = \log(R_o R_n^T)` (world frame) to 0; world rates of E:
    :math:`\omega_E = J_l(\phi)\dot\phi`, :math:`\dot\omega_E = J_l\ddot\phi + \dot J_l\dot\phi`, and

    .. math:: \omega = \omega_E + E\omega_n,\quad \dot\omega = \dot\omega_E + \omega_E\times(E\omega_n) + E\dot\omega_n

    (initial :math:`\dot\phi_0, \ddot\phi_0` solved from these at :math:`\tau = 0` with the old state's
    rates). At :math:`\tau = 0` the blended state IS the old setpoint (p, R, v, a, omega, omega_dot);
    from :math:`\tau = T` on it is the new trajectory. T (:func:`blend_time`) keeps the blend's own
    acceleration from the position and velocity offsets within ``acc`` [m/s^2] and ``ang_acc``
    [rad/s^2] (the acceleration offset itself decays from its value), at least ``min_time``.
    The blended setpoint deviates from the new trajectory by at most about the offsets' size.
    """

    start: float
    duration: float
    coefficients: np.ndarray      # (6, 6): columns 0-2 position offset, 3-5 rotation vector offset

    @classmethod
    def between(cls, old: TcpState, new: TcpState, min_time: float, acc: float, ang_acc: float):
        """The blend from ``old`` to ``new`` (the same time), or None when every offset is below
        :data:`SWITCH_TOLERANCE` (an on-time switch)."""
        e_p, e_v, e_a = old.p - new.p, old.v - new.v, old.a - new.a
        rot = old.R @ new.R.T
        phi = log_so3(rot)
        w_n = rot @ new.omega
        w_e = old.omega - w_n
        tol = SWITCH_TOLERANCE
        if (np.linalg.norm(e_p) < tol[0] and np.linalg.norm(e_v) < tol[1] and np.linalg.norm(phi) < tol[2]
                and np.linalg.norm(w_e) < tol[3]):
            return None
        jinv = right_jacobian_inv(-phi)          # J_l(phi)^-1 = J_r(-phi)^-1
        phid = jinv @ w_e
        wd_e = old.omega_dot - cross3(w_e, w_n) - rot @ new.omega_dot
        # J_l-dot phid = d/dt[J_r(psi)] (-psi_dot) with psi = -phi
        phidd = jinv @ (wd_e + right_jacobian_dot(-phi, -phid))
        T = max(blend_time(e_p, e_v, acc, min_time), blend_time(phi, phid, ang_acc, min_time))
        z = np.zeros(3)
        coefficients = np.hstack((quintic_coefficients(e_p, e_v, e_a, z, z, z, T),
                                  quintic_coefficients(phi, phid, phidd, z, z, z, T)))
        coefficients.setflags(write=False)
        return cls(float(new.t), float(T), coefficients)

    @property
    def end(self) -> float:
        """Trajectory time [s] from which the new trajectory is followed unchanged."""
        return self.start + self.duration

    @property
    def offset(self) -> float:
        """The position offset blended [m]."""
        return float(np.linalg.norm(self.coefficients[0, :3]))

    def apply(self, state: TcpState) -> TcpState:
        """``state`` (of the new trajectory at a time in [start, end)) with the offset added (class doc)."""
        tau = min(max(state.t - self.start, 0.0), self.duration)
        out = quintic_basis(tau) @ self.coefficients
        phi, phid, phidd = out[0, 3:], out[1, 3:], out[2, 3:]
        e = exp_so3(phi)
        jl = right_jacobian(-phi)                 # J_l(phi) = J_r(-phi)
        w_e = jl @ phid
        wd_e = jl @ phidd - right_jacobian_dot(-phi, -phid)
        w_n = e @ state.omega
        return TcpState(state.t, state.p + out[0, :3], e @ state.R, state.v + out[1, :3], state.a + out[2, :3],
                        w_e + w_n, wd_e + cross3(w_e, w_n) + e @ state.omega_dot)


class PlanFollower:
    """The controller's side of the plan: a trajectory clock and the trajectories it switches between.

    The planner publishes each new trajectory to start at ``t0`` (a lead time
    ahead) from the state of the active one *at trajectory time* ``t0``. The
    follower therefore keeps every received trajectory until its own clock
    reaches that ``t0`` and only then switches: the setpoint stays continuous
    even when the clock lags the wall clock (the controller's time scaling near
    obstacles and singularities advances it by ``task_scale * dt`` per step).
    A newer trajectory supersedes queued ones that start at or after its ``t0``.

    Every change of the active trajectory is setpoint-continuous: a trajectory that arrives after its
    own t0 (a loaded planner or transport used up the lead time: the follower's clock is past the
    point where it agrees with the old one), one that continues a trajectory this follower never
    received, or one that replaces the active one outright starts with a :class:`SwitchBlend` from
    the setpoint commanded so far (position, velocity and acceleration, orientation and its rates)
    instead of a jump. ``switches``, ``blended``, ``largest_offset`` [m] and ``largest_lateness`` [s]
    (clock - t0 at the switch) count them. ``min_blend_time`` [s], ``acc`` [m/s^2] and ``ang_acc``
    [rad/s^2] bound the blend (:func:`blend_time`).
    """

    def __init__(self, min_blend_time: float, acc: float, ang_acc: float):
        self._blend_limits = tuple(finite_number(v, f'PlanFollower.{name}', positive=True) for name, v in
                                   (('min_blend_time', min_blend_time), ('acc', acc), ('ang_acc', ang_acc)))
        self.clock: float | None = None
        self._queue: list[TcpTrajectory] = []
        self._blend: SwitchBlend | None = None
        self.switches = 0
        self.blended = 0
        self.largest_offset = 0.0
        self.largest_lateness = 0.0

    @property
    def active(self) -> TcpTrajectory | None:
        """The trajectory sampled now (the first one holds its start pose until its t0)."""
        return self._queue[0] if self._queue else None

    def push(self, trajectory: TcpTrajectory, now: float) -> None:
        """Queue a received trajectory.

        The clock starts with the first one at ``min(now, t0)``: a plan that
        arrives late (transport, a slow start) is executed from its beginning,
        delayed, instead of jumping into its middle.
        """
        if self.clock is None:
            self.clock = min(float(now), trajectory.t0)
        before = self.sample()
        old = self.active
        self._queue = [tr for tr in self._queue if tr.t0 < trajectory.t0] + [trajectory]
        if self.active is not old:         # it replaced the active one (it starts no later)
            self._switched(before, old)
        self._switch()

    def restart(self, trajectory: TcpTrajectory) -> None:
        """Follow ``trajectory`` from its start now, dropping every other: the clock is set to its t0.
        For a plan that replaces one the controller stopped following (its clock stood still: a
        trajectory queued behind it would never start)."""
        self._queue = [trajectory]
        self.clock = trajectory.t0
        self._blend = None

    def _switch(self) -> None:
        if len(self._queue) > 1 and self._queue[1].t0 <= self.clock:
            before, old = self.sample(), self.active
            while len(self._queue) > 1 and self._queue[1].t0 <= self.clock:
                self._queue.pop(0)
            self._switched(before, old)

    def _switched(self, before: TcpState | None, old: TcpTrajectory | None) -> None:
        """The active trajectory changed from ``old`` (whose setpoint was ``before``): blend (class doc)."""
        if before is None or old is None:
            return
        new = self.active
        self.switches += 1
        self.largest_lateness = max(self.largest_lateness, self.clock - new.t0)
        self._blend = SwitchBlend.between(before, new.state_at(self.clock), *self._blend_limits)
        if self._blend is not None:
            self.blended += 1
            self.largest_offset = max(self.largest_offset, self._blend.offset)

    def sample(self) -> TcpState | None:
        """The setpoint: :meth:`TcpTrajectory.state_at` of the active trajectory at the clock (with the
        switch blend while it lasts), or None without a plan."""
        tr = self.active
        if tr is None:
            return None
        state = tr.state_at(self.clock)
        if self._blend is not None:
            if self.clock >= self._blend.end:
                self._blend = None
            else:
                state = self._blend.apply(state)
        return state

    def advance(self, dt: float) -> None:
        """Advance the trajectory clock by ``dt`` [s] (the scaled period) and switch if due."""
        if self.clock is not None:
            self.clock += dt
            self._switch()

    @property
    def done(self) -> bool:
        """True once the clock is past the end of the last trajectory (and of its switch blend)."""
        tr = self.active
        return (tr is not None and len(self._queue) == 1 and self.clock >= tr.t0 + tr.duration
                and (self._blend is None or self.clock >= self._blend.end))

    def clear(self) -> None:
        """Forget the plan (manual mode takes over)."""
        self.clock = None
        self._queue = []
        self._blend = None
