"""The protective stop: the controller's own stop zone around every sensor and link capsule, the one
owner of the decision to stop for an obstacle (Nav2 collision_monitor is the model).

It does not depend on the planner: it reads the latest proximity data of the step (the sensors and
the closest point of every link capsule, :class:`~.base.NearSensors`) and the measured state. Zones:

* slow-down zone: :class:`~.obstacle_slowdown.ObstacleSlowdown` (``slow_distance`` ->
  ``stop_distance``, rate-limited time scale);
* stop zone (this unit): a point with clearance

  .. math:: c_i < d_{stop} + T\\,\\max(0, -\\dot c_i),\\qquad \\dot c_i = \\min(n_i^T J_i\\dot q,\\ n_i^T J_i\\dot q_{nom})

  (``protective_stop_distance`` :math:`d_{stop}`, the time-to-collision horizon
  ``protective_stop_time`` T) whose clearance decreases faster than ``approach_speed_min`` under
  the measured motion or under the intended one, :math:`\\dot q_{nom} = J^\\#\\dot w_{nom}` (the
  P-weighted pseudo-inverse of eq. 3's factorisation applied to the setpoint's twist or the manual
  twist), stops the task at once: the time scale drops to 0 in this step (the trajectory clock
  stops, the TCP brakes, :math:`\\ddot w_{cmd} = -K_d\\dot w_{meas}`), the nullspace terms (eq. 4
  repulsion) keep acting, status PROTECTIVE_STOP.

Motion away stays allowed: a point whose measured and intended clearance rates are both >=
``-approach_speed_min`` does not stop, so a setpoint (or twist) leading away from the obstacle
moves the boom as soon as the braking is over; standing still inside the zone is not a stop either.
"""
from __future__ import annotations

import numpy as np

from boom_core.control.params import ControllerParams
from boom_core.control.status import ControlStatus
from boom_core.control.terms.base import StepState
from boom_core.robot.model import BoomModel


def stop_zone_entry(clearance: float, rate: float, distance: float, horizon: float, approach_speed: float) -> bool:
    """True when a point with ``clearance`` [m] and clearance rate ``rate`` [m/s] (the smaller of the
    measured and the intended one) is in the stop zone (module docstring)."""
    if distance <= 0.0 or rate >= -approach_speed:
        return False
    return clearance < distance - horizon * rate


class ProtectiveStop:
    """The stop zone (module docstring): :meth:`check` -> the index into ``state.near`` of the point
    that stops the task, or None."""

    name = 'protective_stop'
    status = ControlStatus.PROTECTIVE_STOP

    def __init__(self, distance: float, horizon: float, approach_speed: float, reach: float):
        self.distance, self.horizon, self.approach_speed = distance, horizon, approach_speed
        #: the largest clearance that can be in the zone at the TCP speed limit (cheap pre-check)
        self.reach = reach

    @classmethod
    def build(cls, model: BoomModel, params: ControllerParams) -> ProtectiveStop:
        v = float(model.tcp_limits['vel'])
        return cls(params.protective_stop_distance, params.protective_stop_time, params.approach_speed_min,
                   params.protective_stop_distance + params.protective_stop_time * 4.0 * v)

    def check(self, state: StepState, nominal_qd: np.ndarray | None) -> int | None:
        """The first near point in the stop zone, or None. ``nominal_qd`` (12,): the intended joint
        velocity (None: only the measured motion counts)."""
        near = state.near
        if near is None or self.distance <= 0.0 or min(near.clearance) >= self.reach:
            return None
        nominal = (near.rows @ nominal_qd).tolist() if nominal_qd is not None else near.rate
        for k, (c, r, rn) in enumerate(zip(near.clearance, near.rate, nominal)):
            if stop_zone_entry(c, min(r, rn), self.distance, self.horizon, self.approach_speed):
                return k
        return None
