"""Self-motion damping: a nullspace term :math:`a = -D\\dot q` (paper-notes item 4;
``nullspace_damping`` of the controller schema)."""
from __future__ import annotations

import numpy as np

from boom_core.control.params import ControllerParams
from boom_core.control.terms.base import NullspaceTerm, StepState
from boom_core.robot.model import BoomModel


def damping_acceleration(qd: np.ndarray, gain: np.ndarray | float) -> np.ndarray:
    """Self-motion damping :math:`a = -D\\dot q` (paper-notes item 4) [m/s^2 or rad/s^2], shape (n,)."""
    return -np.asarray(gain, dtype=float) * np.asarray(qd, dtype=float)


class NullspaceDamping(NullspaceTerm):
    """:math:`a = -D\\dot q` (:func:`damping_acceleration`), enters p as P a."""

    name = 'damping'
    kind = 'acceleration'

    def __init__(self, gain: np.ndarray):
        self.neg_gain = -np.asarray(gain, dtype=float)

    @classmethod
    def build(cls, model: BoomModel, params: ControllerParams) -> NullspaceDamping:
        return cls(params.nullspace_damping)

    def evaluate(self, state: StepState) -> np.ndarray:
        return self.neg_gain * state.qd
