"""The task of eq. 3: the commanded TCP acceleration, and the time scale it runs at.

* :class:`TrackingTask`: PD on the TCP pose (world frame) on the time-scaled reference,

  .. math::

      \\ddot w_{cmd} = s^2\\ddot w + \\dot s\\,\\dot w + s K_p e + K_d (s\\,\\dot w - \\dot w_{meas}),\\quad
      e = [p_{des} - p;\\ \\log(R_{des}R^T)],\\quad \\dot w_{meas} = J\\dot q,

  with :math:`(w, \\dot w, \\ddot w)` the setpoint at the trajectory time :math:`\\tau` and the task
  (time) scale :math:`s = d\\tau/dt`; without a setpoint it holds the TCP pose latched at the first
  such step (HOLD). s = 1 is the plain PD with feed-forward, s = 0 brakes the TCP
  (:math:`\\ddot w_{cmd} = -K_d\\dot w_{meas}`). The gains are blended (:func:`blended_gains`)
  from the rest gains :math:`f K_p,\\ \\sqrt f K_d` (same damping ratio) for a setpoint at rest to
  :math:`K_p, K_d` once the setpoint moves at ``rest_gain_speed``: the stiff gains remove the
  drives' lag in motion, at rest they made the loop hunt (a 0.3 mm/s residual in lockstep, 0.5-2
  mm/s on the graph, where the soft ones settle to 0.01 mm/s).
* :class:`TwistTask` (manual mode): :math:`\\ddot w_{cmd} = K_v (s\\,\\dot w_{cmd} - \\dot w_{meas})`.
* :class:`TimeScale`: s follows the smallest scale request of the step with :math:`|\\dot s| \\le`
  ``scale_rate``, so that :math:`s^2\\ddot w + \\dot s\\dot w` is the acceleration of the reference whose
  clock the callers advance by ``task_scale * dt``.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from boom_core.control.params import ControllerParams
from boom_core.control.status import ControlStatus
from boom_core.control.terms.base import StepState
from boom_core.geometry.tcp_state import TcpState


def tcp_error(p_des: np.ndarray, rot_des: np.ndarray, p: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """Pose error :math:`e = [p_{des} - p;\\ \\log(R_{des} R^T)]` (world; rotation vector) [m, rad], (6,).

    The log map is pinocchio's ``log3`` (C++, ~0.3 us; tested against
    :func:`boom_core.geometry.orientation.log_so3`).
    """
    return np.concatenate((p_des - p, pin.log3(rot_des @ rot.T)))


class TaskResult(NamedTuple):
    """``acceleration`` (6,) the commanded TCP acceleration :math:`\\ddot w_{cmd}` [m/s^2, rad/s^2];
    ``status`` OK or HOLD; ``pos_error`` [m] / ``rot_error`` [rad] norms of the pose error (None in
    manual mode)."""

    acceleration: np.ndarray
    status: ControlStatus
    pos_error: float | None = None
    rot_error: float | None = None


def blended_gains(kp: np.ndarray, kd: np.ndarray, fraction: float, rest_speed: float,
                  speed: float) -> tuple[np.ndarray, np.ndarray]:
    """The PD gains for a setpoint moving at ``speed`` [m/s or rad/s, the larger of the two]:

    .. math:: b = \\min(1, v / v_{rest}),\\quad K_p' = (f + b(1 - f)) K_p,\\quad
              K_d' = (\\sqrt f + b(1 - \\sqrt f)) K_d

    (f = ``fraction``, :math:`v_{rest}` = ``rest_speed``; at rest :math:`K_d'/(2\\sqrt{K_p'})` keeps
    the damping ratio of :math:`K_p, K_d`). ``rest_speed`` <= 0 or ``fraction`` 1: :math:`K_p, K_d`."""
    if rest_speed <= 0.0 or fraction >= 1.0 or speed >= rest_speed:
        return kp, kd
    b = speed / rest_speed
    root = math.sqrt(fraction)
    return (fraction + b * (1.0 - fraction)) * kp, (root + b * (1.0 - root)) * kd


class TrackingTask:
    """PD tracking of a :class:`TcpState` on the time-scaled reference (module docstring); keeps the
    latched hold pose between steps (:meth:`reset` forgets it)."""

    def __init__(self):
        self._hold: TcpState | None = None

    def configure(self, params: ControllerParams) -> None:
        self.kp_full, self.kd_full = params.kp, params.kd
        self.rest_fraction, self.rest_speed = params.rest_gain_fraction, params.rest_gain_speed

    def reset(self) -> None:
        self._hold = None

    def acceleration(self, state: StepState, target: TcpState | None, s: float, s_dot: float) -> TaskResult:
        """:math:`\\ddot w_{cmd}` for the checked setpoint ``target`` (None: hold the latched pose)."""
        kin = state.kin
        status = ControlStatus.OK
        if target is None:
            if self._hold is None:
                self._hold = TcpState.at_rest(kin.tcp_position(), kin.tcp_rotation())
            target, status = self._hold, ControlStatus.HOLD
        else:
            self._hold = None
        err = tcp_error(target.p, target.R, kin.tcp_position(), kin.tcp_rotation())
        vel = target.twist
        v0, v1, v2, w0, w1, w2 = vel.tolist()
        speed = s * math.sqrt(max(v0 * v0 + v1 * v1 + v2 * v2, w0 * w0 + w1 * w1 + w2 * w2))
        kp, kd = blended_gains(self.kp_full, self.kd_full, self.rest_fraction, self.rest_speed, speed)
        if s == 1.0 and s_dot == 0.0:
            acc = target.twist_rate + kp * err + kd * (vel - state.wd_meas)
        else:
            acc = (s * s) * target.twist_rate + s_dot * vel + s * (kp * err) + kd * (s * vel - state.wd_meas)
        e0, e1, e2, e3, e4, e5 = err.tolist()
        return TaskResult(acc, status, math.sqrt(e0 * e0 + e1 * e1 + e2 * e2), math.sqrt(e3 * e3 + e4 * e4 + e5 * e5))


class TwistTask:
    """Manual mode: a commanded TCP twist :math:`\\dot w_{cmd}` [v (3) m/s; omega (3) rad/s] (world),
    :math:`\\ddot w_{cmd} = K_v (s\\,\\dot w_{cmd} - \\dot w_{meas})`."""

    def configure(self, params: ControllerParams) -> None:
        self.kv = params.kv

    def acceleration(self, state: StepState, twist: np.ndarray, s: float) -> TaskResult:
        return TaskResult(self.kv * (s * twist - state.wd_meas), ControlStatus.OK)


def limit_twist(twist: np.ndarray, vel: float, ang_vel: float) -> np.ndarray:
    """``twist`` (6,) with :math:`|v| \\le` vel [m/s] and :math:`|\\omega| \\le` ang_vel [rad/s] (directions kept)."""
    v, w = twist[:3], twist[3:]
    nv, nw = float(np.linalg.norm(v)), float(np.linalg.norm(w))
    if nv > vel:
        v = v * (vel / nv)
    if nw > ang_vel:
        w = w * (ang_vel / nw)
    return np.concatenate((v, w))


class TimeScale:
    """The task (time) scale s in [0, 1] and its rate (module docstring); starts at 1."""

    def __init__(self):
        self.s = 1.0

    def configure(self, params: ControllerParams) -> None:
        self.rate = params.scale_rate

    def reset(self) -> None:
        self.s = 1.0

    def follow(self, target: float, dt: float) -> tuple[float, float]:
        """(s, s_dot) of this step: the last s moved towards ``target`` by at most ``rate * dt``."""
        step = self.rate * dt
        prev = s = self.s
        s = target if abs(target - s) <= step else (s + step if target > s else s - step)
        self.s = s
        return s, (s - prev) / dt

    def stop(self) -> tuple[float, float]:
        """A stop at once (protective stop, path tolerance): s = 0 in this step, fed forward as
        :math:`\\dot s = 0` (the reference's own velocity is not braked by a feed-forward jump);
        it ramps up again at ``rate`` afterwards."""
        self.s = 0.0
        return 0.0, 0.0

    def decay(self, dt: float) -> None:
        """During a brake (the trajectory clock stops) s decays at its rate limit: a brief brake resumes
        at almost full speed, a long one (the boom at rest) ramps up from 0."""
        self.s = max(0.0, self.s - self.rate * dt)
