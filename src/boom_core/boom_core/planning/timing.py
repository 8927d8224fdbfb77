r"""Time law mu(t) along a spline under TCP limits (paper sec. 3.2, eq. 15-18; angular part eq. 27).

Problem. Path r(mu) (a :class:`~boom_core.planning.spline.BezierSpline`) and the geodesic angle
:math:`\Delta\beta` (orientation beta = Delta beta mu, so beta' = Delta beta, beta'' = 0). With
:math:`x = \dot\mu^2` and :math:`u = \ddot\mu` (the TOPP phase-plane variables):

* linear velocity (eq. 17): :math:`v = r'\dot\mu`, so :math:`v_j^2 = r_j'^2 x` [m^2/s^2];
* linear acceleration (eq. 18): :math:`a = r'' x + r' u` [m/s^2];
* angular velocity / acceleration (eq. 27): :math:`|\omega| = \Delta\beta\dot\mu`, :math:`|\dot\omega| = \Delta\beta|u|`.

Limits (:class:`TcpLimits`): acceleration is a PER-AXIS box :math:`|a_j| \le a_{max}` (world axes;
this is what TOPP-RA's joint constraints express). A norm limit :math:`|a|\le A` is implied by the box
:math:`a_{max} = A/\sqrt 3` (:meth:`TcpLimits.from_norm_limits`). Velocity is a per-axis box
(``LimitMode.BOX``) or the exact norm :math:`|v| \le v_{max}` (``LimitMode.NORM``). Angular
limits are on the norms (exact: the geodesic keeps a fixed axis).

Discretisation. A uniform mu grid with ``intervals_per_segment`` intervals per spline segment (so
every interval lies inside one cubic segment); on interval i, u_i is constant and x is linear in mu,
:math:`x(\mu) = x_i + 2u_i(\mu - \mu_i)` (constant path acceleration). Then on the interval, with
:math:`\tau\in[0,1]`, :math:`a_j(\tau)` is a quadratic and :math:`v_j^2(\tau)` a quintic in tau whose
Bernstein coefficients are LINEAR in :math:`(x_i, u_i)`; by the convex-hull property of Bernstein
polynomials, requiring every coefficient within the limit bounds the quantity on the WHOLE interval,
not only at grid points (the safety argument). The remaining conservatism is O(h^2).
The per-interval constraints are thus linear rows in (x, u): lower bounds u >= A_lo + B_lo x, upper
bounds u <= A_up + B_up x, caps x <= C. TOPP by reachability (Pham & Pham 2018), closed form in 1-D:

* backward pass (controllable sets [0, h_i]): h_N = 0 (end at rest),
  :math:`h_i = \min(C_i, \min_r (h_{i+1} - 2\Delta A_{lo,r})/(1 + 2\Delta B_{lo,r}))` over lower rows with
  positive denominator, C_i also holds the largest x for which the u-interval is non-empty;
* forward pass: :math:`u_i = \min(\min_s(A_{up,s} + B_{up,s}x_i), (h_{i+1}-x_i)/(2\Delta))`.

Time: :math:`t_{i+1} - t_i = 2\Delta/(\sqrt{x_i} + \sqrt{x_{i+1}})`; on each interval mu(t) is a quadratic.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from boom_core.planning.spline import BezierSpline


class TimeLawError(ValueError):
    """The time law cannot be built (bad limits, or the start velocity cannot be brought to rest)."""


class LimitMode(enum.Enum):
    """How the linear velocity limit is applied."""

    BOX = 'box'      # |v_j| <= vel for each world axis j
    NORM = 'norm'    # |v| <= vel


@dataclass(frozen=True)
class TcpLimits:
    """TCP limits: vel [m/s], acc [m/s^2] (per axis), ang_vel [rad/s], ang_acc [rad/s^2] (norms)."""

    vel: float
    acc: float
    ang_vel: float
    ang_acc: float
    velocity_mode: LimitMode = LimitMode.NORM

    def __post_init__(self):
        for name in ('vel', 'acc', 'ang_vel', 'ang_acc'):
            val = getattr(self, name)
            if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0.0):
                raise TimeLawError(f'{name}: expected a finite limit > 0, got {val!r}')
        try:
            object.__setattr__(self, 'velocity_mode', LimitMode(self.velocity_mode))
        except ValueError:
            raise TimeLawError(f'velocity_mode: expected one of {[m.value for m in LimitMode]}, '
                               f'got {self.velocity_mode!r}') from None

    @classmethod
    def from_norm_limits(cls, vel: float, acc: float, ang_vel: float, ang_acc: float) -> TcpLimits:
        """Norm limits |v| <= vel, |a| <= acc: the acceleration box acc/sqrt(3) implies the norm."""
        return cls(float(vel), float(acc) / math.sqrt(3.0), float(ang_vel), float(ang_acc), LimitMode.NORM)


@dataclass(frozen=True)
class TimeLaw:
    r"""Piecewise constant-acceleration time law mu(t) (eq. 15): mu(t0) = 0, mu(t0 + duration) = 1.

    Arrays (read-only): ``mu_grid`` (N+1,), ``x`` = mu_dot^2 at the grid (N+1,) [1/s^2],
    ``u`` = mu_ddot per interval (N,) [1/s^2], ``t`` grid times relative to t0 (N+1,) [s].
    """

    t0: float
    mu_grid: np.ndarray
    x: np.ndarray
    u: np.ndarray
    t: np.ndarray

    @property
    def duration(self) -> float:
        """t_E - t_0 [s]."""
        return float(self.t[-1])

    @property
    def t_end(self) -> float:
        """t_E [s]."""
        return self.t0 + self.duration

    def evaluate(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r"""(mu, mu_dot [1/s], mu_ddot [1/s^2]) at absolute times t (...,).

        Inside interval i: :math:`\mu = \mu_i + \sqrt{x_i}\tau + u_i\tau^2/2`. Outside [t0, tE) mu is
        clamped to 0 / 1 and mu_dot = mu_ddot = 0 (hold at rest; at tE exactly: mu = 1, at rest).
        """
        tt = np.asarray(t, dtype=float) - self.t0
        i = np.clip(np.searchsorted(self.t, tt, side='right') - 1, 0, self.u.size - 1)
        tau = np.clip(tt - self.t[i], 0.0, self.t[i + 1] - self.t[i])
        sd0, ui = np.sqrt(self.x[i]), self.u[i]
        mu = np.minimum(self.mu_grid[i] + sd0 * tau + 0.5 * ui * tau * tau, self.mu_grid[i + 1])
        mu_dot = np.maximum(sd0 + ui * tau, 0.0)
        inside = (tt >= 0.0) & (tt < self.t[-1])
        mu = np.where(tt < 0.0, 0.0, np.where(tt >= self.t[-1], 1.0, mu))
        return mu, np.where(inside, mu_dot, 0.0), np.where(inside, ui, 0.0)


def _bernstein_rows(spline: BezierSpline, limits: TcpLimits, n_sub: int):
    """Per-interval constraint lines (see module docstring); returns (lo_A, lo_B, up_A, up_B, cap, delta)."""
    n = spline.n_segments * n_sub
    delta = 1.0 / n
    mu = np.linspace(0.0, 1.0, 2 * n + 1)
    d1 = spline.evaluate(mu, 1)
    d2 = spline.evaluate(mu, 2)
    # r'(tau) Bernstein (degree 2) and r''(tau) (degree 1) on every interval, (n, d)
    q0, qm, q2 = d1[:-1:2], d1[1::2], d1[2::2]
    q1 = 2.0 * qm - 0.5 * (q0 + q2)
    e0, e1 = d2[:-1:2], d2[2::2]
    # acceleration coefficients c_k = P_k x + Q_k u  (k = 0, 1, 2), per axis
    p_acc = np.concatenate([e0, 0.5 * (e0 + e1), e1], axis=1)
    q_acc = np.concatenate([q0, q1 + delta * e0, q2 + 2.0 * delta * e1], axis=1)
    a = limits.acc
    tiny = 1e-12 * max(float(np.abs(q_acc).max()), 1e-300)
    qs = np.where(np.abs(q_acc) < tiny, np.where(q_acc < 0.0, -tiny, tiny), q_acc)
    slope = -p_acc / qs
    with np.errstate(over='ignore'):
        half = a / np.abs(qs)
    lo_a, lo_b, up_a, up_b = [-half], [slope], [half], [slope]
    # velocity: v^2(tau) = w(tau) x(tau), w = r'^2 (degree 4, per axis or summed), x(tau) degree 1
    if limits.velocity_mode is LimitMode.NORM:
        def dot(p, q):
            return np.sum(p * q, axis=1, keepdims=True)
    else:
        def dot(p, q):
            return p * q
    w = [dot(q0, q0), dot(q0, q1), (2.0 * dot(q0, q2) + 4.0 * dot(q1, q1)) / 6.0, dot(q1, q2), dot(q2, q2)]
    w = [np.maximum(wl, 0.0) for wl in w] + [np.zeros_like(w[0])]
    v2 = limits.vel ** 2
    caps = [v2 / np.maximum(w[0], 1e-300)]                   # l = 0: w_0 x <= v^2
    for ll in range(1, 6):
        alpha = ((5 - ll) * w[ll] + ll * w[ll - 1]) / 5.0
        beta = (ll / 5.0) * w[ll - 1] * 2.0 * delta
        bs = np.maximum(beta, 1e-300)
        up_a.append(np.where(beta > 0.0, v2 / bs, np.inf))
        up_b.append(np.where(beta > 0.0, -alpha / bs, 0.0))
        caps.append(np.where(beta > 0.0, np.inf, v2 / np.maximum(alpha, 1e-300)))
    lo_a, lo_b = np.concatenate(lo_a, axis=1), np.concatenate(lo_b, axis=1)
    up_a, up_b = np.concatenate(up_a, axis=1), np.concatenate(up_b, axis=1)
    cap = np.min(np.concatenate(caps, axis=1), axis=1)
    return lo_a, lo_b, up_a, up_b, cap, delta


def _add_angular(lo_a, lo_b, up_a, up_b, cap, angle: float, limits: TcpLimits, delta: float):
    """Angular rows: |dbeta u| <= ang_acc, dbeta^2 x_i <= ang_vel^2 and dbeta^2 (x_i + 2 delta u) <= ang_vel^2."""
    if angle <= 0.0:
        return lo_a, lo_b, up_a, up_b, cap
    n = cap.size
    ua = limits.ang_acc / angle
    xw = (limits.ang_vel / angle) ** 2
    lo_a = np.concatenate([lo_a, np.full((n, 1), -ua)], axis=1)
    lo_b = np.concatenate([lo_b, np.zeros((n, 1))], axis=1)
    up_a = np.concatenate([up_a, np.full((n, 1), ua), np.full((n, 1), xw / (2.0 * delta))], axis=1)
    up_b = np.concatenate([up_b, np.zeros((n, 1)), np.full((n, 1), -1.0 / (2.0 * delta))], axis=1)
    return lo_a, lo_b, up_a, up_b, np.minimum(cap, xw)


def plan_time_law(spline: BezierSpline, limits: TcpLimits, angle: float = 0.0, t0: float = 0.0,
                  mu_dot0: float = 0.0, intervals_per_segment: int = 2, min_intervals: int = 96) -> TimeLaw:
    r"""Near time-optimal monotone mu(t) from mu_dot(t0) = mu_dot0 to rest at mu = 1 (eq. 15-18, 27).

    spline: the position path r(mu); angle: geodesic :math:`\Delta\beta` [rad] (0 = no rotation);
    mu_dot0 [1/s] >= 0: initial path velocity (replanning while moving); raises
    :class:`TimeLawError` if that speed cannot be brought to rest within the limits.
    Grid: max(intervals_per_segment, ceil(min_intervals / (m-1))) intervals per spline segment.
    """
    if not (isinstance(intervals_per_segment, int) and intervals_per_segment >= 1):
        raise TimeLawError(f'intervals_per_segment: expected an int >= 1, got {intervals_per_segment!r}')
    if not (math.isfinite(angle) and 0.0 <= angle <= math.pi + 1e-12):
        raise TimeLawError(f'angle: expected a geodesic angle in [0, pi], got {angle!r}')
    if not (math.isfinite(mu_dot0) and mu_dot0 >= 0.0):
        raise TimeLawError(f'mu_dot0: expected a finite path velocity >= 0, got {mu_dot0!r}')
    if not math.isfinite(t0):
        raise TimeLawError(f't0: expected a finite start time, got {t0!r}')
    if not (isinstance(min_intervals, int) and min_intervals >= 1):
        raise TimeLawError(f'min_intervals: expected an int >= 1, got {min_intervals!r}')
    n_sub = max(intervals_per_segment, -(-min_intervals // spline.n_segments))
    lo_a, lo_b, up_a, up_b, cap, delta = _bernstein_rows(spline, limits, n_sub)
    lo_a, lo_b, up_a, up_b, cap = _add_angular(lo_a, lo_b, up_a, up_b, cap, angle, limits, delta)
    n = cap.size
    # largest x with a non-empty u interval: lower line r <= upper line s
    db = lo_b[:, :, None] - up_b[:, None, :]
    da = up_a[:, None, :] - lo_a[:, :, None]
    with np.errstate(divide='ignore', invalid='ignore'):
        pair = np.where(db > 0.0, da / np.where(db > 0.0, db, 1.0), np.inf)
    cap = np.minimum(cap, pair.min(axis=(1, 2)))
    # x_{i+1} >= 0 must stay reachable: x + 2 delta (A_up + B_up x) >= 0 for every upper line
    kk = 1.0 + 2.0 * delta * up_b
    with np.errstate(divide='ignore', invalid='ignore'):
        neg = np.where(kk < 0.0, 2.0 * delta * up_a / np.where(kk < 0.0, -kk, 1.0), np.inf)
    cap = np.minimum(cap, neg.min(axis=1))
    # backward pass: x <= p h + q for each lower line with 1 + 2 delta B_lo > 0
    k = 1.0 + 2.0 * delta * lo_b
    ok = k > 0.0
    ks = np.where(ok, k, 1.0)
    p_back = np.where(ok, 1.0 / ks, 0.0).tolist()
    q_back = np.where(ok, -2.0 * delta * lo_a / ks, np.inf).tolist()
    cap_l = cap.tolist()
    h = [0.0] * (n + 1)
    hn = 0.0
    for i in range(n - 1, -1, -1):
        hi = cap_l[i]
        for p, q in zip(p_back[i], q_back[i]):
            v = p * hn + q
            if v < hi:  # noqa: PLR1730 (inner loop: cheaper than a min() call)
                hi = v
        h[i] = hn = hi
    x0 = mu_dot0 * mu_dot0
    if x0 > h[0] * (1.0 + 1e-12):
        raise TimeLawError(f'mu_dot0: {mu_dot0!r} 1/s exceeds the largest path velocity '
                           f'{math.sqrt(h[0])!r} 1/s from which the path end can be reached at rest')
    # forward pass
    upa, upb = up_a.tolist(), up_b.tolist()
    two_d = 2.0 * delta
    xs = [0.0] * (n + 1)
    us = [0.0] * n
    xs[0] = xc = min(x0, h[0])
    for i in range(n):
        ui = (h[i + 1] - xc) / two_d
        for a_, b_ in zip(upa[i], upb[i]):
            v = a_ + b_ * xc
            if v < ui:  # noqa: PLR1730 (inner loop: cheaper than a min() call)
                ui = v
        xn = xc + two_d * ui
        if xn < 0.0:
            if xn < -1e-9 * max(xc, 1e-300):
                raise TimeLawError(f'path: no admissible path acceleration on interval {i} (degenerate path)')
            xn, ui = 0.0, -xc / two_d
        us[i] = ui
        xs[i + 1] = xc = xn
    x = np.array(xs)
    x[-1] = 0.0
    u = np.array(us)
    sq = np.sqrt(x)
    den = sq[:-1] + sq[1:]
    if np.any(den <= 0.0):
        raise TimeLawError('limits: the path velocity is zero inside the path (a limit or the path '
                           'derivative vanishes there)')
    t = np.concatenate([[0.0], np.cumsum(two_d / den)])
    mu_grid = np.linspace(0.0, 1.0, n + 1)
    for arr in (mu_grid, x, u, t):
        arr.setflags(write=False)
    return TimeLaw(t0=float(t0), mu_grid=mu_grid, x=x, u=u, t=t)


def path_velocity_acceleration(spline: BezierSpline, mu: np.ndarray, mu_dot: np.ndarray,
                               mu_ddot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r"""Eq. 17-18: :math:`v = r'\dot\mu`, :math:`a = r''\dot\mu^2 + r'\ddot\mu` (d/dmu includes (m-1)); (...,) -> (..., 3)."""
    d1 = spline.evaluate(mu, 1)
    d2 = spline.evaluate(mu, 2)
    md, mdd = np.asarray(mu_dot)[..., None], np.asarray(mu_ddot)[..., None]
    return d1 * md, d2 * md * md + d1 * mdd
