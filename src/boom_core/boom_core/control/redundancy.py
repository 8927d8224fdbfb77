"""Acceleration-level redundancy resolution (paper eq. 3): the weighting P, the KKT solve and SNS.

Eq. 3 is the KKT system of the equality-constrained quadratic program

.. math::

    \\min_{\\ddot q}\\; \\tfrac12 \\ddot q^T P \\ddot q - p^T \\ddot q
    \\quad\\text{s.t.}\\quad J \\ddot q = b, \\qquad b = \\ddot w_{cmd} - \\dot J \\dot q,

    \\begin{bmatrix} P & J^T \\\\ J & 0 \\end{bmatrix}
    \\begin{bmatrix} \\ddot q \\\\ \\lambda \\end{bmatrix} =
    \\begin{bmatrix} p \\\\ b \\end{bmatrix}.

It is solved once per step through the Schur complement of the (diagonal,
positive) weighting :math:`P`: with :math:`S = J P^{-1} J^T` (6x6),

.. math::

    (S + \\mu^2 I)\\,\\lambda = J P^{-1} p - b, \\qquad \\ddot q = P^{-1}(p - J^T \\lambda),

which is the block elimination of the regularised KKT matrix
:math:`[P\\; J^T; J\\; -\\mu^2 I]`; :math:`S + \\mu^2 I` is factorised by Cholesky (no
explicit inverse anywhere). Rank monitor: the smallest eigenvalue of :math:`S` is
:math:`\\sigma_{min}^2` of the weighted Jacobian :math:`J P^{-1/2}`. Near rank loss the damping :math:`\\mu^2` rises smoothly
(damped least squares on the task, Nakamura/Maciejewski ramp) so that the
solution stays bounded; :math:`\\mu = 0` away from singularities (task exact).

Weighting (documented choice): :math:`P = \\mathrm{diag}(w_i/\\ddot q_{max,i}^2)`, so the
cost is :math:`\\tfrac12\\sum_i w_i (\\ddot q_i/\\ddot q_{max,i})^2`: every axis is
charged by the fraction of its acceleration capacity it uses, which puts the slow macro
cylinders and the slew (0.2-0.3 m/s^2, rad/s^2) at a 25-400x higher weight than the
micro axes (1-4 rad/s^2) and leaves the fine corrections to the fast micro
manipulator. ``w`` (default 1) is the per-axis tuning factor.

The vector p is the sum of the nullspace terms of :mod:`boom_core.control.terms` (joint-limit
potential, self-motion damping, eq. 4 repulsion; :class:`boom_core.control.terms.PTerms`).
Joint limits (position with braking distance, velocity, acceleration) are the box of
:mod:`boom_core.control.limits`, enforced on the result by :func:`solve_saturated`, an active-set
"saturation in the nullspace" (SNS) iteration with task scaling.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack as _lapack

# ------------------------------------------------------------------ weighting P

def weighting_diagonal(qdd_max: np.ndarray, scale: np.ndarray | float = 1.0) -> np.ndarray:
    """Diagonal of P, :math:`P_{ii} = w_i / \\ddot q_{max,i}^2` [s^4/m^2 or s^4/rad^2], shape (12,)."""
    qdd_max = np.asarray(qdd_max, dtype=float)
    return np.broadcast_to(np.asarray(scale, dtype=float), qdd_max.shape) / qdd_max ** 2


# ------------------------------------------------------------------ KKT solve

@dataclass(frozen=True)
class KktSolution:
    """Result of one eq. 3 solve.

    ``qdd`` (n,) joint accelerations; ``lam`` (m,) Lagrange multipliers;
    ``sigma_min`` smallest singular value of :math:`J P^{-1/2}`; ``damping`` the
    :math:`\\mu^2` used (0: task exact); ``residual`` :math:`\\|J\\ddot q - b\\|_\\infty`.
    """

    qdd: np.ndarray
    lam: np.ndarray
    sigma_min: float
    damping: float
    residual: float


def singular_damping(sigma_min: float, sigma_threshold: float, damping_max: float) -> float:
    """Damping :math:`\\mu^2 = \\mu_{max}^2 (1 - (\\sigma/\\sigma_0)^2)` for :math:`\\sigma < \\sigma_0`, else 0.

    Continuous in :math:`\\sigma` (0 at the threshold), largest at rank loss.
    """
    if sigma_threshold <= 0.0 or sigma_min >= sigma_threshold:
        return 0.0
    r = sigma_min / sigma_threshold
    return damping_max ** 2 * (1.0 - r * r)


def weighted_sigma_min(p_diag: np.ndarray, jac: np.ndarray) -> float:
    """Smallest singular value of :math:`J P^{-1/2}` = sqrt of the smallest eigenvalue of :math:`S = J P^{-1} J^T`.

    Units: those of :math:`J\\ddot q` per unit of :math:`\\sqrt{\\ddot q^T P \\ddot q}`, i.e. with
    :math:`P = \\mathrm{diag}(w/\\ddot q_{max}^2)` the TCP acceleration [m/s^2, rad/s^2] reachable in the
    weakest direction at unit normalised joint effort.
    """
    schur = (jac / p_diag) @ jac.T
    mu = _lapack.dsyev(schur, compute_v=0)[0]
    return float(np.sqrt(max(mu[0], 0.0)))


@dataclass(slots=True)
class KktFactor:
    """Factorisation of eq. 3 for one (P, J): everything that does not depend on (p, b).

    ``p_inv`` (n,) :math:`P^{-1}` diagonal; ``jac`` (m, n) J; ``jw`` (m, n) :math:`J P^{-1}`;
    ``chol`` the Cholesky factor of :math:`S + \\mu^2 I` (LAPACK potrf, upper), or None when it is
    not positive definite; then ``eig`` = (eigenvectors (m, m), pseudo-inverse eigenvalues (m,)) of
    :math:`S + \\mu^2 I` with the null directions dropped; ``sigma_min``, ``damping`` as in
    :class:`KktSolution`.
    """

    p_inv: np.ndarray
    jac: np.ndarray
    jw: np.ndarray
    chol: np.ndarray | None
    eig: tuple[np.ndarray, np.ndarray] | None
    sigma_min: float
    damping: float

    def solve(self, p: np.ndarray, rhs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(qdd, lam) of eq. 3 for the weighting vector p (n,) and b = ``rhs`` (m,) or (m, k):
        :math:`(S + \\mu^2 I)\\lambda = J P^{-1} p - b`, :math:`\\ddot q = P^{-1}(p - J^T\\lambda)`."""
        g = self.jw @ p
        if rhs.ndim == 1:
            r = g - rhs
        else:
            r = g[:, None] - rhs
        if self.chol is not None:
            lam = _lapack.dpotrs(self.chol, r)[0]
        else:
            vec, inv = self.eig
            coef = vec.T @ r
            lam = vec @ (coef * inv if rhs.ndim == 1 else coef * inv[:, None])
        if rhs.ndim == 1:
            return self.p_inv * (p - self.jac.T @ lam), lam
        return self.p_inv[:, None] * (p[:, None] - self.jac.T @ lam), lam


