"""SO(3) helpers and the geodesic orientation interpolation of paper sec. 3.3 (eq. 19-27).

Conventions: rotation matrices map body coordinates to world coordinates
(``v_world = R @ v_body``); rotation vectors are ``axis * angle`` [rad] with the
angle in [0, pi]; quaternions are scalar-last ``(x, y, z, w)`` (the ROS and scipy
convention). Every function accepts stacks: leading dimensions broadcast. One (3,) rotation
vector takes a Python-float path in :func:`exp_so3`, :func:`right_jacobian` and
:func:`right_jacobian_dot` (the controller samples its trajectory with them every tick; numpy's
per-call overhead made the stacked path ~0.25 ms of the 2 ms period).

This module is the single place for the log/exp maps and quaternion conversions
(the controller uses :func:`log_so3` for its orientation error).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Largest squared angle [rad^2] the single-vector paths take on Python floats; beyond it (and for
#: NaN / Inf, where ``math`` raises instead of returning NaN) the stacked numpy path answers.
FLOAT_PATH_TH2 = 1e12
#: Below this angle [rad] the log map uses its series form (no axis is needed).
SMALL_ANGLE = 1e-6
#: Above this angle [rad] the axis comes from the symmetric part of R (paper-notes item 5):
#: eq. 22-23 divide by sin(angle), whose relative precision is lost near pi.
NEAR_PI_ANGLE = 0.75 * np.pi
#: A geodesic angle within this of pi [rad] counts as exactly pi, where the axis is not unique
#: (u and -u reach the same goal): :meth:`Geodesic.between` then applies its axis rule. Above the
#: rounding of a relative rotation built as "exactly pi" (~1e-16 rad), below any angle a user means
#: to be short of pi.
PI_AXIS_TOLERANCE = 1e-13
#: Axis rule at pi: world components within this of the largest magnitude count as tied [-]
PI_AXIS_TIE = 1e-9


def skew(v: np.ndarray) -> np.ndarray:
    r"""Skew-symmetric matrix :math:`\tilde v` with :math:`\tilde v w = v \times w`; (..., 3) -> (..., 3, 3)."""
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def vee(m: np.ndarray) -> np.ndarray:
    """Inverse of :func:`skew` applied to the skew part of ``m``: (..., 3, 3) -> (..., 3)."""
    m = np.asarray(m, dtype=float)
    return 0.5 * np.stack([m[..., 2, 1] - m[..., 1, 2],
                           m[..., 0, 2] - m[..., 2, 0],
                           m[..., 1, 0] - m[..., 0, 1]], axis=-1)


def rotation_tensor(axis: np.ndarray, angle: np.ndarray | float) -> np.ndarray:
    r"""Eq. 19: :math:`T(u,\beta) = \cos\beta I + \sin\beta \tilde u + (1-\cos\beta) u u^T`.

    axis: unit vector(s) (..., 3); angle [rad] (...,). Returns (..., 3, 3).
    """
    u = np.asarray(axis, dtype=float)
    b = np.asarray(angle, dtype=float)
    c, s = np.cos(b)[..., None, None], np.sin(b)[..., None, None]
    return c * np.eye(3) + s * skew(u) + (1.0 - c) * (u[..., :, None] * u[..., None, :])


def exp_so3(rotvec: np.ndarray) -> np.ndarray:
    r"""Exponential map :math:`\exp(\tilde\phi)` of rotation vectors (..., 3) -> (..., 3, 3).

    Rodrigues with :math:`\sin\theta/\theta` and :math:`(1-\cos\theta)/\theta^2`; Taylor series
    below :data:`SMALL_ANGLE` so that it is exact to rounding at and near zero.
    """
    phi = np.asarray(rotvec, dtype=float)
    if phi.shape == (3,) and (one := _float_vector(phi)) is not None:
        x, y, z, th2 = one
        th = math.sqrt(th2)
        if th < SMALL_ANGLE:
            a, b = 1.0 - th2 / 6.0, 0.5 - th2 / 24.0
        else:
            a, b = math.sin(th) / th, (1.0 - math.cos(th)) / th2
        return _i_ak_bk2(x, y, z, th2, a, b)
    th2 = np.sum(phi * phi, axis=-1)
    th = np.sqrt(th2)
    small = th < SMALL_ANGLE
    ths = np.where(small, 1.0, th)
    a = np.where(small, 1.0 - th2 / 6.0, np.sin(ths) / ths)
    b = np.where(small, 0.5 - th2 / 24.0, (1.0 - np.cos(ths)) / (ths * ths))
    k = skew(phi)
    return np.eye(3) + a[..., None, None] * k + b[..., None, None] * (k @ k)


def _float_vector(v: np.ndarray) -> tuple[float, float, float, float] | None:
    """(x, y, z, |v|^2) of a (3,) vector on Python floats when the float paths can take it
    (|v|^2 <= :data:`FLOAT_PATH_TH2`), else None (NaN, Inf or huge: ``math.sin(inf)`` and
    ``float ** n`` overflow raise)."""
    x, y, z = v.tolist()
    th2 = x * x + y * y + z * z
    return (x, y, z, th2) if th2 <= FLOAT_PATH_TH2 else None


def _i_ak_bk2(x: float, y: float, z: float, th2: float, a: float, b: float) -> np.ndarray:
    r""":math:`I + a\tilde\phi + b\tilde\phi^2` (3, 3) of one rotation vector on Python floats, with
    :math:`\tilde\phi^2 = \phi\phi^T - \theta^2 I` (one array, no numpy arithmetic: the single-vector
    path of :func:`exp_so3` and :func:`right_jacobian`, ~20x faster than the stacked one)."""
    bxy, bxz, byz = b * x * y, b * x * z, b * y * z
    return np.array(((1.0 + b * (x * x - th2), bxy - a * z, bxz + a * y),
                     (bxy + a * z, 1.0 + b * (y * y - th2), byz - a * x),
                     (bxz - a * y, byz + a * x, 1.0 + b * (z * z - th2))))


def _cross(a: tuple[float, float, float], b: tuple[float, float, float]) -> tuple[float, float, float]:
    """:math:`a \times b` of two 3-vectors on Python floats (``np.cross`` costs ~15-25 us per call)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """:math:`a \times b` of two (3,) vectors, (3,) (``np.cross`` without its ~15-25 us of overhead)."""
    return np.array(_cross(np.asarray(a, dtype=float).tolist(), np.asarray(b, dtype=float).tolist()))


