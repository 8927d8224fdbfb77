"""Joint-limit potential: a nullspace term pushing each axis out of a margin at its limits.

:math:`a = -\\ddot q_{max}\\,(q_{max}-q_{min})\\,\\nabla U` of the potential :func:`limit_potential`,
zero in the middle of each range (``limit_margin``, ``limit_gain`` of the controller schema).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from boom_core.control.params import ControllerParams
from boom_core.control.terms.base import NullspaceTerm, StepState
from boom_core.robot.model import BoomModel


def limit_potential(q: np.ndarray, q_min: np.ndarray, q_max: np.ndarray, margin: float,
                    gain: np.ndarray | float = 1.0) -> float:
    """Joint-limit potential inside a margin (normalised by the range) [-].

    With :math:`x_i = (q_i - q_{min,i})/(q_{max,i} - q_{min,i})` and margin m (fraction of range),

    .. math::

        U = \\tfrac12 \\sum_i g_i \\left[\\max(0, 1 - x_i/m)^2 + \\max(0, 1 - (1 - x_i)/m)^2\\right],

    zero in the middle, rising quadratically to :math:`g_i/2` at a limit (C1).
    """
    rng = q_max - q_min
    x = (np.asarray(q, dtype=float) - q_min) / rng
    lo = np.maximum(0.0, 1.0 - x / margin)
    hi = np.maximum(0.0, 1.0 - (1.0 - x) / margin)
    return float(0.5 * np.sum(np.broadcast_to(gain, x.shape) * (lo * lo + hi * hi)))


def limit_gradient(q: np.ndarray, q_min: np.ndarray, q_max: np.ndarray, margin: float,
                   gain: np.ndarray | float = 1.0) -> np.ndarray:
    """:math:`\\partial U/\\partial q` of :func:`limit_potential` [1/m or 1/rad], shape (n,)."""
    rng = q_max - q_min
    x = (np.asarray(q, dtype=float) - q_min) / rng
    lo = np.maximum(0.0, 1.0 - x / margin)
    hi = np.maximum(0.0, 1.0 - (1.0 - x) / margin)
    return gain * (hi - lo) / (margin * rng)


def limit_acceleration(q: np.ndarray, q_min: np.ndarray, q_max: np.ndarray, qdd_max: np.ndarray,
                       margin: float, gain: float) -> np.ndarray:
    """Desired joint acceleration away from the limits, :math:`a = -\\ddot q_{max}\\,(q_{max}-q_{min})\\,\\nabla U`.

    Scaled so that :math:`|a_i| = g\\,\\ddot q_{max,i}\\,(1 - \\text{distance}/\\text{margin})/m`
    ... i.e. ``gain`` times the axis' acceleration capacity at the limit over the margin
    fraction; zero outside the margin. [m/s^2 or rad/s^2], shape (n,).
    With :math:`t = (q_{mid} - q)/(m\\,(q_{max} - q_{min}))` and :math:`c = 1/(2m) - 1` this is the
    dead-zone form :math:`a = g\\,\\ddot q_{max}\\,(t - \\mathrm{clip}(t, -c, c))` (for m <= 1/2 at most
    one of the two margin terms of U is active).
    """
    return LimitPush.of(q_min, q_max, qdd_max, margin, gain).acceleration(q)


@dataclass(frozen=True, eq=False)
class LimitPush:
    """The constants of :func:`limit_acceleration` for one set of limits (built once per controller):
    ``mid`` = :math:`q_{mid}/(m\\,\\Delta q)`, ``inv`` = :math:`1/(m\\,\\Delta q)`, ``c`` = :math:`1/(2m) - 1`,
    ``amp`` = :math:`g\\,\\ddot q_{max}`, so that :math:`t = mid - inv\\,q`."""

    mid: np.ndarray
    inv: np.ndarray
    c: float
    amp: np.ndarray

    @classmethod
    def of(cls, q_min, q_max, qdd_max, margin: float, gain: float) -> LimitPush:
        inv = 1.0 / (margin * (np.asarray(q_max, dtype=float) - q_min))
        return cls(0.5 * (q_max + np.asarray(q_min, dtype=float)) * inv, inv, 0.5 / margin - 1.0,
                   gain * np.asarray(qdd_max, dtype=float))

    def acceleration(self, q: np.ndarray) -> np.ndarray:
        """:math:`a = g\\,\\ddot q_{max}\\,(t - \\mathrm{clip}(t, -c, c))` (n,), see :func:`limit_acceleration`."""
        t = self.mid - self.inv * q
        return (t - np.minimum(np.maximum(t, -self.c), self.c)) * self.amp


class JointLimitPotential(NullspaceTerm):
    """:math:`a = g\\,\\ddot q_{max}\\,(t - \\mathrm{clip}(t, -c, c))` (:class:`LimitPush`), enters p as P a."""

    name = 'joint_limits'
    kind = 'acceleration'

    def __init__(self, push: LimitPush):
        self.push = push

    @classmethod
    def build(cls, model: BoomModel, params: ControllerParams) -> JointLimitPotential:
        return cls(LimitPush.of(model.q_min, model.q_max, model.qdd_max, params.limit_margin, params.limit_gain))

    def evaluate(self, state: StepState) -> np.ndarray:
        return self.push.acceleration(state.q)
