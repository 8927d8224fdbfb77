"""Obstacle primitives (paper sec. 1): sphere, cylinder, box, half-space plane.

Every primitive is a frozen dataclass with a pose in the inertial frame "world"
(SI units), an integer ``id`` unique within an :class:`ObstacleSet`, a ``group``
name (complex obstacles such as a tree are several primitives sharing a group,
see :mod:`boom_core.world.obstacle_groups`) and an optional linear ``velocity`` [m/s].

Geometry conventions (local frame = the pose's frame):

* :class:`Sphere` ``radius`` [m], centred at the pose position.
* :class:`Cylinder` ``radius``, ``height`` [m], axis = local z, centred.
* :class:`Box` ``size`` (3,) full edge lengths [m] along local x, y, z, centred.
* :class:`Plane` the solid half-space ``local z <= 0``: the pose position lies on
  the surface and the local +z axis is the outward normal.

Construction validates everything (finite values, positive sizes, orthonormal
rotations, unit quaternions within :data:`QUATERNION_NORM_TOL`) and raises
:class:`ObstacleError` naming the obstacle id and the bad field.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np

from boom_core.config.checks import finite_array, finite_number

from boom_core.geometry.orientation import matrix_to_quat

#: A quaternion is accepted when | ||q|| - 1 | <= this, then normalised.
QUATERNION_NORM_TOL = 1e-3
#: A rotation matrix is accepted when ||R^T R - I||_max <= this and det R > 0.
ROTATION_ORTHO_TOL = 1e-6


class ObstacleError(ValueError):
    """An obstacle description is invalid; the message names the id and field."""


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def as_vector3(value, what: str) -> np.ndarray:
    """``value`` as a finite float array (3,) (writable copy); ObstacleError naming ``what``."""
    return np.array(finite_array(value, what, (3,), error=ObstacleError))


def quaternion_to_rotation(quaternion_xyzw, what: str = 'quaternion') -> np.ndarray:
    """Rotation matrix (3,3) of a unit quaternion ``(x, y, z, w)``.

    Rejected (ObstacleError) unless finite with | ||q|| - 1 | <= QUATERNION_NORM_TOL;
    accepted quaternions are normalised first. The matrix is
    :func:`boom_core.geometry.orientation.quat_to_matrix`'s formula on Python floats (the same
    operations, so the same bits: tests/test_obstacles.py), ~10x cheaper than its batched numpy form
    for one quaternion (every /obstacles marker takes this path).
    """
    try:
        q = np.array(quaternion_xyzw, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ObstacleError(f'{what} must be 4 numbers (x, y, z, w), got {quaternion_xyzw!r}') from exc
    if q.shape != (4,) or not np.all(np.isfinite(q)):
        raise ObstacleError(f'{what} must be 4 finite numbers (x, y, z, w), got {quaternion_xyzw!r}')
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > QUATERNION_NORM_TOL:
        raise ObstacleError(f'{what} must be a unit quaternion (|norm - 1| <= {QUATERNION_NORM_TOL}), '
                            f'got norm {norm:.6g}')
    x, y, z, w = (q / norm).tolist()
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def rotation_to_quaternion(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion ``(x, y, z, w)`` with w >= 0 of a rotation matrix (3,3)."""
    return matrix_to_quat(rotation)