def kkt_factor(p_diag: np.ndarray, jac: np.ndarray, sigma_threshold: float = 0.0, damping_max: float = 0.0,
               sigma_min: float | None = None, p_inv: np.ndarray | None = None) -> KktFactor:
    """Factorise eq. 3 through the Schur complement :math:`S = J P^{-1} J^T` (m x m).

    :math:`\\sigma_{min}` (if not given) is the square root of the smallest eigenvalue of S (LAPACK
    syev, eigenvalues only), the damping :math:`\\mu^2` follows from :func:`singular_damping`;
    :math:`S + \\mu^2 I` is factorised by Cholesky; if it is not positive definite (exact rank loss and
    no damping) the minimum-norm solution of the singular system is used instead (eigendecomposition,
    eigenvalues below :math:`10^{-12}\\mu_{max}` dropped). ``p_inv``: ``1 / p_diag`` if already known.
    """
    pinv = 1.0 / p_diag if p_inv is None else p_inv
    jw = jac * pinv                          # J P^-1, (m, n)
    schur = jw @ jac.T                       # S = J P^-1 J^T, (m, m), symmetric PSD
    if sigma_min is None:
        mu = _lapack.dsyev(schur, compute_v=0)[0]
        sigma_min = float(np.sqrt(max(mu[0], 0.0)))
    damping = singular_damping(sigma_min, sigma_threshold, damping_max)
    a = schur + damping * np.eye(schur.shape[0]) if damping > 0.0 else schur
    chol, info = _lapack.dpotrf(a)
    eig = None
    if info != 0 or sigma_min <= 0.0:
        chol = None
        mu, vec = np.linalg.eigh(a)
        floor = 1e-12 * max(float(mu[-1]), 1e-300)
        eig = (vec, np.where(mu > floor, 1.0 / np.where(mu > floor, mu, 1.0), 0.0))
    return KktFactor(pinv, jac, jw, chol, eig, sigma_min, damping)


