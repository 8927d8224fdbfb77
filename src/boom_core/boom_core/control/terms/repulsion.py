"""Eq. 4 repulsion: a nullspace term, the generalised force of Khatib's potential at every sensor
near an obstacle, through the sensors' own Jacobians (paper-notes item 3; ``repulsion_gain``,
``influence_distance``, ``repulsion_min_distance`` of the controller schema)."""
from __future__ import annotations

import numpy as np

from boom_core.control.params import ControllerParams
from boom_core.control.terms.base import NullspaceTerm, StepState
from boom_core.robot.model import BoomModel


def khatib_potential(d: np.ndarray, d0: float, gain: np.ndarray | float) -> np.ndarray:
    """Khatib's potential per sensor :math:`U_i = \\tfrac12 k_i (1/d_i - 1/d_0)^2` for :math:`d_i < d_0`, else 0."""
    d = np.asarray(d, dtype=float)
    inside = d < d0
    safe = np.where(inside, d, d0)
    return np.where(inside, 0.5 * np.broadcast_to(gain, d.shape) * (1.0 / safe - 1.0 / d0) ** 2, 0.0)


def repulsion_kappa(d: np.ndarray, d0: float, gain: float, d_min: float) -> np.ndarray:
    """Eq. 4 magnitude :math:`\\kappa_i = k (1/d_i - 1/d_0)/d_i^2` for :math:`d_i < d_0` (= :math:`-dU_i/dd_i`).

    :math:`d_i` is floored at ``d_min`` > 0 so that :math:`\\kappa` stays finite as
    :math:`d \\to 0` (the cap is :math:`\\kappa(d_{min})`). Shape (ns,); evaluated on Python floats
    (a few near sensors per step).
    """
    inv_d0 = 1.0 / d0
    out = []
    for di in np.asarray(d, dtype=float).tolist():
        di = max(di, d_min)
        out.append(gain * (1.0 / di - inv_d0) / (di * di) if di < d0 else 0.0)
    return np.array(out)


def repulsion_term(rows: np.ndarray, d: np.ndarray, d0: float, gain: float, d_min: float) -> np.ndarray:
    """Eq. 4 with the sensors' own Jacobians (paper-notes item 3):
    :math:`p_{ext} = \\sum_i J_i^T (\\kappa_i n_i) = \\sum_i \\kappa_i (n_i^T J_i)` = :math:`-\\nabla_q \\sum_i U_i`.

    :param rows: (ns, n) the sensors' directional Jacobians :math:`n_i^T J_i`, with :math:`J_i` (3, n) the
        linear Jacobian of sensor point i and :math:`n_i` the unit vector from the obstacle to the sensor
        (away from it); row i times :math:`\\dot q` is the rate of change of distance i.
    :param d: (ns,) distances [m]; the result is (n,).
    """
    kappa = repulsion_kappa(d, d0, gain, d_min)
    return kappa @ rows


class ObstacleRepulsion(NullspaceTerm):
    """:math:`p_{ext} = \\sum_i \\kappa_i (n_i^T J_i)` over the near sensors and the closest capsule
    points of the links without a sensor (``NearSensors.repel``; :func:`repulsion_term`), added to p
    as a generalised force."""

    name = 'repulsion'
    kind = 'force'

    def __init__(self, d0: float, gain: float, d_min: float):
        self.d0, self.gain, self.d_min = d0, gain, d_min

    @classmethod
    def build(cls, model: BoomModel, params: ControllerParams) -> ObstacleRepulsion:
        return cls(params.influence_distance, params.repulsion_gain, params.repulsion_min_distance)

    def evaluate(self, state: StepState) -> np.ndarray | None:
        near = state.near
        if near is None or near.repel == 0:
            return None
        k = near.repel
        if k == len(near.indices):
            return repulsion_term(near.rows, near.clearance, self.d0, self.gain, self.d_min)
        return repulsion_term(near.rows[:k], near.clearance[:k], self.d0, self.gain, self.d_min)