def log_so3(rot: np.ndarray) -> np.ndarray:
    r"""Logarithm map: rotation vector :math:`u\theta`, :math:`\theta \in [0,\pi]`, of R (..., 3, 3) -> (..., 3).

    Angle: :math:`\theta = \mathrm{atan2}(|\mathrm{vee}(R)|, (\mathrm{tr}R - 1)/2)` (eq. 21 with
    the sine from the skew part, accurate at every angle). Axis: eq. 22-23 (skew part / sin)
    for :math:`\theta \le` :data:`NEAR_PI_ANGLE`; above it the symmetric part
    :math:`B = (R+R^T)/2 - \cos\theta I = (1-\cos\theta) u u^T` (eq. 24-25 generalised):
    the column of the largest diagonal gives u with the signs of the off-diagonal terms,
    and the overall sign is that of the skew part (arbitrary at exactly pi, where
    u and -u give the same R).
    """
    r = np.asarray(rot, dtype=float)
    w = vee(r)
    s = np.linalg.norm(w, axis=-1)
    c = np.clip(0.5 * (np.trace(r, axis1=-2, axis2=-1) - 1.0), -1.0, 1.0)
    th = np.arctan2(s, c)
    # regular and small angles: phi = w * theta / sin(theta)
    small = th < SMALL_ANGLE
    near = th > NEAR_PI_ANGLE
    scale = np.where(small, 1.0 + th * th / 6.0, th / np.where(small | near, 1.0, s))
    phi = w * scale[..., None]
    if np.any(near):
        phi = np.array(phi, copy=True)
        rn, cn, wn, thn = r[near], c[near], w[near], th[near]
        b = 0.5 * (rn + np.swapaxes(rn, -1, -2)) - cn[:, None, None] * np.eye(3)
        k = np.argmax(np.diagonal(b, axis1=-2, axis2=-1), axis=-1)
        col = np.take_along_axis(b, k[:, None, None], axis=-1)[..., 0]   # (1-c) u u_k
        u = col / np.linalg.norm(col, axis=-1, keepdims=True)
        sign = np.where(np.sum(u * wn, axis=-1) < 0.0, -1.0, 1.0)
        phi[near] = u * (sign * thn)[:, None]
    return phi


