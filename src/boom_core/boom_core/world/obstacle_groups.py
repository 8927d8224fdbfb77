"""Complex obstacles built from primitives and the scenario-YAML obstacle schema.

Groups (paper sec. 1: "buildings, trees and even overhead power lines"):

* :func:`tree`: cylinder trunk standing on ``base`` + sphere crown on top;
* :func:`building`: a box standing on the ground + the ground half-space;
* :func:`power_line`: a long thin cylinder between two points.

The YAML schema (documented with examples in docs/obstacles.md) is a list of
mappings under the top-level key ``obstacles``; each entry has a ``type`` (one of
:data:`ENTRY_KEYS`), an integer ``id`` and the keys listed there. Group entries
expand to several primitives with consecutive ids starting at ``id``.
"""
from __future__ import annotations


import numpy as np

from boom_core.world.allowed_contacts import GROUND_GROUP
from boom_core.world.obstacles import (
    Box,
    Cylinder,
    ObstacleError,
    ObstacleSet,
    Plane,
    Pose,
    Primitive,
    Sphere,
    as_vector3,
)


def rotation_from_z_axis(axis, what: str = 'axis') -> np.ndarray:
    """A rotation matrix (3,3) whose third column is the unit vector along ``axis`` (3,)."""
    a = as_vector3(axis, what)
    n = float(np.linalg.norm(a))
    if n < 1e-12:
        raise ObstacleError(f'{what} must be a non-zero vector, got {axis!r}')
    z = a / n
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def tree(first_id: int, base, trunk_radius: float, trunk_height: float, crown_radius: float,
         group: str = 'tree') -> tuple[Cylinder, Sphere]:
    """A tree: vertical trunk cylinder from ``base`` (3,) [m] up ``trunk_height``, and a
    sphere crown of ``crown_radius`` centred at the trunk top. Ids first_id, first_id+1."""
    b = as_vector3(base, f'tree id {first_id}: base')
    trunk = Cylinder(id=first_id, group=group, radius=trunk_radius, height=trunk_height,
                     pose=Pose(b + [0.0, 0.0, 0.5 * float(trunk_height)]))
    crown = Sphere(id=first_id + 1, group=group, radius=crown_radius,
                   pose=Pose(b + [0.0, 0.0, float(trunk_height)]))
    return trunk, crown


def building(first_id: int, footprint_center, size, yaw: float = 0.0, group: str = 'building',
             ground: bool = True) -> tuple[Primitive, ...]:
    """A building: box of ``size`` (3,) [m] standing on ``footprint_center`` (3,) rotated by
    ``yaw`` [rad] about world z, plus (``ground``) the half-space below the footprint
    height. Ids first_id (box, ``group``), first_id+1 (ground plane, group
    :data:`boom_core.world.allowed_contacts.GROUND_GROUP`: the turret stands on it, an allowed
    contact by default)."""
    c = as_vector3(footprint_center, f'building id {first_id}: footprint_center')
    s = np.asarray(size, dtype=float)
    cy, sy = np.cos(yaw), np.sin(yaw)
    rot = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    box = Box(id=first_id, group=group, size=s,
              pose=Pose(c + [0.0, 0.0, 0.5 * float(s.reshape(-1)[-1])], rot))
    if not ground:
        return (box,)
    return box, Plane(id=first_id + 1, group=GROUND_GROUP, pose=Pose(c))


def power_line(obstacle_id: int, start, end, radius: float, group: str = 'power_line') -> Cylinder:
    """A power line: cylinder of ``radius`` [m] from ``start`` (3,) to ``end`` (3,) [m]."""
    a = as_vector3(start, f'power_line id {obstacle_id}: start')
    b = as_vector3(end, f'power_line id {obstacle_id}: end')
    length = float(np.linalg.norm(b - a))
    if length <= 0:
        raise ObstacleError(f'power_line id {obstacle_id}: start and end must differ, got {start!r}')
    return Cylinder(id=obstacle_id, group=group, radius=radius, height=length,
                    pose=Pose(0.5 * (a + b), rotation_from_z_axis(b - a)))