def solve_kkt(p_diag: np.ndarray, jac: np.ndarray, p: np.ndarray, rhs: np.ndarray,
              sigma_threshold: float = 0.0, damping_max: float = 0.0,
              sigma_min: float | None = None) -> KktSolution:
    """Solve eq. 3, :math:`[P\\; J^T; J\\; 0][\\ddot q; \\lambda] = [p; b]`, by the Schur complement
    (:func:`kkt_factor`, then :meth:`KktFactor.solve`).

    :param p_diag: (n,) diagonal of P (> 0); :math:`P^{-1}x` is then ``x / p_diag`` (its Cholesky solve).
    :param jac: (m, n) task Jacobian J.
    :param p: (n,) weighting vector (desired-direction term, enters with +).
    :param rhs: (m,) or (m, k) right-hand side b (k right-hand sides share one factorisation;
        then qdd is (n, k) and lam (m, k)).
    :param sigma_threshold: :math:`\\sigma_0` below which damping starts (0: never damp).
    :param damping_max: :math:`\\mu_{max}`; with :math:`\\mu^2 > 0` the KKT solved is the
        regularised :math:`[P\\; J^T; J\\; -\\mu^2 I]`.
    :param sigma_min: :func:`weighted_sigma_min` of (p_diag, jac) when already known.
    """
    fac = kkt_factor(p_diag, jac, sigma_threshold, damping_max, sigma_min)
    rhs = np.asarray(rhs, dtype=float)
    qdd, lam = fac.solve(p, rhs)
    residual = float(np.abs(jac @ qdd - rhs).max()) if rhs.size else 0.0
    return KktSolution(qdd, lam, fac.sigma_min, fac.damping, residual)


@dataclass(slots=True)
class SaturatedSolution:
    """Result of :func:`solve_saturated`.

    ``qdd`` (n,) within ``[lo, hi]``; ``scale`` in [0, 1] the task scaling applied
    (1: task exact); ``saturated`` (n,) bool, coordinates fixed at a bound;
    ``clamped``: even the scaled task was infeasible and the result was clipped
    (the task is then not satisfied); ``iterations``; ``sigma_min``/``damping`` of the
    last KKT solve; ``residual`` :math:`\\|J\\ddot q - (s\\,a_{task} - \\dot J\\dot q)\\|_\\infty`.
    """

    qdd: np.ndarray
    scale: float
    saturated: np.ndarray
    clamped: bool
    iterations: int
    sigma_min: float
    damping: float
    residual: float