def _jacobian_coeffs(th2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(1 - cos t)/t^2 and (t - sin t)/t^3 with their series below SMALL_ANGLE."""
    th = np.sqrt(th2)
    small = th < SMALL_ANGLE
    ts = np.where(small, 1.0, th)
    a = np.where(small, 0.5 - th2 / 24.0, (1.0 - np.cos(ts)) / (ts * ts))
    b = np.where(small, 1.0 / 6.0 - th2 / 120.0, (ts - np.sin(ts)) / (ts * ts * ts))
    return a, b


def _jacobian_coeffs_one(th2: float) -> tuple[float, float]:
    """:func:`_jacobian_coeffs` of one squared angle on Python floats."""
    th = math.sqrt(th2)
    if th < SMALL_ANGLE:
        return 0.5 - th2 / 24.0, 1.0 / 6.0 - th2 / 120.0
    return (1.0 - math.cos(th)) / th2, (th - math.sin(th)) / (th2 * th)


def right_jacobian(rotvec: np.ndarray) -> np.ndarray:
    r"""Right Jacobian of SO(3): body angular velocity of :math:`R_0\exp(\phi(t))` is
    :math:`J_r(\phi)\dot\phi`, :math:`J_r = I - \frac{1-\cos\theta}{\theta^2}\tilde\phi
    + \frac{\theta-\sin\theta}{\theta^3}\tilde\phi^2`; (..., 3) -> (..., 3, 3)."""
    phi = np.asarray(rotvec, dtype=float)
    if phi.shape == (3,) and (one := _float_vector(phi)) is not None:
        x, y, z, th2 = one
        a, b = _jacobian_coeffs_one(th2)
        return _i_ak_bk2(x, y, z, th2, -a, b)
    a, b = _jacobian_coeffs(np.sum(phi * phi, axis=-1))
    k = skew(phi)
    return np.eye(3) - a[..., None, None] * k + b[..., None, None] * (k @ k)


def right_jacobian_inv(rotvec: np.ndarray) -> np.ndarray:
    r"""Inverse of :func:`right_jacobian`: :math:`I + \tfrac12\tilde\phi
    + (\frac{1}{\theta^2} - \frac{1+\cos\theta}{2\theta\sin\theta})\tilde\phi^2`
    (singular at theta = 2 pi; used for theta < pi/2); (..., 3) -> (..., 3, 3)."""
    phi = np.asarray(rotvec, dtype=float)
    th2 = np.sum(phi * phi, axis=-1)
    th = np.sqrt(th2)
    small = th < SMALL_ANGLE
    ts = np.where(small, 1.0, th)
    c = np.where(small, 1.0 / 12.0 + th2 / 720.0,
                 1.0 / (ts * ts) - (1.0 + np.cos(ts)) / (2.0 * ts * np.sin(ts)))
    k = skew(phi)
    return np.eye(3) + 0.5 * k + c[..., None, None] * (k @ k)


def right_jacobian_dot(rotvec: np.ndarray, rate: np.ndarray) -> np.ndarray:
    r"""Rate term :math:`\dot J_r(\phi)\,\dot\phi` for :math:`\phi(t)` with :math:`\dot\phi` = rate, (..., 3).

    With :math:`J_r = I - a(\theta^2)\tilde\phi + b(\theta^2)\tilde\phi^2` and
    :math:`\tilde{\dot\phi}\dot\phi = 0`: :math:`\dot J_r\dot\phi = 2(\phi\cdot\dot\phi)(-a'\tilde\phi + b'\tilde\phi^2)\dot\phi
    + b\,\tilde{\dot\phi}\tilde\phi\dot\phi` (a', b' derivatives in theta^2; series below 0.2 rad).
    """
    phi = np.asarray(rotvec, dtype=float)
    pd = np.asarray(rate, dtype=float)
    if (phi.shape == (3,) and pd.shape == (3,) and (one := _float_vector(phi)) is not None
            and (rate_one := _float_vector(pd)) is not None):
        return np.array(_right_jacobian_dot_one(one, rate_one[:3]))
    th2 = np.sum(phi * phi, axis=-1)
    th = np.sqrt(th2)
    small = th < 0.2
    ts = np.where(small, 1.0, th)
    sn, cs = np.sin(ts), np.cos(ts)
    da = np.where(small, -1 / 24 + th2 / 360 - th2 ** 2 / 13440 + th2 ** 3 / 907200,
                  (ts * sn - 2.0 + 2.0 * cs) / (2.0 * ts ** 4))
    db = np.where(small, -1 / 120 + th2 / 2520 - th2 ** 2 / 120960 + th2 ** 3 / 9979200,
                  (ts * (1.0 - cs) - 3.0 * ts + 3.0 * sn) / (2.0 * ts ** 5))
    _, b = _jacobian_coeffs(th2)
    k_pd = np.cross(phi, pd)
    k2_pd = np.cross(phi, k_pd)
    dot = 2.0 * np.sum(phi * pd, axis=-1)
    return (dot * -da)[..., None] * k_pd + (dot * db)[..., None] * k2_pd + b[..., None] * np.cross(pd, k_pd)


def _right_jacobian_dot_one(phi: tuple[float, float, float, float],
                            pd: tuple[float, float, float]) -> tuple[float, float, float]:
    """:func:`right_jacobian_dot` of one rotation vector (x, y, z, theta^2: :func:`_float_vector`) and
    rate on Python floats (same series rule)."""
    x, y, z, th2 = phi
    v = (x, y, z)
    th = math.sqrt(th2)
    if th < 0.2:
        da = -1 / 24 + th2 / 360 - th2 ** 2 / 13440 + th2 ** 3 / 907200
        db = -1 / 120 + th2 / 2520 - th2 ** 2 / 120960 + th2 ** 3 / 9979200
    else:
        sn, cs = math.sin(th), math.cos(th)
        da = (th * sn - 2.0 + 2.0 * cs) / (2.0 * th ** 4)
        db = (th * (1.0 - cs) - 3.0 * th + 3.0 * sn) / (2.0 * th ** 5)
    b = _jacobian_coeffs_one(th2)[1]
    k_pd = _cross(v, pd)
    k2_pd = _cross(v, k_pd)
    kk = _cross(pd, k_pd)
    dot = 2.0 * (x * pd[0] + y * pd[1] + z * pd[2])
    ca, cb = -dot * da, dot * db
    return tuple(ca * k_pd[i] + cb * k2_pd[i] + b * kk[i] for i in range(3))


def matrix_to_quat(rot: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w) with w >= 0 of rotation matrices (..., 3, 3) -> (..., 4).

    Shepperd's method: the largest of (w, x, y, z) is computed from the diagonal first.
    """
    r = np.asarray(rot, dtype=float)
    tr = np.trace(r, axis1=-2, axis2=-1)
    d = np.stack([r[..., 0, 0], r[..., 1, 1], r[..., 2, 2], tr], axis=-1)
    k = np.argmax(d, axis=-1)
    # candidate rows: 4 q_i q_j for the largest component i (order x, y, z, w)
    cand = np.stack([
        np.stack([1 + 2 * r[..., 0, 0] - tr, r[..., 0, 1] + r[..., 1, 0],
                  r[..., 0, 2] + r[..., 2, 0], r[..., 2, 1] - r[..., 1, 2]], axis=-1),
        np.stack([r[..., 0, 1] + r[..., 1, 0], 1 + 2 * r[..., 1, 1] - tr,
                  r[..., 1, 2] + r[..., 2, 1], r[..., 0, 2] - r[..., 2, 0]], axis=-1),
        np.stack([r[..., 0, 2] + r[..., 2, 0], r[..., 1, 2] + r[..., 2, 1],
                  1 + 2 * r[..., 2, 2] - tr, r[..., 1, 0] - r[..., 0, 1]], axis=-1),
        np.stack([r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0],
                  r[..., 1, 0] - r[..., 0, 1], 1 + tr], axis=-1)], axis=-2)
    q = np.take_along_axis(cand, k[..., None, None], axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., 3:4] < 0.0, -q, q)


