"""Elastic band over TCP path nodes (paper sec. 3.1, eq. 5-10; Quinlan & Khatib 1993).

Nodes ``r_1..r_m`` (m,3) [m] in world; the end nodes are fixed. Potentials and their
negative gradients (paper-notes items 1 and 2 correct the signs of eq. 6 and 8):

.. math::

    P_{int} = c_{int} \\sum_{i=1}^{m-1} |r_{i+1} - r_i|                          (5)

    f_{int,i} = c_{int} (u_i - u_{i-1}),\\quad u_i = (r_{i+1}-r_i)/|r_{i+1}-r_i|   (6, corrected)

    P_{ext} = \\sum_j \\sum_k \\tfrac12 c_{ext} (d_{0,k} - d_{jk})^2 \\;[d_{jk} < d_{0,k}]   (7)

    f_{ext,j} = c_{ext} \\sum_k (d_{0,k} - d_{jk}) n_{jk} \\;[d_{jk} < d_{0,k}]          (8, corrected)

with ``d_jk`` the signed closed-form distance of node j to obstacle k (< 0 inside) and
``n_jk`` the unit direction away from the obstacle (:mod:`boom_core.world.distances`): EVERY
primitive within its influence distance repels. Moving obstacles (paper sec. 4) get a
larger influence distance ``d_{0,k} = d_0 + k_v |v_k|``. Update (eq. 9-10):
``r_i += alpha f_i`` for the internal nodes with the step capped at ``max_step``, then
nodes are inserted/deleted so that every spacing stays in ``[min_spacing, max_spacing]``
(paper-notes item 8). Units: c_int [N], c_ext [N/m], alpha [m/N].
"""
from __future__ import annotations

import dataclasses
import enum
import itertools
from dataclasses import dataclass

import numpy as np

from boom_core.config.checks import finite_number
from boom_core.config.schema import load_schema
from boom_core.world.distances import (
    ObstaclePairs,
    PackedObstacles,
    distance_lower_bounds,
    obstacle_pairs,
    pack_obstacles,
    pair_distances,
    point_distances,
)


class BandError(ValueError):
    """Invalid band parameters or input; the message names the field and value."""


class BandStatus(enum.Enum):
    """Outcome of :func:`relax`."""

    CONVERGED = 'converged'            # max |f| over internal nodes < tolerance
    MAX_ITERATIONS = 'max_iterations'  # iteration budget used up (state still valid)
    INVALID = 'invalid'                # non-finite nodes or forces: input state returned