def _scale_interval(x0: np.ndarray, x1: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                    tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Per coordinate the interval [s_lo, s_up] of s with lo <= x0 + s x1 <= hi (empty: s_lo > s_up)."""
    with np.errstate(divide='ignore', invalid='ignore'):
        a = (lo - tol - x0) / x1
        b = (hi + tol - x0) / x1
    pos, neg = x1 > 0.0, x1 < 0.0
    inside = (x0 >= lo - tol) & (x0 <= hi + tol)
    s_lo = np.where(pos, a, np.where(neg, b, np.where(inside, -np.inf, np.inf)))
    s_up = np.where(pos, b, np.where(neg, a, np.where(inside, np.inf, -np.inf)))
    return s_lo, s_up


def solve_saturated(p_diag: np.ndarray, jac: np.ndarray, p: np.ndarray, task_acc: np.ndarray,
                    bias: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                    sigma_threshold: float = 0.0, damping_max: float = 0.0,
                    max_iter: int = 12, tol: float = 1e-9,
                    sigma_min: float | None = None, factor: KktFactor | None = None) -> SaturatedSolution:
    """Eq. 3 under the box ``lo <= qdd <= hi``: saturation in the nullspace (SNS) with task scaling.

    Right-hand side :math:`b(s) = s\\,a_{task} - \\dot J\\dot q` (``task_acc``, ``bias``): the TCP
    acceleration :math:`J\\ddot q + \\dot J\\dot q = s\\,a_{task}` keeps its direction when scaled.
    Iteration (Flacco, De Luca, Khatib 2012, acceleration level):

    1. solve eq. 3 on the free coordinates with the saturated ones fixed at their bound
       (their task contribution moved to the right-hand side); the solution is affine in s,
       :math:`\\ddot q_f = x_0 + s x_1` (two right-hand sides, one factorisation);
    2. if s = 1 is inside the box: done (task exact, scale 1);
    3. the feasible s of this active set form an interval (intersection of one interval per
       coordinate); if it misses [0, 1] (the bias :math:`\\dot J\\dot q`, or a box that excludes
       zero next to a limit, puts a coordinate outside its box for every s in [0, 1]): fix the
       coordinate that violates its bound most, at the largest s the others allow, at that bound
       and repeat (the critical coordinate of step 4 would be an unrelated one);
    4. else its upper end s* is set by one "critical" coordinate: remember (s*, solution) if it is
       the best so far, fix the critical coordinate at the bound it hits and repeat;
    5. when no coordinate is left, the free Jacobian can no longer do the task (rank loss: the
       reduced solve is inexact) or the iterations run out, return the best scaled solution; if
       none was feasible even at s = 0, the box-constrained least-squares solution of the s = 0
       task (:func:`_box_least_squares`, ``clamped`` = True: task not satisfied exactly).

    With damping (near a singularity) the task is satisfied in the damped least-squares sense only.
    ``sigma_min``: :func:`weighted_sigma_min` of the full (p_diag, jac), if already known;
    ``factor``: :func:`kkt_factor` of the full (p_diag, jac, sigma_threshold, damping_max), if already
    known. The common case, s = 1 inside the box with nothing saturated (step 2 at the first
    iteration), returns right after the first solve.
    """
    if factor is None:
        factor = kkt_factor(p_diag, jac, sigma_threshold, damping_max, sigma_min)
    b1 = task_acc - bias                                       # b(1)
    full, lam = factor.solve(p, b1)
    if not ((full - hi).max() > tol or (lo - full).max() > tol):      # (NaN passes, see _command)
        # J qdd - b = (J P^-1 p - S lam) - b = mu^2 lam, from (S + mu^2 I) lam = J P^-1 p - b
        residual = factor.damping * float(np.abs(lam).max()) if factor.damping else 0.0
        return SaturatedSolution(full, 1.0, np.zeros(p_diag.shape[0], dtype=bool), False, 1, factor.sigma_min,
                                 factor.damping, residual)
    rhs = np.empty((jac.shape[0], 2))                          # s = 0 and s = 1
    rhs[:, 0] = -bias
    rhs[:, 1] = b1
    qdd, lam = factor.solve(p, rhs)
    first = KktSolution(qdd, lam, factor.sigma_min, factor.damping, float(np.abs(jac @ qdd - rhs).max()))
    return _sns(first, p_diag, jac, p, task_acc, bias, rhs, lo, hi, sigma_threshold, damping_max, max_iter, tol)


def _sns(first: KktSolution, p_diag: np.ndarray, jac: np.ndarray, p: np.ndarray, task_acc: np.ndarray,
         bias: np.ndarray, rhs: np.ndarray, lo: np.ndarray, hi: np.ndarray, sigma_threshold: float,
         damping_max: float, max_iter: int, tol: float) -> SaturatedSolution:
    """The SNS iteration of :func:`solve_saturated` (steps 1-4); ``first``: the solve of the full
    task for the right-hand sides ``rhs`` = [b(0), b(1)] (m, 2)."""
    sigma_min = first.sigma_min
    n = p_diag.shape[0]
    sat = np.zeros(n, dtype=bool)
    fixed = np.zeros(n)
    best = None
    last = None
    res_tol = 1e-6 * (1.0 + float(np.abs(rhs).max()))
    it = 0
    for it in range(1, max_iter + 1):
        free = ~sat
        if it == 1:
            sol = first
        else:
            if not free.any():
                break
            pf, jf = p_diag[free], jac[:, free]
            if weighted_sigma_min(pf, jf) < _RANK_TOL:
                break                   # the free coordinates cannot do the task any more
            r = rhs - (jac[:, sat] @ fixed[sat])[:, None]
            # damping only for the singularity of the full task (sigma_min of the full J)
            sol = solve_kkt(pf, jf, p[free], r, sigma_threshold, damping_max, sigma_min)
            if sol.damping == 0.0 and sol.residual > res_tol:
                break
        last = (free, sol)
        x0, x1 = sol.qdd[:, 0], sol.qdd[:, 1] - sol.qdd[:, 0]
        full = x0 + x1
        lof, hif = lo[free], hi[free]
        if not ((full > hif + tol).any() or (full < lof - tol).any()):
            if it == 1:
                return SaturatedSolution(full, 1.0, sat, False, it, sol.sigma_min, sol.damping,
                                         _residual(jac, full, task_acc, bias, 1.0))
            qdd = fixed.copy()
            qdd[free] = full
            return SaturatedSolution(qdd, 1.0, sat, False, it, sol.sigma_min, sol.damping,
                                     _residual(jac, qdd, task_acc, bias, 1.0))
        s_lo, s_up = _scale_interval(x0, x1, lof, hif, tol)
        k = int(np.argmin(s_up))                 # the critical coordinate
        s = min(1.0, float(s_up[k]))
        if s < max(0.0, float(s_lo.max())):      # step 3: no scale in [0, 1] is feasible for this set
            x = x0 + max(s, 0.0) * x1
            violation = np.maximum(x - hif, lof - x)
            k = int(np.argmax(violation))        # the worst violator at the largest scale the others allow
            j = int(np.flatnonzero(free)[k])
            sat[j] = True
            fixed[j] = hi[j] if x[k] > hif[k] else lo[j]
            continue
        if best is None or s > best[0]:
            qdd = fixed.copy()
            qdd[free] = x0 + s * x1
            best = (s, qdd, sat.copy(), it, sol.sigma_min, sol.damping)
        j = int(np.flatnonzero(free)[k])
        sat[j] = True
        fixed[j] = hi[j] if (full[k] > hif[k] or x0[k] > hif[k]) else lo[j]
    if best is not None:
        s, qdd, bsat, bit, smin, damp = best
        qdd = np.minimum(np.maximum(qdd, lo), hi)
        return SaturatedSolution(qdd, s, bsat, False, bit, smin, damp, _residual(jac, qdd, task_acc, bias, s))
    # nothing feasible even at s = 0: the closest the box allows to the s = 0 task
    sol = last[1]
    qdd = _box_least_squares(p_diag, jac, -bias, first.qdd[:, 0], lo, hi)
    return SaturatedSolution(qdd, 0.0, (qdd <= lo + tol) | (qdd >= hi - tol), True, it, sol.sigma_min,
                             sol.damping, _residual(jac, qdd, task_acc, bias, 0.0))


#: weight of the distance to the unconstrained solution in :func:`_box_least_squares`
_LSQ_REGULARISATION = 1e-6


def _box_least_squares(p_diag: np.ndarray, jac: np.ndarray, b: np.ndarray, x_ref: np.ndarray,
                       lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The acceleration in the box closest to the task :math:`J\\ddot q = b`:

    .. math:: \\min_{lo \\le \\ddot q \\le hi} \\|J\\ddot q - b\\|^2 + \\epsilon\\,\\|P^{1/2}(\\ddot q - x_{ref})\\|^2

    (bounded-variable least squares, scipy's BVLS); the small :math:`\\epsilon` term
    (``_LSQ_REGULARISATION``, P the eq. 3 weighting) picks, among the minimisers of the task
    residual, the one nearest the unconstrained eq. 3 solution ``x_ref``. Only reached when the box
    excludes the task even without its acceleration (rare: next to a limit with a large bias)."""
    from scipy.optimize import lsq_linear

    w = np.sqrt(_LSQ_REGULARISATION * p_diag)
    a = np.vstack((jac, np.diag(w)))
    rhs = np.concatenate((b, w * x_ref))
    x = lo.copy()
    free = hi > lo                               # a fixed coordinate (lo == hi) stays; BVLS wants lo < hi
    if free.any():
        x[free] = lsq_linear(a[:, free], rhs - a[:, ~free] @ lo[~free], bounds=(lo[free], hi[free]),
                             method='bvls').x
    return np.minimum(np.maximum(x, lo), hi)


#: weighted sigma_min below which a reduced (saturated) Jacobian counts as rank deficient
_RANK_TOL = 1e-8


def _residual(jac, qdd, task_acc, bias, s) -> float:
    return float(np.abs(jac @ qdd - (s * task_acc - bias)).max())
