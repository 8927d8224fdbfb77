"""Obstacles <-> ``visualization_msgs/MarkerArray`` (the /obstacles topic).

Convention (docs/interfaces.md, docs/obstacles.md); every marker in frame "world"
(an empty ``header.frame_id`` is read as "world"), SI units, ``marker.id`` =
obstacle id:

==========  =======  ==========================================================
primitive   type     geometry
==========  =======  ==========================================================
Sphere      SPHERE   ``scale.x = scale.y = scale.z`` = diameter (uniform, else
                     rejected); pose = centre
Box         CUBE     ``scale`` = full edge lengths along marker x y z; pose = centre
Cylinder    CYLINDER ``scale.x = scale.y`` = diameter (else rejected),
                     ``scale.z`` = height, axis = marker z; pose = centre
Plane       CUBE in  a visualisation slab whose TOP face (marker local +z) is the
            ns       plane surface: plane point = ``pose.position + scale.z/2 *
            ``plane`` (marker z axis)``, outward normal = marker z axis; written
            or       :data:`PLANE_EXTENT` x :data:`PLANE_EXTENT` x
            ``plane/ :data:`PLANE_THICKNESS` [m] (read: any size > 0)
            <group>``
==========  =======  ==========================================================

``ns`` = the obstacle group (``''`` allowed) for non-planes; for a plane ``plane``
(group ``''``) or ``plane/<group>``. A CUBE in a namespace ``plane`` /
``plane/...`` is always read as a plane, so a Box may not have such a group
(:func:`obstacles_to_marker_array` refuses it).

Velocity: markers have no velocity field. When an obstacle has a velocity [m/s] it
is written to ``marker.text`` as JSON ``{"velocity": [vx, vy, vz]}`` (repr floats:
exact round trip); an empty text means no velocity (``None``: consumers estimate it
from successive poses with :func:`boom_core.world.obstacles.with_estimated_velocities`).
A non-empty text must be a JSON object; its ``velocity`` key is optional.

Actions are applied in array order, incrementally, as RViz does
(:func:`apply_marker_array`): ADD (= MODIFY) adds or replaces the obstacle with
that id; DELETE removes the obstacle with that id when the marker ns is its ns or
empty (delete by id alone); DELETEALL removes every obstacle (all namespaces). An
invalid marker (non-finite pose or scale, zero/negative size, quaternion norm off
by more than :data:`boom_core.world.obstacles.QUATERNION_NORM_TOL`, unknown type or
action, frame other than "world", bad text) is rejected with a message naming its
ns and id; the rest of the array is applied.
"""
from __future__ import annotations

import json
import math
import struct
import threading

import numpy as np
from boom_core.world.obstacles import (
    Box,
    Cylinder,
    ObstacleError,
    ObstacleSet,
    Plane,
    Pose,
    Primitive,
    Sphere,
    quaternion_to_rotation,
)
from boom_ros import cdr
from boom_ros.marker_cdr import MarkerArrayView, read_marker_array
from geometry_msgs.msg import Pose as PoseMsg
from visualization_msgs.msg import Marker, MarkerArray

FRAME_ID = 'world'
PLANE_NS = 'plane'
#: Written size of a plane's visualisation slab [m] (x and y extent, thickness).
PLANE_EXTENT = 50.0
PLANE_THICKNESS = 0.02
#: SPHERE scale components (and CYLINDER x, y) must agree to this relative tolerance.
SCALE_UNIFORM_TOL = 1e-9
#: RGBA per primitive kind (visualisation only).
COLORS = {'sphere': (0.2, 0.7, 0.2, 0.6), 'cylinder': (0.6, 0.4, 0.2, 0.7),
          'box': (0.7, 0.7, 0.75, 0.6), 'plane': (0.5, 0.5, 0.5, 0.4)}
_TYPE_NAMES = {v: k for k, v in vars(Marker).items()
               if k.isupper() and isinstance(v, int) and k not in ('ADD', 'MODIFY', 'DELETE', 'DELETEALL')}


class ObstacleMsgError(ValueError):
    """Obstacles that cannot be written as markers; names the obstacle and field."""


def marker_ns(obstacle: Primitive) -> str:
    """Namespace of an obstacle's marker: its group, or ``plane`` / ``plane/<group>`` for a plane."""
    if obstacle.kind == 'plane':
        return f'{PLANE_NS}/{obstacle.group}' if obstacle.group else PLANE_NS
    return obstacle.group


def _is_plane_ns(ns: str) -> bool:
    return ns == PLANE_NS or ns.startswith(PLANE_NS + '/')


def _pose_msg(position, quaternion_xyzw) -> PoseMsg:
    p = PoseMsg()
    p.position.x, p.position.y, p.position.z = (float(v) for v in position)
    o = p.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in quaternion_xyzw)
    return p