#: YAML entry type -> (required keys, optional keys); every entry also has type, id, group.
ENTRY_KEYS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    'sphere': (('position', 'radius'), ('velocity',)),
    'cylinder': (('position', 'radius', 'height'), ('orientation', 'velocity')),
    'box': (('position', 'size'), ('orientation', 'velocity')),
    'plane': (('position',), ('normal', 'orientation', 'velocity')),
    'tree': (('base', 'trunk_radius', 'trunk_height', 'crown_radius'), ()),
    'building': (('footprint_center', 'size'), ('yaw', 'ground')),
    'power_line': (('start', 'end', 'radius'), ()),
}


def _entry_pose(e: dict, label: str) -> Pose:
    if 'normal' in e and 'orientation' in e:
        raise ObstacleError(f'{label}: give either normal or orientation, not both')
    rot = rotation_from_z_axis(e['normal'], f'{label}: normal') if 'normal' in e else None
    try:
        if rot is not None:
            return Pose(e['position'], rot)
        return Pose.from_orientation(e['position'], e.get('orientation'))
    except ObstacleError as exc:
        raise ObstacleError(f'{label}: {exc}') from None


def primitives_from_entry(entry: dict, index: int = 0) -> tuple[Primitive, ...]:
    """Primitives of one YAML obstacle entry (a mapping, see :data:`ENTRY_KEYS`)."""
    if not isinstance(entry, dict):
        raise ObstacleError(f'obstacles[{index}]: must be a mapping, got {entry!r}')
    kind = entry.get('type')
    oid = entry.get('id')
    label = f'obstacles[{index}] (id {oid!r}, type {kind!r})'
    if kind not in ENTRY_KEYS:
        raise ObstacleError(f'{label}: unknown type {kind!r}; valid types: {sorted(ENTRY_KEYS)}')
    if isinstance(oid, bool) or not isinstance(oid, int):
        raise ObstacleError(f'{label}: id must be an integer, got {oid!r}')
    required, optional = ENTRY_KEYS[kind]
    missing = [k for k in required if k not in entry]
    unknown = sorted(set(entry) - set(required) - set(optional) - {'type', 'id', 'group'})
    if missing or unknown:
        raise ObstacleError(f'{label}: missing keys {missing}, unknown keys {unknown}; '
                            f'required {list(required)}, optional {list(optional) + ["group"]}')
    group = entry.get('group', kind if kind in ('tree', 'building', 'power_line') else '')
    try:
        if kind == 'tree':
            return tree(oid, entry['base'], entry['trunk_radius'], entry['trunk_height'],
                        entry['crown_radius'], group)
        if kind == 'building':
            return building(oid, entry['footprint_center'], entry['size'],
                            float(entry.get('yaw', 0.0)), group, bool(entry.get('ground', True)))
        if kind == 'power_line':
            return (power_line(oid, entry['start'], entry['end'], entry['radius'], group),)
        common = {'id': oid, 'group': group, 'pose': _entry_pose(entry, label),
                  'velocity': entry.get('velocity')}
        if kind == 'sphere':
            return (Sphere(radius=entry['radius'], **common),)
        if kind == 'cylinder':
            return (Cylinder(radius=entry['radius'], height=entry['height'], **common),)
        if kind == 'box':
            return (Box(size=entry['size'], **common),)
        return (Plane(**common),)
    except ObstacleError as exc:
        msg = str(exc)
        raise ObstacleError(msg if msg.startswith('obstacles[') else f'{label}: {msg}') from None


def obstacles_from_config(entries) -> ObstacleSet:
    """ObstacleSet of a list of YAML entries; ObstacleError on the first bad entry."""
    if not isinstance(entries, list):
        raise ObstacleError(f'obstacles must be a list of mappings, got {type(entries).__name__}')
    out = ObstacleSet()
    for i, entry in enumerate(entries):
        for prim in primitives_from_entry(entry, i):
            try:
                out.add(prim)
            except ObstacleError as exc:
                raise ObstacleError(f'obstacles[{i}]: {exc}') from None
    return out
