"""Inverse dynamics below the inverse kinematics (paper Fig. 9: IK -> inverse dynamics -> force control).

The controller's step (:class:`boom_core.control.controller.Controller`) gives the drive command
:math:`(q, \\dot q, \\ddot q)` (12,) each, eq. 1 order, with :math:`\\ddot q` from eq. 3. This unit adds
the actuator forces that realise it on the rigid boom with the controller's payload estimate:

.. math::

    F = T\\,\\big(M_\\theta(\\theta)(T\\ddot q + c) + h_\\theta(\\theta, \\dot\\theta)\\big)

(:meth:`boom_core.robot.dynamics.RigidBodyDynamics.inverse`: RNEA on the chain, joint torques mapped
through the linkage transmissions, F [N] for s1..s6, [N m] for beta1..beta6). It is evaluated on
the commanded state (the reference the drives track), so the feedforward is smooth whatever the
measurement noise. It is sent as ``JointTrajectoryPoint.effort`` of /drive/command
(docs/interfaces.md); the drives' force loops realise it (boom_core.plant.hydraulics).
The estimate knows the rigid bodies and the payload estimate only (no friction, no oil).
"""
from __future__ import annotations

import math

import numpy as np

from boom_core.robot.dynamics import RigidBodyDynamics
from boom_core.robot.model import BoomModel, Payload


class InverseDynamics:
    """Feedforward actuator forces of drive commands (module doc); one instance per caller."""

    def __init__(self, model: BoomModel, payload: Payload | None = None):
        self.dynamics = RigidBodyDynamics(model, payload)

    @property
    def payload(self) -> Payload:
        """The payload estimate in use."""
        return self.dynamics.payload

    def set_payload(self, payload: Payload) -> None:
        """Use the payload estimate ``payload`` from now on (e.g. the controller's parameter changed)."""
        self.dynamics.set_payload(payload)

    def effort(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray | None:
        """Actuator forces (12,) [N | N m] for the command (q, qd, qdd); None when not finite (a drive
        then receives no feedforward rather than a NaN)."""
        force = self.dynamics.inverse(q, qd, qdd)
        return force if math.isfinite(float(force @ force)) else None
