"""Rigid-body dynamics of the boom in actuator coordinates (pinocchio RNEA / ABA / CRBA).

The chain is the pinocchio model of :func:`boom_core.robot.kinematics.build_pinocchio_model` (one
description: config/boom.yaml, solid-cylinder link inertias) plus the payload, a point mass at
``com`` in the TCP link frame. Its joint coordinates :math:`\\theta` relate to the actuator
coordinates :math:`q` (eq. 1 order) through the triangle linkages (diagonal, one joint each):

.. math::

    \\dot\\theta = T\\dot q, \\qquad \\ddot\\theta = T\\ddot q + c, \\qquad
    T_i = \\frac{d\\theta_i}{ds_i}, \\quad c_i = \\frac{d^2\\theta_i}{ds_i^2}\\dot s_i^2

(:math:`T_i = 1`, :math:`c_i = 0` for s6 and beta1..beta6). By virtual work the actuator forces
:math:`F` (cylinder force [N], motor / rotary actuator torque [N m]) and the joint torques are
related by :math:`\\tau = T^{-1} F` (joint torque = cylinder force x ds/dtheta), so with
:math:`M_\\theta, h_\\theta` of the chain

.. math::

    F = T\\,(M_\\theta(\\theta)(T\\ddot q + c) + h_\\theta(\\theta, \\dot\\theta))     \\quad\\text{(inverse, RNEA)}

    \\ddot q = T^{-1}(\\mathrm{ABA}(\\theta, \\dot\\theta, T^{-1}F) - c)              \\quad\\text{(forward, ABA)}

and the mass matrix in actuator coordinates is :math:`M_q = T M_\\theta T` (CRBA). Gravity
:math:`g = 9.81\\ m/s^2` along -z of "world". Shapes: q, qd, qdd, F (12,) in eq. 1 order.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from boom_core.robot.kinematics import build_pinocchio_model
from boom_core.robot.linkage import transmission_lists
from boom_core.robot.model import JOINT_NAMES, LINKAGE_NAMES, BoomModel, Payload


class RigidBodyDynamics:
    """Inverse and forward dynamics of one :class:`BoomModel` with a settable payload (module doc).

    Holds its own pinocchio model and data (not thread-safe; one instance per user).
    """

    def __init__(self, model: BoomModel, payload: Payload | None = None):
        self.model = model
        self.pin_model = build_pinocchio_model(model)
        self.data = self.pin_model.createData()
        coords = [j.coordinate for j in model.chain]
        if [c for c in coords if c in LINKAGE_NAMES] != list(LINKAGE_NAMES):
            raise ValueError('the chain must visit s1..s5 in order')
        #: chain joint k <- actuator coordinate actuator_of_chain[k]
        self.actuator_of_chain = np.array([JOINT_NAMES.index(c) for c in coords])
        #: actuator coordinate i <- chain joint chain_of_actuator[i]
        self.chain_of_actuator = np.argsort(self.actuator_of_chain)
        self._payload_joint = [k + 1 for k, j in enumerate(model.chain) if j.link == model.tcp_link][0]
        self._link_inertia = self.pin_model.inertias[self._payload_joint].copy()
        self._n_link = len(LINKAGE_NAMES)
        self._zero_tail = [0.0] * (len(JOINT_NAMES) - self._n_link)
        self.payload = None
        self.set_payload(payload if payload is not None else model.payload or Payload(0.0, model.tcp_offset))

    def set_payload(self, payload: Payload) -> None:
        """Carry ``payload`` from now on (a point mass added to the TCP link's inertia)."""
        if not isinstance(payload, Payload):
            raise TypeError(f'set_payload: expected a Payload, got {payload!r}')
        extra = pin.Inertia(payload.mass, np.asarray(payload.com, dtype=float), np.zeros((3, 3)))
        self.pin_model.inertias[self._payload_joint] = self._link_inertia + extra
        self.payload = payload

    # ------------------------------------------------------------- coordinates
    def joint_state(self, q, qd=None):
        """Chain-ordered :math:`(\\theta, \\dot\\theta)` and the actuator-ordered :math:`(T, c)` (12,) each.

        ``qd`` None: :math:`\\dot\\theta = 0` and :math:`c = 0`. Transmission on floats (k = 5)."""
        ql = np.asarray(q, dtype=float).tolist()
        n = self._n_link
        th, d1, d2 = transmission_lists(self.model.linkages, ql[:n])
        scale = np.array(d1 + [1.0] * (len(ql) - n))
        theta = np.array(th + ql[n:])[self.actuator_of_chain]
        if qd is None:
            return theta, None, scale, None
        qdl = np.asarray(qd, dtype=float).tolist()
        c = np.array([a * b * b for a, b in zip(d2, qdl)] + self._zero_tail)
        thd = (scale * np.asarray(qd, dtype=float))[self.actuator_of_chain]
        return theta, thd, scale, c

    # ---------------------------------------------------------------- dynamics
    def inverse(self, q, qd, qdd) -> np.ndarray:
        """Actuator forces :math:`F = T(M_\\theta(T\\ddot q + c) + h_\\theta)` (12,) [N | N m]."""
        theta, thd, scale, c = self.joint_state(q, qd)
        thdd = (scale * np.asarray(qdd, dtype=float) + c)[self.actuator_of_chain]
        tau = pin.rnea(self.pin_model, self.data, theta, thd, thdd)
        return scale * tau[self.chain_of_actuator]

    def gravity(self, q) -> np.ndarray:
        """Actuator forces that hold the boom at rest at q: :math:`F_g = T g_\\theta(\\theta)` (12,)."""
        theta, _, scale, _ = self.joint_state(q)
        return scale * pin.computeGeneralizedGravity(self.pin_model, self.data, theta)[self.chain_of_actuator]

    def forward(self, q, qd, force, state=None) -> np.ndarray:
        """Actuator accelerations :math:`\\ddot q = T^{-1}(ABA(\\theta, \\dot\\theta, T^{-1}F) - c)` (12,).

        ``state``: the :meth:`joint_state` of (q, qd) when already known."""
        theta, thd, scale, c = state if state is not None else self.joint_state(q, qd)
        tau = (np.asarray(force, dtype=float) / scale)[self.actuator_of_chain]
        thdd = pin.aba(self.pin_model, self.data, theta, thd, tau)
        return (thdd[self.chain_of_actuator] - c) / scale

    def forward_locked(self, q, qd, force, locked: np.ndarray, state=None) -> np.ndarray:
        """:meth:`forward` with the actuators ``locked`` (bool (12,)) held at rest (jammed):
        :math:`\\ddot q_l = 0`, the free ones from :math:`M_{ff}\\ddot\\theta_f = \\tau_f - h_f`
        (CRBA + non-linear effects; the locked joints have :math:`\\dot\\theta = \\ddot\\theta = 0`)."""
        theta, thd, scale, c = state if state is not None else self.joint_state(q, qd)
        tau = (np.asarray(force, dtype=float) / scale)[self.actuator_of_chain]
        pm, data = self.pin_model, self.data
        mass = pin.crba(pm, data, theta)
        mass = np.triu(mass) + np.triu(mass, 1).T
        bias = pin.nonLinearEffects(pm, data, theta, thd)
        free = ~np.asarray(locked, dtype=bool)[self.actuator_of_chain]
        thdd = np.zeros(len(theta))
        if free.any():
            thdd[free] = np.linalg.solve(mass[np.ix_(free, free)], (tau - bias)[free])
        qdd = (thdd[self.chain_of_actuator] - c) / scale
        qdd[np.asarray(locked, dtype=bool)] = 0.0
        return qdd

    def linearised(self, q, qd, locked: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """:math:`(M_q^{-1}, b_q)` at (q, qd) such that :math:`\\ddot q = M_q^{-1}(F - b_q)`, with
        :math:`b_q = T(M_\\theta c + h_\\theta)` the actuator forces of zero acceleration (RNEA) and
        :math:`M_q^{-1} = T^{-1}M_\\theta^{-1}T^{-1}` (pinocchio's Minverse). ``locked`` (bool (12,)):
        the inverse of the free block of :math:`M_q`, zero rows and columns for the locked actuators
        (as :meth:`forward_locked`, whose locked velocities must be 0)."""
        theta, thd, scale, c = self.joint_state(q, qd)
        pm, data = self.pin_model, self.data
        coa = self.chain_of_actuator
        bias = scale * pin.rnea(pm, data, theta, thd, c[self.actuator_of_chain])[coa]
        inv_t = 1.0 / scale
        if locked is None or not np.any(locked):
            minv = pin.computeMinverse(pm, data, theta)
            minv = np.triu(minv) + np.triu(minv, 1).T
            return inv_t[:, None] * minv[np.ix_(coa, coa)] * inv_t[None, :], bias
        mass = pin.crba(pm, data, theta)
        mass = np.triu(mass) + np.triu(mass, 1).T
        m_q = scale[:, None] * mass[np.ix_(coa, coa)] * scale[None, :]
        free = ~np.asarray(locked, dtype=bool)
        minv = np.zeros((len(scale), len(scale)))
        if free.any():
            minv[np.ix_(free, free)] = np.linalg.inv(m_q[np.ix_(free, free)])
        return minv, bias

    def mass_matrix(self, q) -> np.ndarray:
        """:math:`M_q = T M_\\theta T` (12, 12) in actuator coordinates [kg | kg m^2 | mixed]."""
        theta, _, scale, _ = self.joint_state(q)
        mass = pin.crba(self.pin_model, self.data, theta)
        mass = np.triu(mass) + np.triu(mass, 1).T
        m = mass[np.ix_(self.chain_of_actuator, self.chain_of_actuator)]
        return scale[:, None] * m * scale[None, :]

    def kinetic_energy(self, q, qd) -> float:
        """:math:`\\frac12\\dot q^T M_q\\dot q` [J]."""
        qd = np.asarray(qd, dtype=float)
        return 0.5 * float(qd @ self.mass_matrix(q) @ qd)