def obstacle_to_marker(obstacle: Primitive, stamp, frame_id: str = FRAME_ID) -> Marker:
    """One ADD marker for ``obstacle`` (see the module docstring).

    ``stamp``: ``builtin_interfaces/Time``. Raises :class:`ObstacleMsgError` for a Box
    whose group would make it read back as a plane.
    """
    m = Marker(id=obstacle.id, ns=marker_ns(obstacle), action=Marker.ADD)
    m.header.stamp, m.header.frame_id = stamp, frame_id
    m.color.r, m.color.g, m.color.b, m.color.a = COLORS[obstacle.kind]
    position = obstacle.pose.position
    if obstacle.kind == 'sphere':
        m.type = Marker.SPHERE
        m.scale.x = m.scale.y = m.scale.z = 2.0 * obstacle.radius
    elif obstacle.kind == 'cylinder':
        m.type = Marker.CYLINDER
        m.scale.x = m.scale.y = 2.0 * obstacle.radius
        m.scale.z = obstacle.height
    elif obstacle.kind == 'box':
        if _is_plane_ns(m.ns):
            raise ObstacleMsgError(f'{obstacle.label}: group {obstacle.group!r} is reserved for planes '
                                   f'(a CUBE in ns {PLANE_NS!r} or {PLANE_NS + "/..."!r} is read as a plane)')
        m.type = Marker.CUBE
        m.scale.x, m.scale.y, m.scale.z = (float(s) for s in obstacle.size)
    else:  # plane: slab below the surface, its top face on the plane
        m.type = Marker.CUBE
        m.scale.x = m.scale.y = PLANE_EXTENT
        m.scale.z = PLANE_THICKNESS
        position = position - 0.5 * PLANE_THICKNESS * obstacle.pose.rotation[:, 2]
    m.pose = _pose_msg(position, obstacle.pose.quaternion())
    if obstacle.velocity is not None:
        m.text = json.dumps({'velocity': [float(v) for v in obstacle.velocity]})
    return m


def obstacles_to_marker_array(obstacles, stamp, frame_id: str = FRAME_ID,
                              deleteall_first: bool = True) -> MarkerArray:
    """MarkerArray of ``obstacles`` (an ObstacleSet or iterable of primitives).

    With ``deleteall_first`` the array starts with a DELETEALL marker, so it is the
    complete current set (what a latched /obstacles publisher sends).
    """
    out = []
    if deleteall_first:
        clear = Marker(action=Marker.DELETEALL)
        clear.header.stamp, clear.header.frame_id = stamp, frame_id
        out.append(clear)
    out.extend(obstacle_to_marker(ob, stamp, frame_id) for ob in obstacles)
    return MarkerArray(markers=out)


def marker_label(marker: Marker) -> str:
    """``"marker ns='tree' id=3"`` for messages."""
    return f'marker ns={marker.ns!r} id={marker.id}'


def _vector(v, what: str) -> np.ndarray:
    a = np.array([v.x, v.y, v.z], dtype=float)
    if not np.all(np.isfinite(a)):
        raise ObstacleError(f'{what} must be finite, got {a.tolist()}')
    return a


def _scale(marker: Marker) -> np.ndarray:
    s = _vector(marker.scale, 'scale')
    for name, value in zip('xyz', s):
        if value <= 0.0:
            raise ObstacleError(f'scale.{name} must be > 0, got {value!r}')
    return s


def _same(a: float, b: float) -> bool:
    return abs(a - b) <= SCALE_UNIFORM_TOL * max(abs(a), abs(b))


def _velocity(text: str):
    if not text:
        return None
    try:
        data = json.loads(text)
    except (ValueError, RecursionError):     # RecursionError: nesting deeper than the interpreter's limit
        data = None
    if not isinstance(data, dict):
        raise ObstacleError(f'text must be empty or a JSON object such as {{"velocity": [vx, vy, vz]}}, '
                            f'got {text[:80]!r}{" (truncated)" if len(text) > 80 else ""}')
    if 'velocity' not in data:
        return None
    v = data['velocity']
    if (not isinstance(v, list) or len(v) != 3
            or not all(isinstance(x, (int, float)) and not isinstance(x, bool) and _finite_float(x) for x in v)):
        raise ObstacleError(f'text velocity must be 3 finite numbers [m/s], got {str(v)[:80]}')
    return np.array(v, dtype=float)


def _finite_float(x: int | float) -> bool:
    """Whether ``x`` is a finite float64 (an int beyond its range, e.g. 1e400 written as digits, is not)."""
    try:
        return math.isfinite(float(x))
    except OverflowError:
        return False