@dataclass(frozen=True)
class BandParams:
    """Elastic-band parameters (SI units; meaning, defaults and bounds: the ``boom_planner``
    schema). ``max_spacing >= 2 min_spacing`` is required so that splitting a long segment never
    creates a short one. ``clearance_margin`` [m]: collision free <=> clearance >= margin (the
    planner passes its ``safety_margin``).

    Build with :meth:`from_dict` (missing keys take the schema defaults); direct construction is
    validated the same way.
    """

    c_int: float                   # [N] contraction (tension) constant, eq. 5
    c_ext: float                   # [N/m] repulsion constant, eq. 7
    d0: float                      # [m] influence (protection) distance of static obstacles
    k_v: float                     # [s] d0_eff = d0 + k_v |v|
    alpha: float                   # [m/N] step gain, eq. 9
    max_step: float                # [m] per node and iteration
    min_spacing: float             # [m]
    max_spacing: float             # [m]
    tolerance: float               # [N] convergence: max |f| of internal nodes
    clearance_margin: float = 0.0  # [m] (not a parameter of its own: see the class docstring)

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The schema parameters of the band (every field but ``clearance_margin``)."""
        return tuple(f.name for f in dataclasses.fields(cls) if f.name != 'clearance_margin')

    @classmethod
    def from_dict(cls, mapping: dict | None = None, clearance_margin: float = 0.0) -> BandParams:
        """Validated parameters (missing keys: the ``boom_planner`` schema defaults); BandError."""
        return cls(**load_schema('boom_planner').resolve(mapping, names=cls.names(), error=BandError,
                                                         where='BandParams'), clearance_margin=clearance_margin)

    def __post_init__(self):
        load_schema('boom_planner').resolve({n: getattr(self, n) for n in self.names()}, names=self.names(),
                                            error=BandError, where='BandParams')
        finite_number(self.clearance_margin, 'BandParams.clearance_margin', error=BandError)


@dataclass(frozen=True)
class BandState:
    """Band nodes (m,3) [m] world, m >= 2, read-only; nodes[0], nodes[-1] are fixed."""

    nodes: np.ndarray

    def __post_init__(self):
        n = np.array(self.nodes, dtype=float)
        if n.ndim != 2 or n.shape[1] != 3 or n.shape[0] < 2:
            raise BandError(f'BandState.nodes must have shape (m>=2, 3), got {n.shape}')
        if not np.all(np.isfinite(n)):
            raise BandError('BandState.nodes must be finite')
        n.setflags(write=False)
        object.__setattr__(self, 'nodes', n)


@dataclass(frozen=True)
class BandReport:
    """Result of :func:`relax`: ``clearance`` [m] = min signed distance of any node to any
    obstacle (inf without obstacles), ``collision_free`` = clearance >= clearance_margin."""

    status: BandStatus
    iterations: int
    max_force: float
    clearance: float
    collision_free: bool
    node_count: int
    nearest_obstacle_id: int


def _segments(nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    seg = np.diff(nodes, axis=0)
    length = np.sqrt(np.einsum('ij,ij->i', seg, seg))
    return seg, length


def internal_potential(nodes: np.ndarray, c_int: float) -> float:
    """Eq. 5: ``c_int * sum_i |r_{i+1} - r_i|`` [J], nodes (m,3)."""
    return float(c_int * _segments(np.asarray(nodes, dtype=float))[1].sum())


def internal_forces(nodes: np.ndarray, c_int: float) -> np.ndarray:
    """Eq. 6 (corrected): ``f_i = c_int (u_i - u_{i-1})`` (m,3) [N] = -grad P_int, for every
    node including the (fixed) end nodes; zero-length segments contribute nothing."""
    seg, length = _segments(np.asarray(nodes, dtype=float))
    u = seg / np.where(length > 0, length, 1.0)[:, None]
    f = np.zeros((seg.shape[0] + 1, 3))
    f[:-1] += u
    f[1:] -= u
    return c_int * f


def effective_d0(obstacles, d0: float, k_v: float) -> np.ndarray:
    """Influence distance per obstacle column (K,) [m]: ``d0 + k_v |v_k|`` (paper sec. 4)."""
    return d0 + k_v * pack_obstacles(obstacles).speed


def external_potential(nodes: np.ndarray, obstacles, c_ext: float, d0_eff: np.ndarray) -> float:
    """Eq. 7 summed over every obstacle: ``sum_jk 1/2 c_ext (d0_k - d_jk)^2 [d_jk < d0_k]`` [J]."""
    dist, _ = point_distances(nodes, obstacles)
    pen = np.maximum(np.asarray(d0_eff)[None, :] - dist, 0.0)
    return float(0.5 * c_ext * np.sum(pen * pen))


def candidate_pairs(nodes: np.ndarray, packed: PackedObstacles, d0_eff: np.ndarray, margin: float = 0.0):
    """(node, column) index pairs that may lie within d0_eff: ``lb_jk < d0_k + margin`` with
    the :func:`boom_core.world.distances.distance_lower_bounds` (AABB distance for solids, exact
    half-space distance for planes); the other pairs exert no force (eq. 8)."""
    return np.nonzero(distance_lower_bounds(nodes, packed) < np.asarray(d0_eff) + margin)


#: [m] candidate pairs of :func:`relax` are selected with this extra margin and reused
#: until some node has moved farther than it from where they were selected.
CANDIDATE_MARGIN = 0.5


@dataclass(frozen=True)
class Candidates:
    """(node, obstacle) pairs selected at ``nodes_ref`` with ``margin`` [m].

    Valid for nodes ``r`` with the same count and ``max_j |r_j - ref_j| < margin``: the
    lower bound is 1-Lipschitz, so an excluded pair then still has ``lb >= d0``, i.e. no
    force. ``rows`` (M,) node indices, ``pairs`` the obstacle geometry, ``d0`` (M,) [m].
    """

    nodes_ref: np.ndarray
    margin: float
    rows: np.ndarray
    pairs: ObstaclePairs
    d0: np.ndarray

    def valid_for(self, nodes: np.ndarray) -> bool:
        """True when these candidates still cover every pair within d0 for ``nodes``."""
        if nodes.shape != self.nodes_ref.shape:
            return False
        delta = nodes - self.nodes_ref
        return bool(np.einsum('ij,ij->i', delta, delta).max(initial=0.0) < self.margin * self.margin)


def select_candidates(nodes: np.ndarray, obstacles, d0_eff: np.ndarray, margin: float = 0.0) -> Candidates:
    """:class:`Candidates` of ``nodes`` (m,3): :func:`candidate_pairs` with ``margin``."""
    packed = pack_obstacles(obstacles)
    r = np.array(nodes, dtype=float)
    d0 = np.asarray(d0_eff, dtype=float)
    j, k = candidate_pairs(r, packed, d0, margin) if packed.count else (np.zeros(0, int), np.zeros(0, int))
    return Candidates(r, float(margin), j, obstacle_pairs(packed, k), d0[k])


def external_forces(nodes: np.ndarray, obstacles, c_ext: float, d0_eff: np.ndarray,
                    candidates: Candidates | None = None) -> np.ndarray:
    """Eq. 8 (corrected): ``f_j = c_ext sum_k (d0_k - d_jk) n_jk [d_jk < d0_k]`` (m,3) [N].

    Only candidate pairs are evaluated (closed forms, paired): ``candidates`` when given
    (the caller guarantees :meth:`Candidates.valid_for`), else :func:`candidate_pairs`."""
    r = np.asarray(nodes, dtype=float)
    f = np.zeros(r.shape)
    if candidates is None:
        candidates = select_candidates(r, obstacles, d0_eff)
    j = candidates.rows
    if j.size == 0:
        return f
    dist, normal = pair_distances(r[j], candidates.pairs)
    w = c_ext * np.maximum(candidates.d0 - dist, 0.0)
    for i in range(3):
        f[:, i] = np.bincount(j, weights=w * normal[:, i], minlength=r.shape[0])
    return f


def respace(nodes: np.ndarray, min_spacing: float, max_spacing: float) -> np.ndarray:
    """Insert/delete nodes so that every spacing lies in [min_spacing, max_spacing] [m].

    A segment longer than max is split into ``ceil(l / max)`` equal parts; an internal
    node next to a segment shorter than min is deleted (the merged segment split again
    if too long). End nodes are never moved or deleted. With max >= 2 min both rules
    keep each other's bound, so the result satisfies both (except a band of two nodes
    shorter than min, which cannot be fixed)."""
    r = np.asarray(nodes, dtype=float)
    _, length = _segments(r)
    if length.min(initial=np.inf) >= min_spacing and length.max(initial=0.0) <= max_spacing:
        return r
    pts = list(r)
    while len(pts) > 2:
        lengths = [float(np.linalg.norm(pts[i + 1] - pts[i])) for i in range(len(pts) - 1)]
        i = int(np.argmin(lengths))
        if lengths[i] >= min_spacing:
            break
        drop = i + 1 if i == 0 else i if i + 1 == len(pts) - 1 else (
            i if lengths[i - 1] <= lengths[i + 1] else i + 1)
        del pts[drop]
    out = [pts[0]]
    for a, b in itertools.pairwise(pts):
        parts = max(1, int(np.ceil(np.linalg.norm(b - a) / max_spacing - 1e-12)))
        out.extend(a + (b - a) * (np.arange(1, parts + 1)[:, None] / parts))
    return np.array(out)


def initial_band(tcp_positions: np.ndarray, params: BandParams) -> BandState:
    """Initial band from a TCP polyline (P,3) [m] (e.g. FK of a joint-space straight line),
    resampled at equal arc length with spacing ``(min + max) / 2`` and then respaced."""
    p = np.asarray(tcp_positions, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 2 or not np.all(np.isfinite(p)):
        raise BandError(f'tcp_positions must be finite with shape (P>=2, 3), got {p.shape}')
    _, length = _segments(p)
    s = np.r_[0.0, np.cumsum(length)]
    target = 0.5 * (params.min_spacing + params.max_spacing)
    count = max(1, int(np.ceil(s[-1] / target)))
    s_new = np.linspace(0.0, s[-1], count + 1)
    nodes = np.column_stack([np.interp(s_new, s, p[:, i]) for i in range(3)])
    nodes[0], nodes[-1] = p[0], p[-1]
    return BandState(respace(nodes, params.min_spacing, params.max_spacing))


def band_forces(nodes: np.ndarray, packed: PackedObstacles, d0_eff: np.ndarray, params: BandParams,
                candidates: Candidates | None = None):
    """Total force ``f_int + f_ext`` (m,3) [N] with the end rows zeroed."""
    f = internal_forces(nodes, params.c_int) + external_forces(nodes, packed, params.c_ext, d0_eff, candidates)
    f[0] = 0.0
    f[-1] = 0.0
    return f


def band_step(nodes: np.ndarray, packed: PackedObstacles, d0_eff: np.ndarray, params: BandParams,
              candidates: Candidates | None = None):
    """One iteration (eq. 9-10): forces, capped step ``alpha f`` (|step| <= max_step), respacing.

    ``candidates``: reusable (node, obstacle) pairs valid for ``nodes`` (see :func:`relax`).
    :returns: new nodes (m',3) and max |f| over internal nodes [N]."""
    f = band_forces(nodes, packed, d0_eff, params, candidates)
    mag = np.sqrt(np.einsum('ij,ij->i', f, f))
    step = params.alpha * f
    step *= np.minimum(1.0, params.max_step / np.maximum(params.alpha * mag, 1e-300))[:, None]
    new = respace(nodes + step, params.min_spacing, params.max_spacing)
    return new, float(mag.max(initial=0.0))


def band_clearance(nodes: np.ndarray, obstacles) -> tuple[float, int]:
    """Min signed distance [m] of any node to any obstacle and that obstacle's id (inf, -1 if none)."""
    packed = pack_obstacles(obstacles)
    if packed.count == 0:
        return float('inf'), -1
    dist, _ = point_distances(nodes, packed)
    j, k = np.unravel_index(np.argmin(dist), dist.shape)
    return float(dist[j, k]), int(packed.ids[k])


def relax(state: BandState, obstacles, params: BandParams,
          max_iterations: int = 200) -> tuple[BandState, BandReport]:
    """Iterate :func:`band_step` until max |f| < tolerance or ``max_iterations``.

    The (node, obstacle) candidate pairs are selected with :data:`CANDIDATE_MARGIN` and
    reused while no node has moved farther than the margin (exact: the same forces as a
    fresh selection every iteration). Never raises on numerical trouble: returns the
    input state with INVALID.
    """
    packed = pack_obstacles(obstacles)
    d0_all = effective_d0(packed, params.d0, params.k_v)
    nodes = state.nodes
    status, max_force, it = BandStatus.MAX_ITERATIONS, float('inf'), 0
    candidates = None
    for it in range(1, int(max_iterations) + 1):  # noqa: B007 - the count is reported
        if candidates is None or not candidates.valid_for(nodes):
            candidates = select_candidates(nodes, packed, d0_all, CANDIDATE_MARGIN)
        new, max_force = band_step(nodes, packed, d0_all, params, candidates)
        if not (np.all(np.isfinite(new)) and np.isfinite(max_force)):
            status, nodes = BandStatus.INVALID, state.nodes
            break
        if max_force < params.tolerance:
            status = BandStatus.CONVERGED
            break
        nodes = new
    clearance, oid = band_clearance(nodes, packed)
    report = BandReport(status, it, max_force, clearance, bool(clearance >= params.clearance_margin),
                        int(nodes.shape[0]), oid)
    return (state if nodes is state.nodes else BandState(nodes)), report
