"""Cubic Bezier splines over the band nodes (paper sec. 3.2, eq. 13-14; paper-notes item 7).

m nodes r_1..r_m give m-1 cubic Bezier segments (eq. 13)

.. math:: s_k(\\nu) = b_{0,k}(1-\\nu)^3 + 3b_{1,k}(1-\\nu)^2\\nu + 3b_{2,k}(1-\\nu)\\nu^2 + b_{3,k}\\nu^3

joined into one curve of the global parameter :math:`\\mu\\in[0,1]` by eq. 14,
:math:`\\nu = \\mu(m-1) - \\lfloor\\mu(m-1)\\rfloor` (the last segment includes mu = 1), so
:math:`d\\tilde r/d\\mu = (m-1)\\,ds_k/d\\nu` (eq. 17).

Two kinds (:class:`SplineKind`), both with m-1 segments and both C2:

* INTERPOLATING: the C2 cubic through every node, uniform knots mu_i = (i-1)/(m-1). The node
  tangents D_i = ds/dnu solve the tridiagonal system D_{i-1} + 4 D_i + D_{i+1} = 3 (r_{i+1} - r_{i-1})
  (C2 at the joints) with either NATURAL ends (zero second derivative: 2 D_1 + D_2 = 3 (r_2 - r_1),
  likewise at r_m) or CLAMPED ends (given end tangents dr/dmu, i.e. D = tangent / (m-1)); poles
  b0 = r_k, b1 = r_k + D_k/3, b2 = r_{k+1} - D_{k+1}/3, b3 = r_{k+1}.
* APPROXIMATING: the uniform cubic B-spline whose control polygon is the nodes, extended by the
  reflected phantom points r_0 = 2 r_1 - r_2 and r_{m+1} = 2 r_m - r_{m-1}; it starts at r_1 and ends
  at r_m (tangent along r_2 - r_1 resp. r_m - r_{m-1}, zero curvature there) and has exactly m-1
  segments. B-spline to Bezier: b0 = (P0 + 4 P1 + P2)/6, b1 = (2 P1 + P2)/3, b2 = (P1 + 2 P2)/3,
  b3 = (P1 + 4 P2 + P3)/6 for the control points P0..P3 of the segment.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_banded

#: Arc-length quadrature on [0, 1]: 8-point Gauss-Legendre on each of 4 equal parts (the speed is
#: the square root of a quartic, not a polynomial, so the rule is composite).
_G, _W = np.polynomial.legendre.leggauss(8)
_GAUSS_NODES = ((np.arange(4)[:, None] + 0.5 * (_G + 1.0)) / 4.0).ravel()
_GAUSS_WEIGHTS = np.tile(_W / 8.0, 4)


class SplineKind(enum.Enum):
    """Which curve the nodes define (the operator's choice in sec. 3.2)."""

    INTERPOLATING = 'interpolating'
    APPROXIMATING = 'approximating'


def _check_nodes(nodes: np.ndarray) -> np.ndarray:
    r = np.asarray(nodes, dtype=float)
    if r.ndim != 2 or r.shape[0] < 2 or r.shape[1] < 1 or not np.all(np.isfinite(r)):
        raise ValueError(f'nodes: expected a finite (m >= 2, d) array, got shape {r.shape}')
    return r


def interpolating_poles(nodes: np.ndarray, start_tangent: np.ndarray | None = None,
                        end_tangent: np.ndarray | None = None) -> np.ndarray:
    """Bezier poles (m-1, 4, d) of the C2 interpolating spline (module docstring).

    start_tangent / end_tangent: dr/dmu at mu = 0 / 1 (clamped end), None = natural end.
    """
    r = _check_nodes(nodes)
    m, d = r.shape
    n_seg = m - 1
    ab = np.zeros((3, m))           # banded storage: upper, diagonal, lower
    rhs = np.zeros((m, d))
    ab[0, 2:], ab[1, 1:-1], ab[2, :-2] = 1.0, 4.0, 1.0
    rhs[1:-1] = 3.0 * (r[2:] - r[:-2])
    for end, tangent, row, nb in (('start_tangent', start_tangent, 0, 1), ('end_tangent', end_tangent, m - 1, m - 2)):
        if tangent is None:         # natural: 2 D_row + D_nb = +-3 (r_nb - r_row)
            ab[1, row] = 2.0
            ab[0 if nb > row else 2, nb] = 1.0
            rhs[row] = 3.0 * (r[nb] - r[row]) * (1.0 if nb > row else -1.0)
        else:
            t = np.asarray(tangent, dtype=float)
            if t.shape != (d,) or not np.all(np.isfinite(t)):
                raise ValueError(f'{end}: expected a finite ({d},) tangent dr/dmu, got {t!r}')
            ab[1, row] = 1.0
            ab[0 if nb > row else 2, nb] = 0.0
            rhs[row] = t / n_seg
    tang = solve_banded((1, 1), ab, rhs)
    poles = np.empty((n_seg, 4, d))
    poles[:, 0], poles[:, 3] = r[:-1], r[1:]
    poles[:, 1] = r[:-1] + tang[:-1] / 3.0
    poles[:, 2] = r[1:] - tang[1:] / 3.0
    return poles


def approximating_poles(nodes: np.ndarray) -> np.ndarray:
    """Bezier poles (m-1, 4, d) of the uniform cubic B-spline with control polygon = nodes.

    Ends: reflected phantom control points (module docstring), so the curve runs r_1 -> r_m.
    """
    r = _check_nodes(nodes)
    p = np.concatenate([2.0 * r[:1] - r[1:2], r, 2.0 * r[-1:] - r[-2:-1]])
    p0, p1, p2, p3 = p[:-3], p[1:-2], p[2:-1], p[3:]
    return np.stack([(p0 + 4.0 * p1 + p2) / 6.0, (2.0 * p1 + p2) / 3.0,
                     (p1 + 2.0 * p2) / 3.0, (p1 + 4.0 * p2 + p3) / 6.0], axis=1)


@dataclass(frozen=True)
class BezierSpline:
    """Global cubic Bezier spline r(mu), mu in [0, 1] (eq. 13-14); ``poles`` (m-1, 4, d) read-only [m]."""

    poles: np.ndarray
    kind: SplineKind

    @classmethod
    def from_nodes(cls, nodes: np.ndarray, kind: SplineKind | str = SplineKind.INTERPOLATING,
                   start_tangent: np.ndarray | None = None,
                   end_tangent: np.ndarray | None = None) -> BezierSpline:
        """Build the spline of ``kind`` over nodes (m, d); tangents (dr/dmu) only for INTERPOLATING."""
        try:
            kind = SplineKind(kind)
        except ValueError:
            raise ValueError(f'kind: expected one of {[k.value for k in SplineKind]}, got {kind!r}') from None
        if kind is SplineKind.INTERPOLATING:
            poles = interpolating_poles(nodes, start_tangent, end_tangent)
        else:
            if start_tangent is not None or end_tangent is not None:
                raise ValueError('start_tangent/end_tangent: only the INTERPOLATING spline takes end tangents')
            poles = approximating_poles(nodes)
        poles.setflags(write=False)
        return cls(poles=poles, kind=kind)

    @property
    def n_segments(self) -> int:
        """m - 1."""
        return self.poles.shape[0]

    def locate(self, mu: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Eq. 14: segment index k (0-based) and local nu in [0, 1] for mu (clipped to [0, 1])."""
        g = np.clip(np.asarray(mu, dtype=float), 0.0, 1.0) * self.n_segments
        k = np.minimum(np.floor(g).astype(np.intp), self.n_segments - 1)
        return k, g - k

    def evaluate(self, mu: np.ndarray | float, order: int = 0) -> np.ndarray:
        """d^order r / dmu^order for order 0..3 at mu (...,) -> (..., d); mu is clipped to [0, 1].

        d/dmu = (m-1) d/dnu (eq. 17); each derivative is the Bezier derivative of the poles.
        """
        if order not in (0, 1, 2, 3):
            raise ValueError(f'order: expected 0, 1, 2 or 3, got {order!r}')
        k, nu = self.locate(mu)
        b = self.poles[k]                                   # (..., 4, d)
        for _ in range(order):                              # hodograph: degree drops by one
            b = (b.shape[-2] - 1) * (b[..., 1:, :] - b[..., :-1, :]) * self.n_segments
        t = nu[..., None]
        while b.shape[-2] > 1:                              # de Casteljau
            b = (1.0 - t[..., None]) * b[..., :-1, :] + t[..., None] * b[..., 1:, :]
        return b[..., 0, :]

    def __call__(self, mu: np.ndarray | float) -> np.ndarray:
        """Position r(mu), (...,) -> (..., d)."""
        return self.evaluate(mu, 0)

    def speed(self, mu: np.ndarray | float) -> np.ndarray:
        """Parametric speed |dr/dmu| [m per unit mu], (...,) -> (...)."""
        return np.linalg.norm(self.evaluate(mu, 1), axis=-1)

    def segment_lengths(self) -> np.ndarray:
        """Arc length of every segment [m], (m-1,), by composite Gauss-Legendre (32 points)."""
        n = self.n_segments
        mu = (np.arange(n)[:, None] + _GAUSS_NODES[None, :]) / n
        return (self.speed(mu) @ _GAUSS_WEIGHTS) / n

    def arc_length(self, mu: np.ndarray | float = 1.0) -> np.ndarray:
        """Arc length from mu = 0 to mu [m], (...,) -> (...): whole segments plus Gauss on the rest."""
        k, nu = self.locate(mu)
        full = np.concatenate([[0.0], np.cumsum(self.segment_lengths())])[k]
        start = k / self.n_segments
        part_mu = start[..., None] + (nu[..., None] / self.n_segments) * _GAUSS_NODES
        part = nu / self.n_segments * (self.speed(part_mu) @ _GAUSS_WEIGHTS)
        return full + part
