"""The terms around eq. 3, each one small unit with one interface (:mod:`.base`), and their registry.

Adding a term = one new module implementing :class:`~.base.NullspaceTerm` or
:class:`~.base.ScaleTerm` (and its parameters in the controller schema) plus one entry below;
:class:`boom_core.control.controller.Controller` builds every registered term and adds them up.
"""
from __future__ import annotations

import numpy as np

from boom_core.control.params import ControllerParams
from boom_core.control.terms.base import NearSensors, NullspaceTerm, ScaleTerm, StepState
from boom_core.control.terms.damping import NullspaceDamping
from boom_core.control.terms.joint_limits import JointLimitPotential
from boom_core.control.terms.obstacle_slowdown import ObstacleSlowdown
from boom_core.control.terms.repulsion import ObstacleRepulsion
from boom_core.control.terms.singularity_slowdown import SingularitySlowdown
from boom_core.robot.model import BoomModel

#: the terms of p, in summation order
NULLSPACE_TERMS: tuple[type[NullspaceTerm], ...] = (JointLimitPotential, NullspaceDamping, ObstacleRepulsion)
#: the task-scale requests (the step follows the smallest)
SCALE_TERMS: tuple[type[ScaleTerm], ...] = (ObstacleSlowdown, SingularitySlowdown)

__all__ = ['NULLSPACE_TERMS', 'SCALE_TERMS', 'NearSensors', 'NullspaceTerm', 'PTerms', 'ScaleTerm', 'StepState']


class PTerms:
    """The registered nullspace terms of one parameter set, assembled into p.

    .. math::

        p = P \\sum_{acceleration\\ terms} a_i + \\sum_{force\\ terms} f_j

    (the cost of eq. 3 is then :math:`\\tfrac12\\|\\ddot q - \\sum a_i\\|_P^2 - \\sum f_j^T\\ddot q` + const).
    """

    def __init__(self, model: BoomModel, params: ControllerParams, p_diag: np.ndarray,
                 registry: tuple[type[NullspaceTerm], ...] = NULLSPACE_TERMS):
        terms = [cls.build(model, params) for cls in registry]
        self.terms = terms
        self._accelerations = [t.evaluate for t in terms if t.kind == 'acceleration']
        self._forces = [t.evaluate for t in terms if t.kind == 'force']
        unknown = [t.name for t in terms if t.kind not in ('acceleration', 'force')]
        if unknown:
            raise TypeError(f'nullspace term(s) {unknown}: kind must be "acceleration" or "force"')
        self.p_diag = p_diag

    def assemble(self, state: StepState) -> np.ndarray:
        """p (12,) of this step."""
        acc = None
        for evaluate in self._accelerations:
            a = evaluate(state)
            if a is not None:
                acc = a if acc is None else acc + a
        p = self.p_diag * acc if acc is not None else np.zeros_like(self.p_diag)
        for evaluate in self._forces:
            f = evaluate(state)
            if f is not None:
                p += f
        return p