def quat_to_matrix(quat: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of quaternions (x, y, z, w) (..., 4); normalised first."""
    q = np.asarray(quat, dtype=float)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(~np.isfinite(n)) or np.any(n < 1e-12):
        raise ValueError(f'quat: expected finite non-zero quaternions, got norms {np.ravel(n)}')
    x, y, z, w = np.moveaxis(q / n, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], axis=-1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], axis=-1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=-1)],
        axis=-2)


def check_rotation(name: str, rot: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """Validate a (3, 3) rotation matrix (finite, orthonormal, det +1); returns it as float array."""
    r = np.asarray(rot, dtype=float)
    if r.shape != (3, 3) or not np.all(np.isfinite(r)):
        raise ValueError(f'{name}: expected a finite (3, 3) rotation matrix, got {r!r}')
    if np.abs(r.T @ r - np.eye(3)).max() > tol or np.linalg.det(r) < 0.0:
        raise ValueError(f'{name}: not a proper rotation (R^T R != I or det < 0): {r!r}')
    return r


@dataclass(frozen=True)
class Geodesic:
    r"""Geodesic from ``rot_start`` (:math:`{}^IT_0`) to ``rot_goal`` (:math:`{}^IT_E`), eq. 20-27.

    ``axis`` u (3,) is in the START frame, ``angle`` :math:`\Delta\beta \in [0, \pi]` [rad];
    at angle 0 the axis is (0, 0, 0) and every rotation is ``rot_start``.

    **Axis at exactly pi** (within :data:`PI_AXIS_TOLERANCE`): u and -u reach the same goal; the
    geodesic turns about the one whose WORLD direction :math:`{}^IT_0 u` has its largest-magnitude
    component positive (components within :data:`PI_AXIS_TIE` of the largest count as tied: the
    first of x, y, z decides), and the angle is pi. So a half turn about the vertical turns
    counter-clockwise seen from above (+z), about a horizontal world axis towards +x or +y; the
    choice depends only on the two poses, never on the rounding of the relative rotation, and the
    motion is one rotation about that one axis.
    """

    rot_start: np.ndarray
    axis: np.ndarray
    angle: float

    @classmethod
    def between(cls, rot_start: np.ndarray, rot_goal: np.ndarray) -> Geodesic:
        r"""Eq. 20-25: :math:`{}^0T_E = ({}^IT_0)^T {}^IT_E`, angle and axis via :func:`log_so3`."""
        r0 = check_rotation('rot_start', rot_start)
        re = check_rotation('rot_goal', rot_goal)
        phi = log_so3(r0.T @ re)
        ang = float(np.linalg.norm(phi))
        axis = phi / ang if ang > 0.0 else np.zeros(3)
        if np.pi - ang <= PI_AXIS_TOLERANCE:
            ang = float(np.pi)
            world = r0 @ axis
            mag = np.abs(world)
            k = int(np.flatnonzero(mag >= mag.max() - PI_AXIS_TIE)[0])
            if world[k] < 0.0:
                axis = -axis
        r0 = r0.copy()
        r0.setflags(write=False)
        axis.setflags(write=False)
        return cls(rot_start=r0, axis=axis, angle=ang)

    @property
    def axis_world(self) -> np.ndarray:
        r"""Rotation axis in the world frame :math:`{}^IT_0 u`, (3,)."""
        return self.rot_start @ self.axis

    def rotation(self, mu: np.ndarray | float) -> np.ndarray:
        r"""Eq. 26: :math:`{}^IT_{tcp}(\mu) = {}^IT_0\,T(u, \Delta\beta\,\mu)`; mu (...,) -> (..., 3, 3)."""
        return self.rot_start @ rotation_tensor(self.axis, self.angle * np.asarray(mu, dtype=float))

    def angular_velocity(self, mu_dot: np.ndarray | float) -> np.ndarray:
        r"""Eq. 27 in WORLD frame (paper-notes item 6): :math:`\omega = {}^IT_0 u \Delta\beta \dot\mu`
        [rad/s]; mu_dot [1/s] (...,) -> (..., 3)."""
        return np.asarray(mu_dot, dtype=float)[..., None] * (self.angle * self.axis_world)

    def angular_acceleration(self, mu_ddot: np.ndarray | float) -> np.ndarray:
        r"""Eq. 27 in WORLD frame: :math:`\dot\omega = {}^IT_0 u \Delta\beta \ddot\mu` [rad/s^2], (...,) -> (..., 3)."""
        return self.angular_velocity(mu_ddot)