def marker_to_obstacle(marker: Marker) -> Primitive:
    """The primitive an ADD marker describes; :class:`ObstacleError` naming the marker otherwise."""
    try:
        return _marker_to_obstacle(marker)
    except ObstacleError as exc:
        raise ObstacleError(f'{marker_label(marker)}: {exc}') from None


def _marker_to_obstacle(marker: Marker) -> Primitive:
    if marker.header.frame_id not in ('', FRAME_ID):
        raise ObstacleError(f'header.frame_id must be {FRAME_ID!r} (or empty), got {marker.header.frame_id!r}')
    if marker.type not in (Marker.SPHERE, Marker.CUBE, Marker.CYLINDER):
        name = _TYPE_NAMES.get(marker.type, 'unknown')
        raise ObstacleError(f'type {marker.type} ({name}) is not an obstacle type (SPHERE, CUBE, CYLINDER)')
    position = _vector(marker.pose.position, 'pose.position')
    o = marker.pose.orientation
    rotation = quaternion_to_rotation((o.x, o.y, o.z, o.w), 'pose.orientation')
    scale = _scale(marker)
    common = {'id': marker.id, 'velocity': _velocity(marker.text)}
    if marker.type == Marker.SPHERE:
        if not (_same(scale[0], scale[1]) and _same(scale[0], scale[2])):
            raise ObstacleError(f'SPHERE scale must be uniform (x = y = z = diameter), got {scale.tolist()}')
        return Sphere(pose=Pose(position, rotation), group=marker.ns, radius=0.5 * scale[0], **common)
    if marker.type == Marker.CYLINDER:
        if not _same(scale[0], scale[1]):
            raise ObstacleError(f'CYLINDER scale.x and scale.y must be equal (diameter), got {scale.tolist()}')
        return Cylinder(pose=Pose(position, rotation), group=marker.ns, radius=0.5 * scale[0],
                        height=scale[2], **common)
    if _is_plane_ns(marker.ns):
        surface = position + 0.5 * scale[2] * rotation[:, 2]
        return Plane(pose=Pose(surface, rotation), group=marker.ns[len(PLANE_NS) + 1:], **common)
    return Box(pose=Pose(position, rotation), group=marker.ns, size=scale, **common)


def apply_marker_array(current: ObstacleSet, msg: MarkerArray) -> tuple[ObstacleSet, list[str]]:
    """Apply the markers of ``msg`` in order to a copy of ``current`` (RViz semantics).

    Returns ``(obstacles, errors)``: the new set (``current`` is not modified) and one
    message per rejected marker (naming its ns and id); rejected markers change nothing.
    """
    out = current.copy()
    errors: list[str] = []
    for marker in msg.markers:
        if marker.action == Marker.DELETEALL:
            out = ObstacleSet()
        elif marker.action == Marker.DELETE:
            if marker.id in out and marker.ns in ('', marker_ns(out.get(marker.id))):
                out.remove(marker.id)
            else:
                where = f'ns {marker_ns(out.get(marker.id))!r}' if marker.id in out else 'no such id'
                errors.append(f'{marker_label(marker)}: DELETE matches no obstacle ({where}; '
                              f'ids: {sorted(out.ids)})')
        elif marker.action == Marker.ADD:
            try:
                out.put(marker_to_obstacle(marker))
            except ObstacleError as exc:
                errors.append(str(exc))
        else:
            errors.append(f'{marker_label(marker)}: unknown action {marker.action} '
                          f'(ADD/MODIFY = 0, DELETE = 2, DELETEALL = 3)')
    return out, errors


def coalesce_marker_arrays(msgs) -> MarkerArrayView:
    """One array (its ``markers``: those of ``msgs``, rclpy Markers or
    :class:`~boom_ros.marker_cdr.MarkerView` s) whose :func:`apply_marker_array` equals applying ``msgs`` in order (RViz
    semantics), with fewer markers: an ADD of an id is dropped when a later ADD of the same id
    follows with no DELETE of it in between (the later one replaces it), and everything before a
    DELETEALL is dropped. Equal for valid markers; when the later ADD is refused (its error is still
    reported), the obstacle keeps its state from before these messages instead of the earlier ADD.

    A consumer that runs at its own rate (the planner's timer) applies what queued since its last
    tick once: a burst of 1000 updates/s of a few obstacles costs it one small update per tick."""
    out: list = []
    last_add: dict = {}       # id -> index in out of its last ADD since its last DELETE
    for msg in msgs:
        for marker in msg.markers:
            if marker.action == Marker.DELETEALL:
                out, last_add = [marker], {}
                continue
            if marker.action == Marker.ADD:
                if marker.id in last_add:
                    out[last_add[marker.id]] = None
                last_add[marker.id] = len(out)
            elif marker.action == Marker.DELETE:
                last_add.pop(marker.id, None)
            out.append(marker)
    return MarkerArrayView([m for m in out if m is not None])


