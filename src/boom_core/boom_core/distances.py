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

from .obstacles import ObstacleSet, Primitive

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
    of ``position`` (inf for planes).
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
    return PackedObstacles(
        ids=_ro([p.id for p in prims], int), kind=_ro(kind, int), position=_ro(position),
        rotation=_ro(rotation), speed=_ro([p.speed for p in prims]), cols=cols, size=size,
        rot_cat=_ro(rotation.transpose(1, 0, 2).reshape(3, -1)),
        local_offset=_ro(np.einsum('kij,ki->kj', rotation, position)),
        bounding_radius=_ro([_bounding_radius(p) for p in prims]))


def _bounding_radius(p: Primitive) -> float:
    if p.kind == 'plane':
        return float('inf')
    return float(np.linalg.norm(_size_row(p)))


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
    q = (p @ packed.rot_cat).reshape(p.shape[0], packed.count, 3) - packed.local_offset
    dist = np.empty(q.shape[:2])
    n_local = np.empty(q.shape)
    for code, cols in enumerate(packed.cols):
        if cols.stop > cols.start:
            dist[:, cols], n_local[:, cols] = _local_sd(code, q[:, cols], packed.size[code])
    normal = np.matmul(packed.rotation, n_local.transpose(1, 2, 0)).transpose(2, 0, 1)
    return dist, normal


def paired_point_distances(points: np.ndarray, obstacles, columns: np.ndarray):
    """Signed distance of point m to obstacle column ``columns[m]`` only.

    :param points: (M,3) [m]; :param columns: (M,) int in [0, K) (columns of
        ``pack_obstacles(obstacles)``).
    :returns: ``dist`` (M,), ``normal`` (M,3) as in :func:`point_distances`.
    """
    packed = pack_obstacles(obstacles)
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    cols = np.asarray(columns, dtype=int).reshape(-1)
    rot = packed.rotation[cols]
    q = np.einsum('mi,mij->mj', p - packed.position[cols], rot)
    dist = np.empty(p.shape[0])
    n_local = np.empty((p.shape[0], 3))
    kind = packed.kind[cols]
    for code, type_cols in enumerate(packed.cols):
        sel = np.flatnonzero(kind == code)
        if sel.size:
            size = packed.size[code][cols[sel] - type_cols.start]
            dist[sel], n_local[sel] = _local_sd(code, q[sel], size)
    return dist, np.einsum('mij,mj->mi', rot, n_local)


def nearest_surface_points(points: np.ndarray, dist: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Nearest surface points ``p - dist * normal``: points (N,3), dist (N,K), normal (N,K,3) -> (N,K,3)."""
    return np.asarray(points, dtype=float)[:, None, :] - dist[..., None] * normal


@dataclass(frozen=True)
class CapsuleClearance:
    """Signed clearance [m] between link capsules (n) and obstacles (K); < 0 = penetration.

    ``per_pair`` (n,K); ``per_link`` (n,) min over obstacles (+inf with no obstacles);
    ``nearest_obstacle`` (n,) obstacle id of that minimum (-1 with none); ``minimum``
    over all links, ``link`` its index (-1 with none), ``obstacle_id`` its obstacle.
    """

    per_pair: np.ndarray
    per_link: np.ndarray
    nearest_obstacle: np.ndarray
    minimum: float
    link: int
    obstacle_id: int


_GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0


def capsule_clearance(segments: np.ndarray, radii: np.ndarray, obstacles,
                      iterations: int = 48) -> CapsuleClearance:
    """Minimum signed distance between every capsule and every obstacle.

    .. math:: c_{lk} = \\min_{t \\in [0,1]} sd_k(a_l + t (b_l - a_l)) - \\rho_l

    found by golden-section search (``sd_k`` is convex along the segment), vectorized
    over all (link, obstacle) pairs; the bracket shrinks to 0.618^iterations of the
    segment length.

    :param segments: (n,2,3) [m] world endpoints a_l, b_l (Kinematics.link_capsules()).
    :param radii: (n,) [m] capsule radii rho_l.
    """
    packed = pack_obstacles(obstacles)
    seg = np.asarray(segments, dtype=float).reshape(-1, 2, 3)
    rad = np.asarray(radii, dtype=float).reshape(-1)
    n, k = seg.shape[0], packed.count
    if k == 0 or n == 0:
        return CapsuleClearance(np.zeros((n, k)), np.full(n, np.inf), np.full(n, -1, dtype=int),
                                float('inf'), -1, -1)
    a = np.repeat(seg[:, 0], k, axis=0)
    ab = np.repeat(seg[:, 1] - seg[:, 0], k, axis=0)
    cols = np.tile(np.arange(k), n)

    def f(t):
        return paired_point_distances(a + t[:, None] * ab, packed, cols)[0]

    lo, hi = np.zeros(n * k), np.ones(n * k)
    x1, x2 = hi - _GOLDEN * (hi - lo), lo + _GOLDEN * (hi - lo)
    f1, f2 = f(x1), f(x2)
    for _ in range(iterations):
        left = f1 <= f2
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        x_new = np.where(left, hi - _GOLDEN * (hi - lo), lo + _GOLDEN * (hi - lo))
        f_new = f(x_new)
        x1, x2 = np.where(left, x_new, x2), np.where(left, x1, x_new)
        f1, f2 = np.where(left, f_new, f2), np.where(left, f1, f_new)
    best = np.minimum.reduce([f1, f2, f(np.zeros(n * k)), f(np.ones(n * k))])
    per_pair = best.reshape(n, k) - rad[:, None]
    j = np.argmin(per_pair, axis=1)
    per_link = per_pair[np.arange(n), j]
    link = int(np.argmin(per_link))
    return CapsuleClearance(per_pair, per_link, packed.ids[j], float(per_link[link]), link,
                            int(packed.ids[j[link]]))
