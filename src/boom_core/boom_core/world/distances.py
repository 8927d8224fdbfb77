"""Vectorized closed-form signed distances from points and capsules to obstacle primitives.

Convention (used by the elastic band and by the proximity fall-backs):

* ``dist`` [m] is the signed distance ``sd(p)``: > 0 outside, 0 on the surface,
  < 0 inside (minus the penetration depth, i.e. the distance to the nearest surface);
* ``normal`` is the unit outward direction ``grad sd(p)``: it points AWAY from the
  obstacle (outside: from the nearest surface point towards the point; inside: towards
  the nearest surface point). The nearest surface point is always
  ``p - dist * normal`` (:func:`nearest_surface_points`).

Closed forms in the primitive's local frame, ``q = R^T (p - c)``:

* sphere:   ``sd = |q| - r``
* box:      ``a = |q| - h`` (h half extents); ``sd = |max(a, 0)|`` outside,
  ``max_i a_i`` inside
* cylinder: the same 2-D box formula on ``(rho, |q_z|)`` with ``rho = sqrt(q_x^2 + q_y^2)``
  and half extents ``(r, height/2)`` (side, cap and rim regions)
* plane (half-space ``q_z <= 0``): ``sd = q_z``

All four are exact signed distance functions of convex sets, hence convex along any
segment, which :func:`capsule_clearance` relies on.
"""
from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from boom_core.world.obstacles import ObstacleSet, Primitive

KIND_CODES = {'sphere': 0, 'cylinder': 1, 'box': 2, 'plane': 3}


def _ro(a, dtype=float) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=dtype)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class PackedObstacles:
    """Obstacle parameters as arrays for K obstacles, grouped by kind.

    Column j describes obstacle ``ids[j]``: the columns are sorted by kind (sphere,
    cylinder, box, plane; stable, i.e. in obstacle-set order within a kind).
    ``position`` (K,3) [m], ``rotation`` (K,3,3), ``speed`` (K,) [m/s], ``kind`` (K,)
    codes of :data:`KIND_CODES`; ``cols[code]`` the slice of columns of one kind and
    ``size[code]`` its parameters: sphere (k,1) radius, cylinder (k,2) radius and half
    height, box (k,3) half extents, plane (k,0). ``rot_cat`` (3,3K) = [R_1 ... R_K] and
    ``local_offset`` (K,3) = R_k^T c_k give all local coordinates in one product.
    ``bounding_radius`` (K,) [m]: every point of the obstacle lies within this distance
    of ``position`` (inf for planes). ``aabb_half`` (K,3) [m]: half extents of the tight
    world axis-aligned box centred on ``position`` that contains the obstacle (inf for
    planes), see :func:`aabb_half_extents`. ``plane_normal`` (P,3) / ``plane_offset`` (P,)
    of the plane columns: ``sd = p . n - offset``. ``box_half`` (K,3), ``rounding`` (K,):
    every solid as a rounded box for :func:`nearest_within` (see :func:`_rounded_box_sd`).
    ``groups`` (K,) the primitives' groups.
    """

    ids: np.ndarray
    kind: np.ndarray
    position: np.ndarray
    rotation: np.ndarray
    speed: np.ndarray
    cols: tuple[slice, ...]
    size: tuple[np.ndarray, ...]
    rot_cat: np.ndarray
    local_offset: np.ndarray
    bounding_radius: np.ndarray
    aabb_half: np.ndarray
    plane_normal: np.ndarray
    plane_offset: np.ndarray
    box_half: np.ndarray
    rounding: np.ndarray
    #: the ``group`` of each column's primitive (allowed contacts, :mod:`boom_core.world.allowed_contacts`)
    groups: tuple[str, ...] = ()

    @property
    def count(self) -> int:
        """Number of obstacles K."""
        return int(self.ids.shape[0])


def _size_row(p: Primitive) -> list[float]:
    if p.kind == 'sphere':
        return [p.radius]
    if p.kind == 'cylinder':
        return [p.radius, 0.5 * p.height]
    if p.kind == 'box':
        return list(0.5 * p.size)
    return []


