"""Slow-down near rank loss of the weighted TCP Jacobian: a scale term on the rank monitor
:math:`\\sigma_{min}(J P^{-1/2})` of eq. 3's factorisation (``singular_threshold``,
``singular_scale_min`` of the controller schema; the task damping itself is part of the KKT solve,
:func:`boom_core.control.redundancy.singular_damping`)."""
from __future__ import annotations

from boom_core.control.params import ControllerParams
from boom_core.control.status import ControlStatus
from boom_core.control.terms.base import ScaleTerm, StepState
from boom_core.robot.model import BoomModel


def singularity_scale(sigma_min: float, threshold: float, scale_min: float) -> float:
    """Task scale near rank loss: 1 above the threshold, ramping linearly to ``scale_min`` (> 0) at
    :math:`\\sigma = 0`: :math:`s = s_{min} + (1 - s_{min})\\,\\sigma/\\sigma_0` for :math:`\\sigma < \\sigma_0`."""
    if threshold <= 0.0 or sigma_min >= threshold:
        return 1.0
    return scale_min + (1.0 - scale_min) * sigma_min / threshold


class SingularitySlowdown(ScaleTerm):
    """:func:`singularity_scale` of the step's :math:`\\sigma_{min}`."""

    name = 'singularity'
    status = ControlStatus.DECELERATE_NEAR_SINGULARITY

    def __init__(self, threshold: float, scale_min: float):
        self.threshold, self.scale_min = threshold, scale_min

    @classmethod
    def build(cls, model: BoomModel, params: ControllerParams) -> SingularitySlowdown:
        return cls(params.singular_threshold, params.singular_scale_min)

    def scale(self, state: StepState) -> float:
        return singularity_scale(state.factor.sigma_min, self.threshold, self.scale_min)
