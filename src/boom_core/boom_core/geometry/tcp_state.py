"""The TCP state ``[w, wd, wdd]`` in world (paper Fig. 9): the one type the planner samples its
trajectories into and the controller tracks.

:class:`TcpState`: time t [s] on its trajectory, position p (3,) [m], rotation R (3, 3) world <- tcp,
linear velocity v (3,) [m/s] and acceleration a (3,) [m/s^2], angular velocity omega (3,) [rad/s] and
acceleration omega_dot (3,) [rad/s^2]. :func:`checked_tcp_state` is the control loop's check of one
(never raises: None for anything malformed).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(slots=True, eq=False)
class TcpState:
    """One TCP state in world; see the module docstring for units and shapes.

    Treat as immutable (not frozen only because the 500 Hz loop builds one per step, and a frozen
    dataclass costs a microsecond more); ``==`` is identity (array fields).
    """

    t: float
    p: np.ndarray
    R: np.ndarray
    v: np.ndarray
    a: np.ndarray
    omega: np.ndarray
    omega_dot: np.ndarray
    #: [v; omega] and [a; omega_dot] when already stacked (set by :func:`checked_tcp_state`)
    _twists: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)

    @classmethod
    def at_rest(cls, p: Any, rot: Any, t: float = 0.0) -> TcpState:
        """A stationary state at pose (p, R) (velocities and accelerations zero)."""
        z, z6 = np.zeros(3), np.zeros(6)
        return cls(float(t), np.asarray(p, dtype=float), np.asarray(rot, dtype=float), z, z, z, z, (z6, z6))

    @property
    def twist(self) -> np.ndarray:
        """:math:`\\dot w = [v; \\omega]` (6,)."""
        return self._twists[0] if self._twists is not None else np.concatenate((self.v, self.omega))

    @property
    def twist_rate(self) -> np.ndarray:
        """:math:`\\ddot w = [a; \\dot\\omega]` (6,)."""
        return self._twists[1] if self._twists is not None else np.concatenate((self.a, self.omega_dot))


#: largest |R^T R - I| entry of an accepted rotation
ROTATION_TOLERANCE = 1e-6


def checked_tcp_state(state: Any) -> TcpState | None:
    """``state`` with float arrays when it is a :class:`TcpState` of the documented shapes, every
    entry finite (:math:`x\\cdot x` finite over all 24 numbers at once, as in
    :func:`boom_core.config.checks.finite_or_none`) and R a rotation (:math:`|R^TR - I| \\le 10^{-6}`
    entry-wise, det R > 0); None otherwise. ``t`` is not checked (the controller does not use it)."""
    if not isinstance(state, TcpState):
        return None
    p, rot, v, w, a, wd = state.p, state.R, state.v, state.omega, state.a, state.omega_dot
    try:                                          # arrays (the loop's case): their shape attributes
        shaped = p.shape == v.shape == w.shape == a.shape == wd.shape == (3,) and rot.shape == (3, 3)
        rot9 = rot.reshape(9) if shaped else None
    except AttributeError:                        # lists, tuples: the general shape
        shape = np.shape
        shaped = shape(p) == shape(v) == shape(w) == shape(a) == shape(wd) == (3,) and shape(rot) == (3, 3)
        rot9 = np.reshape(rot, 9) if shaped else None
    if not shaped:
        return None
    try:
        flat = np.concatenate((p, rot9, v, w, a, wd), dtype=float)
    except (TypeError, ValueError):
        return None
    if not math.isfinite(flat @ flat):
        return None
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = flat[3:12].tolist()
    gram = (r00 * r00 + r10 * r10 + r20 * r20 - 1.0, r01 * r01 + r11 * r11 + r21 * r21 - 1.0,
            r02 * r02 + r12 * r12 + r22 * r22 - 1.0, r00 * r01 + r10 * r11 + r20 * r21,
            r00 * r02 + r10 * r12 + r20 * r22, r01 * r02 + r11 * r12 + r21 * r22)    # R^T R - I
    if max(gram) > ROTATION_TOLERANCE or min(gram) < -ROTATION_TOLERANCE:
        return None
    if r00 * (r11 * r22 - r12 * r21) - r01 * (r10 * r22 - r12 * r20) + r02 * (r10 * r21 - r11 * r20) <= 0.0:
        return None
    return TcpState(state.t, flat[0:3], flat[3:12].reshape(3, 3), flat[12:15], flat[18:21], flat[15:18],
                    flat[21:24], (flat[12:18], flat[18:24]))