@dataclass(frozen=True)
class Pose:
    """Pose of an obstacle in "world": ``position`` (3,) [m], ``rotation`` (3,3).

    ``rotation`` maps local coordinates to world: ``p_world = position + rotation @ p_local``.
    """

    position: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))

    def __post_init__(self):
        p = as_vector3(self.position, 'pose.position')
        try:
            r = np.array(self.rotation, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ObstacleError(f'pose.rotation must be a 3x3 matrix, got {self.rotation!r}') from exc
        if r.shape != (3, 3) or not np.all(np.isfinite(r)):
            raise ObstacleError(f'pose.rotation must be a finite 3x3 matrix, got {self.rotation!r}')
        err = float(np.max(np.abs(r.T @ r - np.eye(3))))
        if err > ROTATION_ORTHO_TOL or np.linalg.det(r) <= 0:
            raise ObstacleError(f'pose.rotation must be a proper rotation (orthonormality error '
                                f'{err:.3g} > {ROTATION_ORTHO_TOL} or det <= 0)')
        object.__setattr__(self, 'position', _readonly(p))
        object.__setattr__(self, 'rotation', _readonly(r))

    @staticmethod
    def from_orientation(position, orientation=None) -> Pose:
        """Pose from a position and an orientation given as a quaternion (x, y, z, w),
        a rotation matrix (3,3) or ``None`` (identity)."""
        if orientation is None:
            return Pose(position)
        arr = np.asarray(orientation, dtype=float)
        if arr.size == 4:
            return Pose(position, quaternion_to_rotation(arr, 'pose.orientation'))
        return Pose(position, arr)

    def quaternion(self) -> np.ndarray:
        """Orientation as a unit quaternion (x, y, z, w), w >= 0."""
        return rotation_to_quaternion(self.rotation)


@dataclass(frozen=True, kw_only=True)
class Primitive:
    """Common fields of every obstacle primitive (abstract)."""

    id: int
    pose: Pose
    group: str = ''
    velocity: np.ndarray | None = None

    kind = 'primitive'

    def __post_init__(self):
        if isinstance(self.id, bool) or not isinstance(self.id, (int, np.integer)):
            raise ObstacleError(f'obstacle id must be an integer, got {self.id!r}')
        object.__setattr__(self, 'id', int(self.id))
        if not isinstance(self.pose, Pose):
            raise ObstacleError(f'{self.label}: pose must be a Pose, got {type(self.pose).__name__}')
        if not isinstance(self.group, str):
            raise ObstacleError(f'{self.label}: group must be a string, got {self.group!r}')
        if self.velocity is not None:
            try:
                v = as_vector3(self.velocity, 'velocity')
            except ObstacleError as exc:
                raise ObstacleError(f'{self.label}: {exc}') from None
            object.__setattr__(self, 'velocity', _readonly(v))
        self._validate_size()

    @property
    def label(self) -> str:
        """``'obstacle id 3 (sphere)'`` for error messages."""
        return f'obstacle id {self.id} ({self.kind})'

    def _positive(self, name: str, value) -> float:
        v = finite_number(value, f'{self.label}: {name}', error=ObstacleError, positive=True)
        object.__setattr__(self, name, v)
        return v

    def _validate_size(self) -> None:
        raise NotImplementedError

    def moved(self, pose: Pose, velocity=None) -> Primitive:
        """A copy at a new pose (and velocity, ``None`` keeps the old one)."""
        return dataclasses.replace(self, pose=pose,
                                   velocity=self.velocity if velocity is None else velocity)

    @property
    def speed(self) -> float:
        """|velocity| [m/s], 0 without a velocity."""
        return 0.0 if self.velocity is None else float(np.linalg.norm(self.velocity))


@dataclass(frozen=True, kw_only=True)
class Sphere(Primitive):
    """Solid sphere of ``radius`` [m] centred at the pose position."""

    radius: float
    kind = 'sphere'

    def _validate_size(self):
        self._positive('radius', self.radius)


@dataclass(frozen=True, kw_only=True)
class Cylinder(Primitive):
    """Solid cylinder, ``radius`` and ``height`` [m], axis local z, centred at the pose."""

    radius: float
    height: float
    kind = 'cylinder'

    def _validate_size(self):
        self._positive('radius', self.radius)
        self._positive('height', self.height)


@dataclass(frozen=True, kw_only=True)
class Box(Primitive):
    """Solid box with full edge lengths ``size`` (3,) [m] along local x, y, z, centred."""

    size: np.ndarray
    kind = 'box'

    def _validate_size(self):
        try:
            s = np.array(self.size, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            s = np.full(1, np.nan)
        if s.shape != (3,) or not np.all(np.isfinite(s)) or np.any(s <= 0):
            raise ObstacleError(f'{self.label}: size must be 3 finite numbers > 0, got {self.size!r}')
        object.__setattr__(self, 'size', _readonly(s))


@dataclass(frozen=True, kw_only=True)
class Plane(Primitive):
    """Solid half-space ``local z <= 0``; outward normal = local +z, surface through the pose position."""

    kind = 'plane'

    def _validate_size(self):
        pass

    @property
    def normal(self) -> np.ndarray:
        """Outward unit normal in world (3,)."""
        return self.pose.rotation[:, 2]


PRIMITIVE_TYPES: dict[str, type[Primitive]] = {c.kind: c for c in (Sphere, Cylinder, Box, Plane)}


class ObstacleSet:
    """Mutable container of primitives keyed by id (insertion order kept).

    ``revision`` increases on every change so that caches (fcl objects, packed
    arrays) can tell whether they are current.
    """

    def __init__(self, obstacles: Iterable[Primitive] = ()):
        self._items: dict[int, Primitive] = {}
        self.revision = 0
        for ob in obstacles:
            self.add(ob)

    def add(self, obstacle: Primitive) -> None:
        """Add a primitive; ObstacleError if its id is already present."""
        if not isinstance(obstacle, Primitive):
            raise ObstacleError(f'ObstacleSet.add expects a Primitive, got {type(obstacle).__name__}')
        if obstacle.id in self._items:
            raise ObstacleError(f'{obstacle.label}: id already in the obstacle set')
        self._items[obstacle.id] = obstacle
        self.revision += 1

    def put(self, obstacle: Primitive) -> None:
        """Add or replace the primitive with ``obstacle.id``."""
        if obstacle.id in self._items:
            self._items[obstacle.id] = obstacle
            self.revision += 1
        else:
            self.add(obstacle)

    def move(self, obstacle_id: int, pose: Pose, velocity=None) -> None:
        """Update the pose (and optionally the velocity [m/s]) of one obstacle."""
        self._items[obstacle_id] = self.get(obstacle_id).moved(pose, velocity)
        self.revision += 1

    def remove(self, obstacle_id: int) -> None:
        """Remove one obstacle; ObstacleError when the id is unknown."""
        self.get(obstacle_id)
        del self._items[obstacle_id]
        self.revision += 1

    def get(self, obstacle_id: int) -> Primitive:
        """The primitive with this id; ObstacleError naming the id when unknown."""
        try:
            return self._items[obstacle_id]
        except KeyError:
            raise ObstacleError(f'obstacle id {obstacle_id!r} is not in the obstacle set '
                                f'(ids: {sorted(self._items)})') from None

    def copy(self) -> ObstacleSet:
        """Shallow copy (primitives are immutable)."""
        return ObstacleSet(self._items.values())

    @property
    def ids(self) -> tuple[int, ...]:
        """Obstacle ids in insertion order."""
        return tuple(self._items)

    def __iter__(self) -> Iterator[Primitive]:
        return iter(tuple(self._items.values()))

    def __len__(self) -> int:
        return len(self._items)

    def __contains__(self, obstacle_id) -> bool:
        return obstacle_id in self._items

    def pose_signature(self) -> tuple:
        """Ids and poses as one comparable value: equal for two sets with the same geometry in place
        (``revision`` counts edits of one set; this compares sets, e.g. successive timeline samples)."""
        return tuple((o.id, o.pose.position.tobytes(), o.pose.rotation.tobytes()) for o in self._items.values())


def with_estimated_velocities(previous: ObstacleSet, current: ObstacleSet, dt: float,
                              only_missing: bool = False) -> ObstacleSet:
    """Copy of ``current`` whose velocities are finite differences of the poses.

    .. math:: v_k = (p_k^{current} - p_k^{previous}) / dt   [m/s]

    for every id present in both sets (with ``only_missing``: only for obstacles
    whose velocity is not given); obstacles new in ``current`` keep their own
    velocity (or none). ``dt`` [s] must be finite and > 0.
    """
    if not np.isfinite(dt) or dt <= 0:
        raise ObstacleError(f'dt must be finite and > 0 [s], got {dt!r}')
    out = ObstacleSet()
    for ob in current:
        if ob.id in previous and not (only_missing and ob.velocity is not None):
            v = (ob.pose.position - previous.get(ob.id).pose.position) / dt
            ob = dataclasses.replace(ob, velocity=v)
        out.add(ob)
    return out
