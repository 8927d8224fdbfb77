"""Direction-aware slow-down near obstacles: a scale term ramping the task down while a sensor
approaches an obstacle (``slow_distance``, ``stop_distance``, ``approach_speed_min`` of the
controller schema)."""
from __future__ import annotations

from boom_core.control.params import ControllerParams
from boom_core.control.status import ControlStatus
from boom_core.control.terms.base import ScaleTerm, StepState
from boom_core.robot.model import BoomModel


def obstacle_scale(clearance: float, rate: float, slow: float, stop: float, approach_speed: float = 0.0) -> float:
    """Direction-aware task scale of one sensor: :math:`\\mathrm{clip}((c - d_{stop})/(d_{slow} - d_{stop}), 0, 1)`
    where the clearance c [m] is below :math:`d_{slow}` *and* decreasing (:math:`\\dot d = n_i^T J_i \\dot q <`
    ``-approach_speed`` [m/s]); 1 otherwise (moving away, standing, or far)."""
    if slow <= 0.0 or clearance >= slow or rate >= -approach_speed:
        return 1.0
    ramp = (clearance - stop) / (slow - stop)
    return max(ramp, 0.0)


class ObstacleSlowdown(ScaleTerm):
    """The slow-down zone: the smallest :func:`obstacle_scale` over the near sensors and link capsule
    points (1 without any); the stop zone is :class:`~.protective_stop.ProtectiveStop`."""

    name = 'obstacle'
    status = ControlStatus.DECELERATE_NEAR_OBSTACLE

    def __init__(self, n_points: int, slow: float, stop: float, approach_speed: float):
        self._args = ((slow,) * n_points, (stop,) * n_points, (approach_speed,) * n_points)

    @classmethod
    def build(cls, model: BoomModel, params: ControllerParams) -> ObstacleSlowdown:
        # every sensor and every link capsule may be near
        return cls(len(model.sensors) + len(model.link_names), params.slow_distance, params.stop_distance,
                   params.approach_speed_min)

    def scale(self, state: StepState) -> float:
        near = state.near
        if near is None:
            return 1.0
        return min(map(obstacle_scale, near.clearance, near.rate, *self._args))