def pack_obstacles(obstacles: ObstacleSet | Iterable[Primitive] | PackedObstacles) -> PackedObstacles:
    """Pack primitives (an ObstacleSet or any iterable of them) into arrays grouped by kind."""
    if isinstance(obstacles, PackedObstacles):
        return obstacles
    prims = sorted(obstacles, key=lambda p: KIND_CODES[p.kind])
    kind = np.array([KIND_CODES[p.kind] for p in prims], dtype=int)
    bounds = np.searchsorted(kind, np.arange(5))
    cols = tuple(slice(int(bounds[c]), int(bounds[c + 1])) for c in range(4))
    size = tuple(_ro(np.array([_size_row(p) for p in prims[cols[c]]], dtype=float)
                     .reshape(cols[c].stop - cols[c].start, w)) for c, w in enumerate((1, 2, 3, 0)))
    position = np.array([p.pose.position for p in prims], dtype=float).reshape(-1, 3)
    rotation = np.array([p.pose.rotation for p in prims], dtype=float).reshape(-1, 3, 3)
    aabb = aabb_half_extents(rotation, cols, size)
    box_half, rounding = np.full((kind.size, 3), np.inf), np.zeros(kind.size)
    box_half[cols[0]] = 0.0
    rounding[cols[0]] = size[0][:, 0]
    box_half[cols[1], 0], box_half[cols[1], 2] = size[1][:, 0], size[1][:, 1]
    box_half[cols[2]] = size[2]
    radius = np.full(kind.shape, np.inf)
    for c in range(3):
        radius[cols[c]] = np.sqrt(np.einsum('ki,ki->k', size[c], size[c]))
    return PackedObstacles(
        ids=_ro([p.id for p in prims], int), kind=_ro(kind, int), position=_ro(position),
        rotation=_ro(rotation), speed=_ro([p.speed for p in prims]), cols=cols, size=size,
        rot_cat=_ro(rotation.transpose(1, 0, 2).reshape(3, -1)),
        local_offset=_ro(np.einsum('kij,ki->kj', rotation, position)),
        bounding_radius=_ro(radius), aabb_half=_ro(aabb),
        plane_normal=_ro(rotation[cols[3], :, 2]),
        plane_offset=_ro(np.einsum('ki,ki->k', rotation[cols[3], :, 2], position[cols[3]])),
        box_half=_ro(box_half), rounding=_ro(rounding), groups=tuple(p.group for p in prims))


def same_obstacles(a: PackedObstacles, b: PackedObstacles) -> bool:
    """True when ``a`` and ``b`` hold the same obstacles in the same order: ids, kinds, poses, sizes,
    speeds and groups exactly equal (every distance to them is then the same; the rest of a
    :class:`PackedObstacles` is derived from these)."""
    return (a.groups == b.groups and a.cols == b.cols
            and all(np.array_equal(x, y) for x, y in ((a.ids, b.ids), (a.kind, b.kind), (a.position, b.position),
                                                       (a.rotation, b.rotation), (a.speed, b.speed)))
            and all(np.array_equal(x, y) for x, y in zip(a.size, b.size)))


def aabb_half_extents(rotation: np.ndarray, cols: tuple[slice, ...], size: tuple[np.ndarray, ...]) -> np.ndarray:
    """Half extents (K,3) [m] of the tightest world AABB of each obstacle, centred on its position.

    ``rotation`` (K,3,3), ``cols``/``size`` as in :class:`PackedObstacles`. Sphere: ``r``;
    cylinder with axis ``a = R e_z``: ``r sqrt(1 - a_i^2) + (height/2) |a_i|`` (the end
    discs swept along the axis); box: ``|R| h`` (elementwise |R|, h half edges); plane: inf.
    """
    out = np.full((rotation.shape[0], 3), np.inf)
    out[cols[0]] = size[0][:, :1]
    a = rotation[cols[1], :, 2]
    out[cols[1]] = (size[1][:, :1] * np.sqrt(np.maximum(1.0 - a * a, 0.0))
                    + size[1][:, 1:] * np.abs(a))
    out[cols[2]] = np.einsum('kij,kj->ki', np.abs(rotation[cols[2]]), size[2])
    return out


