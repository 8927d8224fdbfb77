r"""Can the boom reach a TCP pose within its joint limits? (checked before a task is planned)

Two tests, cheap first:

1. **Reach radius** (necessary): the TCP of any configuration lies within
   :math:`R_{max} = \sum_k |o_k| + \sum_{prismatic} \max(|q_{min}|, |q_{max}|) + |t_{tcp}|` of the
   base joint's origin, with :math:`o_k` the fixed joint origins of the chain (each in its
   parent frame: rotations do not change their lengths) and :math:`t_{tcp}` the TCP offset.
   A goal farther away is unreachable without any solve.
2. **Inverse kinematics** (sufficient, up to the tolerances): a bounded least-squares solve
   (scipy's trust-region-reflective ``least_squares``, bounds = the joint limits) of the pose
   residual

   .. math::

       r(q) = \begin{bmatrix} p(q) - p_{goal} \\ \ell\,\log(R_{goal} R(q)^T) \end{bmatrix}, \qquad
       \frac{\partial r}{\partial q} \approx \begin{bmatrix} J_v \\ -\ell J_\omega \end{bmatrix}

   (world-aligned TCP Jacobian in actuator coordinates; the rotation rows use the small-error
   form of the log map's derivative, exact at the solution), with the length scale
   :math:`\ell` [m/rad] weighting orientation against position, from several seeds
   (the caller's, the home configuration, the middle of the limits, then seeded random ones).
   The pose is reachable when a seed converges to within ``position_tolerance`` [m] and
   ``orientation_tolerance`` [rad].

A pose may also be reachable only outside the shipped limits: that is "unreachable" here, since
the planner must never plan what the controller would have to break a limit for.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from boom_core.geometry.orientation import check_rotation, log_so3
from boom_core.robot.kinematics import Kinematics
from boom_core.robot.model import JOINT_NAMES, BoomModel


@dataclass(frozen=True)
class Reachability:
    """Outcome of :func:`check_reachable`: ``reachable``, a ``reason`` (human-readable, names the figures),
    the best configuration found ``q`` (12,) (None when the radius test failed), its position error
    [m] and orientation error [rad], and the number of IK seeds tried."""

    reachable: bool
    reason: str
    q: np.ndarray | None
    position_error: float
    orientation_error: float
    seeds_tried: int


def reach_radius(model: BoomModel) -> tuple[np.ndarray, float]:
    """(centre (3,) [m], radius [m]) of a sphere that holds the TCP at every configuration (module doc, 1)."""
    chain = model.chain
    centre = np.asarray(chain[0].origin, dtype=float)
    radius = sum(float(np.linalg.norm(j.origin)) for j in chain[1:])
    for j in chain:
        if j.kind == 'prismatic':
            k = JOINT_NAMES.index(j.coordinate)
            radius += max(abs(float(model.q_min[k])), abs(float(model.q_max[k])))
    radius += float(np.linalg.norm(model.tcp_offset))
    return centre, radius


def check_reachable(model: BoomModel, position, rotation, seeds=(), *, kin: Kinematics | None = None,
                    position_tolerance: float = 1e-3, orientation_tolerance: float = math.radians(0.1),
                    length_scale: float = 5.0, random_seeds: int = 8, rng_seed: int = 0,
                    max_evaluations: int = 200) -> Reachability:
    """Whether the TCP pose (``position`` (3,) [m], ``rotation`` (3, 3) world <- tcp) is reachable within
    the joint limits (module doc). ``seeds``: configurations (12,) to try first (e.g. the start).
    Raises ValueError for a non-finite position or a matrix that is not a rotation."""
    p_goal = np.asarray(position, dtype=float)
    if p_goal.shape != (3,) or not np.all(np.isfinite(p_goal)):
        raise ValueError(f'position: expected 3 finite numbers, got {position!r}')
    r_goal = check_rotation('rotation', rotation)
    centre, radius = reach_radius(model)
    dist = float(np.linalg.norm(p_goal - centre))
    if dist > radius:
        return Reachability(False, f'the goal is {dist:.2f} m from the base, beyond the reach of '
                            f'{radius:.2f} m', None, dist - radius, float('nan'), 0)
    kin = kin or Kinematics(model)
    lo, hi = np.asarray(model.q_min, float), np.asarray(model.q_max, float)

    def residual(q):
        kin.update(q)
        return np.concatenate((kin.tcp_position() - p_goal,
                               length_scale * log_so3(r_goal @ kin.tcp_rotation().T)))

    def jacobian(q):
        kin.update(q)
        jac = kin.jacobian_tcp()
        return np.vstack((jac[:3], -length_scale * jac[3:]))

    rng = np.random.default_rng(rng_seed)
    candidates = [np.asarray(s, dtype=float) for s in seeds]
    candidates += [np.asarray(model.q_home, float), 0.5 * (lo + hi)]
    candidates += [lo + rng.random(12) * (hi - lo) for _ in range(random_seeds)]
    best = None
    for n, seed in enumerate(candidates, start=1):
        x0 = np.clip(seed, lo, hi) if seed.shape == (12,) and np.all(np.isfinite(seed)) else 0.5 * (lo + hi)
        # least_squares needs a strictly interior start for 'trf' with bounds
        x0 = np.clip(x0, lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))
        sol = least_squares(residual, x0, jac=jacobian, bounds=(lo, hi), method='trf',
                            xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=max_evaluations)
        r = residual(sol.x)
        e_pos, e_rot = float(np.linalg.norm(r[:3])), float(np.linalg.norm(r[3:]) / length_scale)
        if best is None or e_pos + length_scale * e_rot < best[1] + length_scale * best[2]:
            best = (np.array(sol.x), e_pos, e_rot)
        if e_pos <= position_tolerance and e_rot <= orientation_tolerance:
            return Reachability(True, f'reachable (IK from seed {n}: position error {e_pos:.1e} m, '
                                f'orientation error {math.degrees(e_rot):.1e} deg)', np.array(sol.x),
                                e_pos, e_rot, n)
    q, e_pos, e_rot = best
    return Reachability(False, f'no configuration within the joint limits reaches the goal pose: best of '
                        f'{len(candidates)} IK seeds misses it by {e_pos:.3f} m and {math.degrees(e_rot):.2f} deg',
                        q, e_pos, e_rot, len(candidates))
