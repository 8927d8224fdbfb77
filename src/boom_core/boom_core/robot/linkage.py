"""Closed triangle linkages: hydraulic cylinder displacement <-> joint angle.

Each macro joint i is driven by a cylinder joining a pivot at distance ``a``
from the joint on the preceding body and a pivot at distance ``b`` on the
driven link. With :math:`\\gamma` the angle between the two pivot arms the
loop closes explicitly (law of cosines):

.. math::

    L^2 = a^2 + b^2 - 2ab\\cos\\gamma, \\qquad L = L_r + s, \\qquad
    \\theta = \\gamma - c

with :math:`L_r` the retracted length, :math:`s` the displacement [m],
:math:`c` the offset [rad] and :math:`\\theta` the joint angle [rad].
Derivatives (with :math:`\\sin\\gamma > 0`, i.e. :math:`|a-b| < L < a+b`):

.. math::

    \\frac{d\\theta}{ds} = \\frac{L}{ab\\sin\\gamma}, \\qquad
    \\frac{d^2\\theta}{ds^2} = \\frac{1}{ab\\sin\\gamma}
        - \\frac{L^2\\cos\\gamma}{a^2b^2\\sin^3\\gamma}

All functions are vectorized over linkages (arrays of shape (k,)).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Linkages:
    """Parameters of k triangle linkages, arrays of shape (k,) [m, m, rad, m]."""

    pivot_a: np.ndarray
    pivot_b: np.ndarray
    offset: np.ndarray
    retracted_length: np.ndarray

    def __post_init__(self):
        a, b = np.asarray(self.pivot_a, float), np.asarray(self.pivot_b, float)
        # derived constants of the law of cosines, cached for the 500 Hz loop
        # per linkage (L_r, a^2 + b^2, 1/(2ab), 1/(ab), c) for transmission_lists
        object.__setattr__(self, '_constants', list(zip(
            np.asarray(self.retracted_length, float).tolist(), (a * a + b * b).tolist(),
            (0.5 / (a * b)).tolist(), (1.0 / (a * b)).tolist(), np.asarray(self.offset, float).tolist())))


def cylinder_length(lk: Linkages, s: np.ndarray) -> np.ndarray:
    """Cylinder length :math:`L = L_r + s` [m], shape (k,)."""
    return lk.retracted_length + s


def pivot_angle(lk: Linkages, s: np.ndarray) -> np.ndarray:
    """Angle between the pivot arms :math:`\\gamma(s)` [rad], shape (k,)."""
    length = cylinder_length(lk, s)
    a, b = lk.pivot_a, lk.pivot_b
    cos_g = (a * a + b * b - length * length) / (2.0 * a * b)
    return np.arccos(np.clip(cos_g, -1.0, 1.0))


def joint_angle(lk: Linkages, s: np.ndarray) -> np.ndarray:
    """Joint angle :math:`\\theta(s) = \\gamma(s) - c` [rad], shape (k,)."""
    return pivot_angle(lk, s) - lk.offset


def displacement(lk: Linkages, theta: np.ndarray) -> np.ndarray:
    """Inverse map :math:`s(\\theta) = \\sqrt{a^2+b^2-2ab\\cos(\\theta+c)} - L_r` [m]."""
    a, b = lk.pivot_a, lk.pivot_b
    gamma = theta + lk.offset
    return np.sqrt(a * a + b * b - 2.0 * a * b * np.cos(gamma)) - lk.retracted_length


def transmission(lk: Linkages, s: np.ndarray) -> np.ndarray:
    """Angle and its first two derivatives with respect to s, stacked as rows.

    Returns the (3, k) array ``[theta [rad]; dtheta/ds [rad/m]; d2theta/ds2 [rad/m^2]]``
    (unpack as ``theta, d1, d2 = transmission(lk, s)``); :func:`transmission_lists` on floats.
    """
    return np.array(transmission_lists(lk, np.asarray(s, dtype=float).tolist())).reshape(3, -1)


def transmission_lists(lk: Linkages, s: list[float]) -> tuple[list, list, list]:
    """:func:`transmission` on Python floats: three lists (theta, dtheta/ds, d2theta/ds2) of length k.

    Evaluated on floats because k = 5 in the 500 Hz loop, where a dozen numpy calls on 5-vectors
    cost more than the arithmetic; :math:`\\cos\\gamma` is clipped into [-1, 1].
    """
    theta, d1, d2 = [], [], []
    for s_i, (r_i, ss, inv_2ab, inv_ab, off) in zip(s, lk._constants):
        length = r_i + s_i
        l2 = length * length
        cos_g = (ss - l2) * inv_2ab
        cos_g = -1.0 if cos_g < -1.0 else (cos_g if cos_g < 1.0 else 1.0)
        sin_g = math.sqrt(1.0 - cos_g * cos_g)
        theta.append(math.acos(cos_g) - off)
        if sin_g > 0.0:
            u = inv_ab / sin_g                                   # 1 / (a b sin gamma)
            d1.append(length * u)
            d2.append(u * (1.0 - l2 * cos_g * u / sin_g))
        else:
            d1.append(math.inf)
            d2.append(math.inf)
    return theta, d1, d2


def length_range(lk: Linkages) -> tuple[np.ndarray, np.ndarray]:
    """Geometric range of the cylinder length, :math:`(|a-b|, a+b)` [m] (open)."""
    return np.abs(lk.pivot_a - lk.pivot_b), lk.pivot_a + lk.pivot_b