def _safe_div(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    return num / np.where(den > 0.0, den, 1.0)


def sphere_sd_local(q: np.ndarray, radius) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance and outward normal of a sphere, ``q = p - c`` (...,3) in any frame
    centred on the sphere, ``radius`` (...) [m]. At the centre the normal is +z."""
    n = np.sqrt(np.einsum('...i,...i->...', q, q))
    normal = _safe_div(q, n[..., None])
    normal[..., 2] += n == 0.0
    return n - radius, normal


def box_sd_local(q: np.ndarray, half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance and local outward normal of a box, local point ``q`` (...,3),
    half extents ``half`` (...,3) [m]. Inside, the normal is that of the nearest face
    (on an exact tie, the normalised sum of the tied face normals)."""
    s = np.copysign(1.0, q)
    a = np.abs(q) - half
    out = np.maximum(a, 0.0)
    dist = np.sqrt(np.einsum('...i,...i->...', out, out))
    normal = s * out
    normal /= np.where(dist > 0.0, dist, 1.0)[..., None]
    inside = dist == 0.0
    if inside.any():
        a_in = a[inside]
        amax = a_in.max(axis=-1)
        face = (a_in == amax[:, None]).astype(float)
        face /= np.sqrt(face.sum(axis=-1))[:, None]
        dist[inside] = amax
        normal[inside] = s[inside] * face
    return dist, normal


def cylinder_sd_local(q: np.ndarray, radius, half_height) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance and local outward normal of a cylinder (axis local z), local
    point ``q`` (...,3), ``radius`` and ``half_height`` (...) [m] (side, caps, rim).
    On the axis the radial direction is local +x."""
    rho = np.hypot(q[..., 0], q[..., 1])
    inv_rho = 1.0 / np.where(rho > 0.0, rho, 1.0)
    er_x = np.where(rho > 0.0, q[..., 0] * inv_rho, 1.0)
    er_y = q[..., 1] * inv_rho
    sz = np.copysign(1.0, q[..., 2])
    a_r = rho - radius
    a_z = np.abs(q[..., 2]) - half_height
    o_r = np.maximum(a_r, 0.0)
    o_z = np.maximum(a_z, 0.0)
    dist = np.hypot(o_r, o_z)
    inv = 1.0 / np.where(dist > 0.0, dist, 1.0)
    w_r = o_r * inv
    w_z = o_z * inv
    inside = dist == 0.0
    if inside.any():
        side = a_r[inside] >= a_z[inside]
        dist[inside] = np.where(side, a_r[inside], a_z[inside])
        w_r[inside] = side
        w_z[inside] = ~side
    normal = np.stack([w_r * er_x, w_r * er_y, w_z * sz], axis=-1)
    return dist, normal


def plane_sd_local(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance ``q_z`` and local normal +z of the half-space ``q_z <= 0``."""
    normal = np.zeros(q.shape)
    normal[..., 2] = 1.0
    return q[..., 2].copy(), normal


def _local_sd(code: int, q: np.ndarray, size: np.ndarray):
    """Dispatch one kind on local points ``q`` (...,3) with its ``size`` (...,w)."""
    if code == 0:
        return sphere_sd_local(q, size[..., 0])
    if code == 1:
        return cylinder_sd_local(q, size[..., 0], size[..., 1])
    if code == 2:
        return box_sd_local(q, size)
    return plane_sd_local(q)


def _local_distances(p: np.ndarray, packed: PackedObstacles, columns: np.ndarray | None = None):
    """Signed distances (N,c) and LOCAL normals (N,c,3) of points ``p`` (N,3) to the
    packed columns ``columns`` (sorted, so kinds stay contiguous; None = all)."""
    if columns is None:
        q = (p @ packed.rot_cat).reshape(p.shape[0], packed.count, 3) - packed.local_offset
        spans = [(code, cols, cols.start) for code, cols in enumerate(packed.cols)]
    else:
        rot_cols = (3 * columns[:, None] + np.arange(3)).reshape(-1)
        q = (p @ packed.rot_cat[:, rot_cols]).reshape(p.shape[0], columns.size, 3) - packed.local_offset[columns]
        b = np.searchsorted(packed.kind[columns], np.arange(5))
        spans = [(code, slice(int(b[code]), int(b[code + 1])), None) for code in range(4)]
    dist = np.empty(q.shape[:2])
    n_local = np.empty(q.shape)
    for code, span, start in spans:
        if span.stop > span.start:
            size = packed.size[code] if start is not None else \
                packed.size[code][columns[span] - packed.cols[code].start]
            dist[:, span], n_local[:, span] = _local_sd(code, q[:, span], size)
    return dist, n_local


def point_distances(points: np.ndarray, obstacles) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance of every point to every obstacle (closed forms above).

    :param points: (N,3) [m] world.
    :param obstacles: PackedObstacles, ObstacleSet or iterable of primitives (K); the
        columns of the result follow ``pack_obstacles(obstacles).ids``.
    :returns: ``dist`` (N,K) [m] (< 0 inside) and ``normal`` (N,K,3) unit world vectors
        pointing away from the obstacle.
    """
    packed = pack_obstacles(obstacles)
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    dist, n_local = _local_distances(p, packed)
    normal = np.matmul(packed.rotation, n_local.transpose(1, 2, 0)).transpose(2, 0, 1)
    return dist, normal


def distance_lower_bounds(points: np.ndarray, obstacles) -> np.ndarray:
    """Cheap lower bound ``lb`` (N,K) [m] of the signed distance, for pruning.

    Solids: Euclidean distance from the point to the obstacle's AABB (0 inside it), so
    ``sd >= lb`` whenever ``sd > 0``; hence ``lb >= limit > 0`` implies ``sd >= limit``.
    Planes: the exact signed distance ``p . n - offset``. Columns as in
    :func:`point_distances`.
    """
    packed = pack_obstacles(obstacles)
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    gap = np.abs(p[:, None, :] - packed.position[None, :, :]) - packed.aabb_half
    np.maximum(gap, 0.0, out=gap)
    lb = np.sqrt(np.einsum('nki,nki->nk', gap, gap))
    planes = packed.cols[3]
    if planes.stop > planes.start:
        lb[:, planes] = p @ packed.plane_normal.T - packed.plane_offset
    return lb


@dataclass(frozen=True)
class ObstaclePairs:
    """The obstacle side of M (point, obstacle column) pairs, gathered once so that
    :func:`pair_distances` can be called for many point sets (e.g. band iterations).

    ``columns`` (M,) columns of the PackedObstacles; ``position`` (M,3) [m] and
    ``rotation`` (M,3,3) of each pair's obstacle; ``kinds``: one ``(code, rows, size)``
    per kind present, ``rows`` the pair indices of that kind (``None`` when all pairs
    are of that kind) and ``size`` their parameters (see :class:`PackedObstacles`).
    """

    columns: np.ndarray
    position: np.ndarray
    rotation: np.ndarray
    kinds: tuple

    @property
    def count(self) -> int:
        """Number of pairs M."""
        return int(self.columns.shape[0])


def obstacle_pairs(obstacles, columns: np.ndarray) -> ObstaclePairs:
    """Gather the geometry of obstacle columns ``columns`` (M,) for :func:`pair_distances`."""
    packed = pack_obstacles(obstacles)
    cols = np.asarray(columns, dtype=int).reshape(-1)
    kind = packed.kind[cols]
    kinds = []
    for code, type_cols in enumerate(packed.cols):
        rows = np.flatnonzero(kind == code)
        if rows.size:
            size = packed.size[code][cols[rows] - type_cols.start]
            kinds.append((code, None if rows.size == cols.size else rows, size))
    return ObstaclePairs(cols, packed.position[cols], packed.rotation[cols], tuple(kinds))


def pair_distances(points: np.ndarray, pairs: ObstaclePairs) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance of point m to the obstacle of pair m: ``points`` (M,3) [m] ->
    ``dist`` (M,), ``normal`` (M,3) as in :func:`point_distances`."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    q = np.einsum('mi,mij->mj', p - pairs.position, pairs.rotation)
    if len(pairs.kinds) == 1 and pairs.kinds[0][1] is None:
        dist, n_local = _local_sd(pairs.kinds[0][0], q, pairs.kinds[0][2])
    else:
        dist = np.empty(p.shape[0])
        n_local = np.empty((p.shape[0], 3))
        for code, rows, size in pairs.kinds:
            dist[rows], n_local[rows] = _local_sd(code, q[rows], size)
    return dist, np.einsum('mij,mj->mi', pairs.rotation, n_local)


def paired_point_distances(points: np.ndarray, obstacles, columns: np.ndarray):
    """Signed distance of point m to obstacle column ``columns[m]`` only.

    :param points: (M,3) [m]; :param columns: (M,) int in [0, K) (columns of
        ``pack_obstacles(obstacles)``).
    :returns: ``dist`` (M,), ``normal`` (M,3) as in :func:`point_distances`.
    """
    return pair_distances(points, obstacle_pairs(obstacles, columns))


def nearest_within(points: np.ndarray, obstacles, limit: float):
    r"""Nearest obstacle of every point among those with ``sd <= limit`` [m] (limit > 0).

    One dense pass over all solids with a single formula (no per-kind dispatch, few
    numpy calls: the cost is dominated by call overhead up to hundreds of obstacles),
    every solid written as a rounded box in its local frame ``q = R^T (p - c)``:

    .. math:: a = |q'| - h',\quad sd = |\max(a, 0)| \;(\text{outside}) \text{ or }
              \max_i a_i \;(\text{inside}),\; - \rho

    sphere ``q' = q, h' = 0, rho = r``; box ``q' = q, h'`` = half edges, ``rho = 0``;
    cylinder ``q' = (sqrt(q_x^2 + q_y^2), 0, q_z), h' = (r, inf, height/2), rho = 0``
    (the inf axis never contributes: ``a_y = -inf``) -- identical to the per-kind closed
    forms of :func:`point_distances`; planes ``sd = p . n - offset``. The normal is
    evaluated for the nearest obstacle of each point only: ``sign(q') max(a,0) / |max(a,0)|``
    outside, the face normal of ``max_i a_i`` inside (ties: normalised sum), the radial
    component of a cylinder mapped back to ``(q_x, q_y) / rho`` (+x on the axis), +z at
    a sphere centre.

    :returns: ``dist`` (N,) [m] signed (inf when no obstacle is within ``limit``),
        ``normal`` (N,3) world, away from the obstacle (zeros then) and ``column`` (N,)
        of :func:`pack_obstacles` (-1 then).
    """
    packed = pack_obstacles(obstacles)
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    n = p.shape[0]
    dist, normal, column = np.full(n, np.inf), np.zeros((n, 3)), np.full(n, -1, dtype=int)
    if packed.count == 0 or n == 0:
        return dist, normal, column
    rows = np.arange(n)
    ks = packed.cols[3].start  # solids are the columns before the planes
    if ks:
        q = (p @ packed.rot_cat[:, :3 * ks]).reshape(n, ks, 3) - packed.local_offset[:ks]
        cyl = packed.cols[1]
        qg = q.copy()
        qg[:, cyl, 0] = np.hypot(q[:, cyl, 0], q[:, cyl, 1])
        qg[:, cyl, 1] = 0.0
        a = np.abs(qg) - packed.box_half[:ks]
        out = np.maximum(a, 0.0)
        d = np.sqrt(np.einsum('nki,nki->nk', out, out))
        a_max = np.maximum(np.maximum(a[..., 0], a[..., 1]), a[..., 2])  # (faster than max(axis=2))
        sd = np.where(d > 0.0, d, a_max) - packed.rounding[:ks]
        best = np.argmin(sd, axis=1)
        dist[:] = sd[rows, best]
        column[:] = best
        d_b, a_b, qg_b = d[rows, best], a[rows, best], qg[rows, best]
        nb = np.copysign(out[rows, best], qg_b) / np.where(d_b > 0.0, d_b, 1.0)[:, None]
        inside = d_b == 0.0
        if inside.any():
            face = (a_b[inside] == a_b[inside].max(axis=1, keepdims=True)).astype(float)
            nb[inside] = np.copysign(face / np.sqrt(face.sum(axis=1, keepdims=True)), qg_b[inside])
            centre = inside & (packed.kind[best] == KIND_CODES['sphere'])
            nb[centre] = (0.0, 0.0, 1.0)
        on_cyl = (best >= cyl.start) & (best < cyl.stop)
        if on_cyl.any():
            rho = qg_b[on_cyl, 0]
            q_b = q[rows[on_cyl], best[on_cyl]]
            er = np.where((rho > 0.0)[:, None], q_b[:, :2] / np.where(rho > 0.0, rho, 1.0)[:, None],
                          np.array([1.0, 0.0]))
            nb[on_cyl, :2] = nb[on_cyl, :1] * er
        normal[:] = np.einsum('nij,nj->ni', packed.rotation[best], nb)
    if packed.cols[3].stop > ks:
        sdp = p @ packed.plane_normal.T - packed.plane_offset
        k = np.argmin(sdp, axis=1)
        dp = sdp[rows, k]
        win = dp < dist
        dist[win], normal[win], column[win] = dp[win], packed.plane_normal[k[win]], ks + k[win]
    far = ~(dist <= limit)
    dist[far], normal[far], column[far] = np.inf, 0.0, -1
    return dist, normal, column


def nearest_surface_points(points: np.ndarray, dist: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Nearest surface points ``p - dist * normal``: points (N,3), dist (N,K), normal (N,K,3) -> (N,K,3)."""
    return np.asarray(points, dtype=float)[:, None, :] - dist[..., None] * normal


@dataclass(frozen=True)
class CapsuleClearance:
    """Signed clearance [m] between link capsules (n) and obstacles (K); < 0 = penetration.

    ``per_pair`` (n,K) (+inf for a pair that does not count: an allowed contact); ``per_link`` (n,)
    min over obstacles (+inf with none); ``nearest_obstacle`` (n,) obstacle id of that minimum (-1
    with none); ``minimum`` over all links, ``link`` its index (-1 with none), ``obstacle_id`` its
    obstacle.
    """

    per_pair: np.ndarray
    per_link: np.ndarray
    nearest_obstacle: np.ndarray
    minimum: float
    link: int
    obstacle_id: int


_GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0
_SPHERE, _PLANE = KIND_CODES['sphere'], KIND_CODES['plane']


def _grid_minima(a: np.ndarray, ab: np.ndarray, pairs: ObstaclePairs, stages: int) -> tuple[np.ndarray, np.ndarray]:
    """Minimum of the convex sd of pair m along its segment by nested grids: :data:`_GRID` samples
    over the bracket, then the bracket shrinks to the two grid steps around the best sample
    (a convex function has its minimum there); ``stages`` rounds, step 1/(G-1) * (2/(G-1))^(stages-1)."""
    m = a.shape[0]
    g = np.linspace(0.0, 1.0, _GRID)
    lo, width = np.zeros(m), np.ones(m)
    rows = np.arange(m)
    best_t, best_f = np.zeros(m), np.full(m, np.inf)
    for _ in range(stages):
        x = lo[:, None] + width[:, None] * g                        # (m, G)
        pts = a[:, None, :] + x[..., None] * ab[:, None, :]
        q = np.matmul(pts - pairs.position[:, None, :], pairs.rotation)
        f = np.empty((m, _GRID))
        for code, sel, size in pairs.kinds:
            qs = q if sel is None else q[sel]
            f_k = _solid_sd_only(code, qs, size)
            if sel is None:
                f = f_k
            else:
                f[sel] = f_k
        k = np.argmin(f, axis=1)
        best_t, best_f = x[rows, k], f[rows, k]
        step = width / (_GRID - 1)
        lo = np.clip(best_t - step, 0.0, 1.0)
        width = np.minimum(best_t + step, 1.0) - lo
    return best_t, best_f


def _solid_sd_only(code: int, q: np.ndarray, size: np.ndarray) -> np.ndarray:
    """Signed distance only (no normal) of local points ``q`` (m, G, 3) to m boxes (``size`` (m, 3)
    half extents) or cylinders (``size`` (m, 2) radius, half height): the formulas of
    :func:`box_sd_local` / :func:`cylinder_sd_local`."""
    if code == KIND_CODES['box']:
        a = np.abs(q) - size[:, None, :]
    else:
        a = np.stack((np.hypot(q[..., 0], q[..., 1]) - size[:, None, 0], np.abs(q[..., 2]) - size[:, None, 1]), axis=-1)
    out = np.maximum(a, 0.0)
    d = np.sqrt(np.einsum('...i,...i->...', out, out))
    return np.where(d > 0.0, d, a.max(axis=-1))


#: samples per stage of :func:`_grid_minima`
_GRID = 9


def segment_minima(a: np.ndarray, ab: np.ndarray, packed: PackedObstacles, cols: np.ndarray,
                   stages: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Closest parameter ``t`` (M,) in [0, 1] and signed distance ``sd`` (M,) [m] of segment m
    (``a`` (M,3) + t ``ab`` (M,3)) to obstacle column ``cols[m]``:
    :math:`t^* = \\arg\\min_t sd_k(a + t\\,ab)`.

    Closed forms for spheres (the projection of the centre, clipped) and planes (the endpoint with
    the smaller signed distance; sd is linear along the segment); boxes and cylinders by nested grids
    on the convex sd along the segment (:func:`_grid_minima`: 9 samples per stage, the bracket
    shrinks by 4 per stage; ``stages`` = 8 resolves 1/8 * 4^-7 = 7.6e-6 of the segment length, 4
    (the controller's) 1.95e-3, i.e. 12 mm on the 6 m arm1, 0.7 mm on the 0.35 m brush; the error
    of the minimum is at most that step times the slope of sd, <= 1, and second order at a smooth
    minimum).
    """
    m = cols.shape[0]
    t, sd = np.zeros(m), np.full(m, np.inf)
    if m == 0:
        return t, sd
    kind = packed.kind[cols]
    sph = np.flatnonzero(kind == _SPHERE)
    if sph.size:
        c = packed.position[cols[sph]] - a[sph]
        v = ab[sph]
        den = np.einsum('mi,mi->m', v, v)
        ts = np.clip(np.einsum('mi,mi->m', c, v) / np.where(den > 0.0, den, 1.0), 0.0, 1.0)
        t[sph] = ts
        sd[sph] = np.linalg.norm(a[sph] + ts[:, None] * v - packed.position[cols[sph]], axis=1) \
            - packed.size[_SPHERE][cols[sph] - packed.cols[_SPHERE].start, 0]
    pl = np.flatnonzero(kind == _PLANE)
    if pl.size:
        j = cols[pl] - packed.cols[_PLANE].start
        nrm, off = packed.plane_normal[j], packed.plane_offset[j]
        d0 = np.einsum('mi,mi->m', a[pl], nrm) - off
        d1 = d0 + np.einsum('mi,mi->m', ab[pl], nrm)
        t[pl] = d1 < d0
        sd[pl] = np.minimum(d0, d1)
    rest = np.flatnonzero((kind != _SPHERE) & (kind != _PLANE))
    if rest.size:
        t[rest], sd[rest] = _grid_minima(a[rest], ab[rest], obstacle_pairs(packed, cols[rest]), stages)
    return t, sd


def capsule_clearance(segments: np.ndarray, radii: np.ndarray, obstacles,
                      iterations: int = 8, counts: np.ndarray | None = None) -> CapsuleClearance:
    """Minimum signed distance between every capsule and every obstacle.

    .. math:: c_{lk} = \\min_{t \\in [0,1]} sd_k(a_l + t (b_l - a_l)) - \\rho_l

    (:func:`segment_minima`: closed forms for spheres and planes, nested grids on the convex sd for
    boxes and cylinders with ``iterations`` stages), vectorized over all (link, obstacle) pairs.

    :param segments: (n,2,3) [m] world endpoints a_l, b_l (Kinematics.link_capsules()).
    :param radii: (n,) [m] capsule radii rho_l.
    :param counts: (n,K) bool, the pairs that count (None: all), e.g.
        :meth:`boom_core.world.allowed_contacts.AllowedContacts.mask`; the others are +inf.
    """
    packed = pack_obstacles(obstacles)
    seg = np.asarray(segments, dtype=float).reshape(-1, 2, 3)
    rad = np.asarray(radii, dtype=float).reshape(-1)
    n, k = seg.shape[0], packed.count
    if k == 0 or n == 0:
        return CapsuleClearance(np.zeros((n, k)), np.full(n, np.inf), np.full(n, -1, dtype=int),
                                float('inf'), -1, -1)
    use = np.ones(n * k, dtype=bool) if counts is None else np.asarray(counts, dtype=bool).reshape(-1)
    sel = np.flatnonzero(use)
    rows, cols = sel // k, sel % k
    _, sd = segment_minima(seg[rows, 0], seg[rows, 1] - seg[rows, 0], packed, cols, iterations)
    per_pair = np.full(n * k, np.inf)
    per_pair[sel] = sd - rad[rows]
    per_pair = per_pair.reshape(n, k)
    j = np.argmin(per_pair, axis=1)
    per_link = per_pair[np.arange(n), j]
    link = int(np.argmin(per_link))
    ids = np.where(np.isfinite(per_link), packed.ids[j], -1)
    if not np.isfinite(per_link[link]):
        return CapsuleClearance(per_pair, per_link, ids, float('inf'), -1, -1)
    return CapsuleClearance(per_pair, per_link, ids, float(per_link[link]), link, int(packed.ids[j[link]]))


@dataclass(frozen=True)
class LinkNearest:
    """The closest point of each link capsule to the obstacles that count for it (within a reach).

    ``clearance`` (n,) [m] signed capsule clearance (+inf: nothing within the reach); ``t`` (n,) the
    parameter of the closest point on the capsule axis a + t (b - a); ``point`` (n,3) [m] that axis
    point (world); ``normal`` (n,3) unit gradient of the obstacle's signed distance at that point
    (away from the obstacle; zeros when nothing is near); ``obstacle_id`` (n,) (-1: none).
    """

    clearance: np.ndarray
    t: np.ndarray
    point: np.ndarray
    normal: np.ndarray
    obstacle_id: np.ndarray


def link_nearest(segments: np.ndarray, radii: np.ndarray, obstacles, reach: float,
                 counts: np.ndarray | None = None, stages: int = 4) -> LinkNearest:
    """:class:`LinkNearest` of every capsule (``segments`` (n,2,3), ``radii`` (n,)) among the obstacle
    pairs that count (``counts`` (n,K) bool, None: all) and may lie within ``reach`` [m].

    Pairs are pruned first by a lower bound of the capsule clearance: for planes the exact one (the
    smaller endpoint distance), for solids the distance from the obstacle's centre to the segment
    minus the obstacle's ``bounding_radius``, minus the capsule radius; the remaining pairs go through :func:`segment_minima`.
    """
    packed = pack_obstacles(obstacles)
    seg = np.asarray(segments, dtype=float).reshape(-1, 2, 3)
    rad = np.asarray(radii, dtype=float).reshape(-1)
    n, k = seg.shape[0], packed.count
    clear, t = np.full(n, np.inf), np.zeros(n)
    point, normal, ids = seg[:, 0].copy(), np.zeros((n, 3)), np.full(n, -1, dtype=int)
    if k == 0 or n == 0:
        return LinkNearest(clear, t, point, normal, ids)
    a, ab = seg[:, 0], seg[:, 1] - seg[:, 0]
    # solids: distance from the obstacle's centre to the segment minus its bounding radius
    c = packed.position[None] - a[:, None, :]                                   # (n, K, 3)
    den = np.einsum('ni,ni->n', ab, ab)
    u = np.clip(np.einsum('nki,ni->nk', c, ab) / np.where(den > 0.0, den, 1.0)[:, None], 0.0, 1.0)
    gap = c - u[..., None] * ab[:, None, :]
    lb = np.sqrt(np.einsum('nki,nki->nk', gap, gap)) \
        - np.where(np.isfinite(packed.bounding_radius), packed.bounding_radius, 0.0)[None]
    planes = packed.cols[_PLANE]
    if planes.stop > planes.start:
        lb[:, planes] = np.minimum(a @ packed.plane_normal.T, seg[:, 1] @ packed.plane_normal.T) - packed.plane_offset
    lb -= rad[:, None]
    near = lb < reach
    if counts is not None:
        near &= np.asarray(counts, dtype=bool)
    rows, cols = np.nonzero(near)
    if rows.size == 0:
        return LinkNearest(clear, t, point, normal, ids)
    tp, sd = segment_minima(a[rows], ab[rows], packed, cols, stages)
    c = sd - rad[rows]
    order = np.lexsort((c, rows))                      # by link, then clearance
    first = order[np.r_[True, rows[order][1:] != rows[order][:-1]]]
    links, cols_best = rows[first], cols[first]
    clear[links], t[links] = c[first], tp[first]
    point[links] = a[links] + tp[first, None] * ab[links]
    _, nb = pair_distances(point[links], obstacle_pairs(packed, cols_best))
    normal[links] = nb
    ids[links] = packed.ids[cols_best]
    return LinkNearest(clear, t, point, normal, ids)