def starts_with_deleteall(data: bytes) -> bool:
    """Whether a *serialized* MarkerArray's first marker is a DELETEALL (the array then claims to be
    the complete set), peeked at without reading the rest (~6 us).

    XCDR1 little endian (encapsulation ``00 01 00 00``; offsets relative to the byte after it):
    ``markers`` count (uint32), then marker 0: header.stamp (8 bytes), header.frame_id and ns
    (strings: uint32 length incl. NUL + bytes, 4-aligned), id, type, action (int32). False for
    anything else (another encoding, an empty or truncated array)."""
    try:
        r = cdr.reader(data)
        if r is None or r.u32() < 1:
            return False
        r.stamp()
        r.skip_string()                                  # frame_id
        r.skip_string()                                  # ns
        r.u32()                                          # id
        r.u32()                                          # type
        return r.u32() == Marker.DELETEALL
    except struct.error:
        return False


def decode_marker_array(data: bytes) -> MarkerArrayView | MarkerArray:
    """A serialized /obstacles array for :func:`apply_marker_array`: the obstacle fields read directly
    (:func:`boom_ros.marker_cdr.read_marker_array`), or rclpy's message for any other layout;
    :class:`ObstacleMsgError` for bytes that are no MarkerArray."""
    view = read_marker_array(data)
    return view if view is not None else cdr.deserialize(data, MarkerArray, ObstacleMsgError)


def complete_set_key(msg) -> tuple | None:
    """The content of a complete set (first marker DELETEALL) read by
    :func:`boom_ros.marker_cdr.read_marker_array`, without the stamps: two arrays with equal keys
    give the same :func:`apply_marker_array` result (it reads no stamp), so a republished set can
    be recognised without applying it again. None for an rclpy message or an incremental array."""
    if not isinstance(msg, MarkerArrayView) or not msg.markers or msg.markers[0].action != Marker.DELETEALL:
        return None
    return tuple((m.header.frame_id, *m[1:]) for m in msg.markers)


class ObstacleQueue:
    """The serialized /obstacles arrays received since the last :meth:`take`, in arrival order.

    :meth:`push` costs a peek (:func:`starts_with_deleteall`) and an append, so a burst of arrays
    costs little where they arrive; nothing is decoded there. Thread safe for one thread pushing
    (an executor callback) and another taking (a loop): the decoding of :meth:`take` runs outside
    the lock. :meth:`take` decodes from the last array that starts with a DELETEALL *and* decodes (a
    complete set: what came before it no longer matters, so a burst of complete sets costs one
    decoding); a DELETEALL-first array that does not decode is refused there and supersedes nothing,
    so the valid arrays before it still apply. At most ``depth`` arrays are kept (beyond, the oldest
    is dropped; counted in ``dropped`` unless a later array claims to be complete, as a subscription's
    history of that depth would)."""

    def __init__(self, depth: int):
        self.depth = int(depth)
        self.dropped = 0
        self._items: list[tuple[bytes, bool]] = []     # (serialized array, starts with a DELETEALL)
        self._complete = 0                             # how many of them start with a DELETEALL
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return len(self._items)

    def push(self, data: bytes) -> None:
        complete = starts_with_deleteall(data)
        with self._lock:
            self._items.append((data, complete))
            self._complete += complete
            if len(self._items) > self.depth:
                _, was_complete = self._items.pop(0)
                self._complete -= was_complete
                if not self._complete:                 # no later complete set supersedes it
                    self.dropped += 1

    def take(self) -> list[MarkerArrayView | MarkerArray | ObstacleMsgError]:
        """The arrays to apply in arrival order (rclpy's message for what the direct reader could not
        read), an :class:`ObstacleMsgError` in place of each that is no MarkerArray; the queue is
        empty afterwards."""
        with self._lock:
            items, self._items, self._complete = self._items, [], 0
        decoded: dict[int, object] = {}
        start = 0
        for i in range(len(items) - 1, -1, -1):       # the last complete set that decodes
            if items[i][1]:
                decoded[i] = msg = _decoded_or_error(items[i][0])
                if not isinstance(msg, ObstacleMsgError):
                    start = i
                    break
        return [decoded[i] if i in decoded else _decoded_or_error(items[i][0]) for i in range(start, len(items))]


def _decoded_or_error(data: bytes):
    try:
        return decode_marker_array(data)
    except ObstacleMsgError as exc:
        return exc


def obstacles_from_marker_array(msg: MarkerArray) -> tuple[ObstacleSet, list[str]]:
    """The obstacle set a complete array describes: :func:`apply_marker_array` on an empty set."""
    return apply_marker_array(ObstacleSet(), msg)
