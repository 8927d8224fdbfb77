"""What a term of the control law sees, and the two interfaces it can implement.

One control step (:class:`boom_core.control.controller.Controller`) builds a :class:`StepState`
and asks every registered term (:mod:`boom_core.control.terms`) for its contribution:

* a :class:`NullspaceTerm` adds to the weighting vector p of eq. 3, either as a desired joint
  acceleration a (``kind = 'acceleration'``, enters as :math:`P a`, so the cost becomes
  :math:`\\tfrac12\\|\\ddot q - a\\|_P^2` + const) or as a generalised force (``kind = 'force'``,
  added as is, like eq. 4's repulsion);
* a :class:`ScaleTerm` asks for a task (time) scale in [0, 1]; the step follows the smallest
  request (rate-limited, :class:`boom_core.control.task.TimeScale`) and reports the term's
  ``status`` while its request is below 1.

A term is built from the model and the parameters (``build``) and rebuilt when they change.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from boom_core.control.params import ControllerParams
from boom_core.control.redundancy import KktFactor
from boom_core.control.status import ControlStatus
from boom_core.robot.kinematics import Kinematics
from boom_core.robot.model import BoomModel


@dataclass(slots=True)
class NearSensors:
    """The points close to an obstacle in one step: the proximity sensors, then the closest points of
    the link capsules (:meth:`boom_core.world.proximity.ProximityWorld.link_distances`).
    ``indices`` (k,): a sensor index i < ns, or ns + l for the capsule of link l; ``clearance`` (k,)
    [m], ``rows`` (k, 12) their directional Jacobians :math:`n_i^T J_i` (:math:`n_i` the unit vector
    obstacle -> point) and ``rate`` (k,) [m/s] = rows @ qd, the rate of change of each clearance
    (< 0: approaching). The first ``repel`` entries (the sensors, then the capsule points of the links
    without a sensor: wrist and tool) carry eq. 4's repulsion; every entry counts for the slow-down
    and the protective stop."""

    indices: list[int]
    clearance: list[float]
    rows: np.ndarray
    rate: list[float]
    repel: int = -1

    def __post_init__(self):
        if self.repel < 0:
            self.repel = len(self.indices)


@dataclass(slots=True)
class StepState:
    """The measured state of one step as every term reads it (read-only by convention).

    ``q``, ``qd`` (12,); ``kin`` updated at (q, qd); ``jac`` (6, 12) TCP Jacobian, ``bias`` (6,)
    :math:`\\dot J\\dot q`, ``wd_meas`` (6,) = J qd; ``factor`` the eq. 3 factorisation at (P, J) (its
    ``sigma_min`` is the rank monitor); ``near`` the sensors close to an obstacle (None: none or no
    sensor data); ``dt`` [s] the period.
    """

    q: np.ndarray
    qd: np.ndarray
    kin: Kinematics
    jac: np.ndarray
    bias: np.ndarray
    wd_meas: np.ndarray
    factor: KktFactor
    near: NearSensors | None
    dt: float


class NullspaceTerm:
    """A term of p (module docstring). Implement :meth:`build` and :meth:`evaluate`."""

    name: ClassVar[str]
    kind: ClassVar[str]            # 'acceleration' or 'force'

    @classmethod
    def build(cls, model: BoomModel, params: ControllerParams) -> NullspaceTerm:
        raise NotImplementedError

    def evaluate(self, state: StepState) -> np.ndarray | None:
        """This term's a [m/s^2 | rad/s^2] or generalised force (12,) in this step; None: nothing."""
        raise NotImplementedError


class ScaleTerm:
    """A task-scale request (module docstring). Implement :meth:`build` and :meth:`scale`."""

    name: ClassVar[str]
    status: ClassVar[ControlStatus]

    @classmethod
    def build(cls, model: BoomModel, params: ControllerParams) -> ScaleTerm:
        raise NotImplementedError

    def scale(self, state: StepState) -> float:
        """The requested task scale in [0, 1] (1: no slow-down)."""
        raise NotImplementedError
