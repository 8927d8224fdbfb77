"""What Foxglove's 3D panel needs to draw the boom, computed from the graph's messages (no node, no I/O).

Shared by the live relay (:mod:`boom_tools.view`) and the recording export
(:mod:`boom_tools.foxglove_export`), so a live run and a recording look the same:

* :func:`link_frames`: the transform of every URDF link relative to its parent link
  (:mod:`boom_core.robot.urdf`: ``world`` -> turret -> arm1 -> ... -> brush -> tcp) from the
  forward kinematics of a configuration q, as ``foxglove.FrameTransforms``; with them the
  URDF on ``/robot_description`` is drawn by Foxglove's URDF layer;
* :class:`SceneBuilder`: ``foxglove.SceneUpdate`` entities in frame ``world``: the link
  capsules (in their link frames, ``frame_locked``), the hydraulic cylinders of s1..s5 (drawn
  between their pivots, see :func:`cylinder_pivots`), the obstacles, the elastic band, the
  proximity sensors' distance vectors and the executed TCP path;
* :func:`metrics`: TCP tracking error against the controller's setpoint and the whole-boom
  clearance, for the plots of the layout (JSON).

:meth:`SceneBuilder.take` applies one decoded message of an input topic (:data:`INPUTS`).

Frames: ``world`` (z up); lengths [m], angles [rad], times [ns] since the Unix epoch.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from boom_core.config.schema import load_schema
from boom_core.robot.kinematics import Kinematics
from boom_core.robot.model import LINKAGE_NAMES, BoomModel
from boom_core.robot.urdf import ROOT_LINK, TCP_LINK
from boom_core.world.obstacles import Box, Cylinder, ObstacleSet, Plane, Sphere
from foxglove.messages import (
    ArrowPrimitive,
    Color,
    CubePrimitive,
    CylinderPrimitive,
    Duration,
    FrameTransform,
    FrameTransforms,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    Timestamp,
    Vector3,
)

#: graph topics the frames, the scene and the metrics are computed from
INPUTS = ('/joint_states', '/obstacles', '/planner/band', '/proximity', '/boom_controller/setpoint')
#: half extent [m] of the square drawn for a plane obstacle (an unbounded half-space)
PLANE_HALF_EXTENT = 30.0
#: thickness [m] of the slab drawn below a plane's surface
PLANE_THICKNESS = 0.05
#: the TCP path keeps a point when the TCP moved farther than this from the last kept point [m]
PATH_STEP = 0.01
#: the TCP path is sent in chunks of this many points: a full chunk is an entity of its own that
#: stays in the scene, only the growing last one is sent again (cost independent of the path length)
PATH_CHUNK = 200
#: iterations of the clearance search (bracket 0.618^k of the capsule length: 0.4 mm on 6 m)
CLEARANCE_ITERATIONS = 20

_BOOM = Color(r=0.95, g=0.65, b=0.1, a=1.0)
_CYLINDER = Color(r=0.4, g=0.4, b=0.45, a=1.0)
_OBSTACLE = Color(r=0.8, g=0.2, b=0.2, a=0.55)
_BAND = Color(r=0.1, g=0.7, b=0.2, a=1.0)
_PATH = Color(r=0.1, g=0.4, b=0.9, a=1.0)


def timestamp(t_ns: int) -> Timestamp:
    """A foxglove Timestamp of ``t_ns`` ns since the epoch."""
    return Timestamp(int(t_ns) // 1_000_000_000, int(t_ns) % 1_000_000_000)


def _v3(p) -> Vector3:
    x, y, z = (float(v) for v in p)
    return Vector3(x=x, y=y, z=z)


def _p3(p) -> Point3:
    x, y, z = (float(v) for v in p)
    return Point3(x=x, y=y, z=z)


def _quat(rot: np.ndarray) -> Quaternion:
    x, y, z, w = pin.Quaternion(np.asarray(rot, dtype=float)).coeffs().tolist()
    return Quaternion(x=x, y=y, z=z, w=w)


def _pose(position, rot: np.ndarray | None = None) -> Pose:
    return Pose(position=_v3(position), orientation=_quat(np.eye(3) if rot is None else rot))


def _z_onto(direction: np.ndarray) -> np.ndarray:
    """A rotation matrix taking local z onto the unit ``direction`` d (a cylinder's axis):
    :math:`R = R_z(\\psi) R_y(\\vartheta)`, :math:`\\vartheta = \\arccos d_z`, :math:`\\psi = \\mathrm{atan2}(d_y, d_x)`."""
    d = np.asarray(direction, dtype=float)
    ct, st = float(np.clip(d[2], -1.0, 1.0)), float(np.hypot(d[0], d[1]))
    cp, sp = (d[0] / st, d[1] / st) if st > 1e-12 else (1.0, 0.0)
    return np.array([[cp * ct, -sp, cp * st], [sp * ct, cp, sp * st], [-st, 0.0, ct]])


def _x_onto(direction: np.ndarray) -> np.ndarray:
    """A rotation matrix taking local x onto the unit ``direction`` (an arrow's axis): :func:`_z_onto`
    followed by the cyclic permutation x -> z."""
    return _z_onto(direction) @ np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]).T


# ---------------------------------------------------------------------------------------------- frames

@dataclass(frozen=True)
class LinkFrame:
    """The pose of ``child`` in ``parent``: translation (3,) [m], rotation (3, 3)."""

    parent: str
    child: str
    translation: np.ndarray
    rotation: np.ndarray


def link_frames(kin: Kinematics, q: np.ndarray, data: pin.Data | None = None) -> list[LinkFrame]:
    """Every URDF link relative to its parent at configuration ``q`` (12,) in eq. 1 order.

    With :math:`{}^{0}T_k` the world placement of link k (pinocchio FK of :math:`\\theta = g(q)`),
    link k in its parent: :math:`{}^{k-1}T_k = ({}^{0}T_{k-1})^{-1}\\,{}^{0}T_k` (pinocchio's
    ``liMi``); the last frame is ``tcp`` in the TCP link at the fixed TCP offset. Placements only
    (``pin.forwardKinematics`` on ``data``, default ``kin.data``), no Jacobians.
    """
    model = kin.model
    data = kin.data if data is None else data
    pin.forwardKinematics(kin.pin_model, data, kin.joint_angles(q))
    frames, parent = [], ROOT_LINK
    for k, joint in enumerate(model.chain):
        m = data.liMi[k + 1]
        frames.append(LinkFrame(parent, joint.link, m.translation.copy(), m.rotation.copy()))
        parent = joint.link
    frames.append(LinkFrame(model.tcp_link, TCP_LINK, np.array(model.tcp_offset), np.eye(3)))
    return frames


def frame_transforms(frames: Sequence[LinkFrame], t_ns: int) -> FrameTransforms:
    """The frames as one ``foxglove.FrameTransforms`` message stamped ``t_ns``."""
    ts = timestamp(t_ns)
    return FrameTransforms(transforms=[
        FrameTransform(timestamp=ts, parent_frame_id=f.parent, child_frame_id=f.child,
                       translation=_v3(f.translation), rotation=_quat(f.rotation)) for f in frames])


# ---------------------------------------------------------------------------------------------- scene

def cylinder_pivots(kin: Kinematics, data: pin.Data | None = None) -> list[tuple[np.ndarray, np.ndarray]]:
    """World end points (pivot on the preceding body, pivot on the driven link) of the cylinders s1..s5.

    The linkage of boom.yaml fixes only the triangle (a, b, gamma); for drawing, the pivot on the
    driven link lies at distance b along the link's x axis and the pivot on the preceding body at
    distance a at the angle :math:`-c` from the parent's x axis about the joint axis, so the
    angle between the pivot arms is :math:`\\gamma = \\theta + c` and the drawn cylinder has the
    length :math:`L = \\sqrt{a^2 + b^2 - 2ab\\cos\\gamma}` of the model. At the placements in ``data``
    (default ``kin.data``: the configuration of the last ``kin.update``).
    """
    model = kin.model
    data = kin.data if data is None else data
    lk = model.linkages
    out = []
    for k, name in enumerate(LINKAGE_NAMES):
        j = next(i for i, c in enumerate(model.chain) if c.coordinate == name)
        joint = model.chain[j]
        child = data.oMi[j + 1]
        parent_rot = data.oMi[j].rotation                 # the joint frame at theta = 0 (no origin rotation)
        arm_parent = pin.exp3(-lk.offset[k] * np.asarray(joint.axis)) @ np.array([1.0, 0.0, 0.0])
        p_parent = child.translation + parent_rot @ (lk.pivot_a[k] * arm_parent)
        p_child = child.translation + child.rotation @ np.array([lk.pivot_b[k], 0.0, 0.0])
        out.append((p_parent, p_child))
    return out


def _capsule_primitives(p0, p1, radius: float, color: Color) -> tuple[list, list]:
    """(cylinders, spheres) drawing a capsule between p0 and p1 (frame of the points)."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    axis = p1 - p0
    length = float(np.linalg.norm(axis))
    spheres = [SpherePrimitive(pose=_pose(p), size=_v3([2 * radius] * 3), color=color)
               for p in ((p0, p1) if length > 1e-9 else (p0,))]
    if length <= 1e-9:
        return [], spheres
    cyl = CylinderPrimitive(pose=_pose(0.5 * (p0 + p1), _z_onto(axis / length)),
                            size=_v3([2 * radius, 2 * radius, length]), bottom_scale=1.0, top_scale=1.0,
                            color=color)
    return [cyl], spheres


def obstacle_entity(world: ObstacleSet, t_ns: int) -> SceneEntity:
    """The obstacles as primitives in ``world`` (a plane: a square slab below its surface)."""
    cubes, spheres, cylinders = [], [], []
    for ob in world:
        pos, rot = ob.pose.position, ob.pose.rotation
        if isinstance(ob, Sphere):
            spheres.append(SpherePrimitive(pose=_pose(pos, rot), size=_v3([2 * ob.radius] * 3), color=_OBSTACLE))
        elif isinstance(ob, Cylinder):
            cylinders.append(CylinderPrimitive(pose=_pose(pos, rot), size=_v3([2 * ob.radius, 2 * ob.radius, ob.height]),
                                               bottom_scale=1.0, top_scale=1.0, color=_OBSTACLE))
        elif isinstance(ob, Box):
            cubes.append(CubePrimitive(pose=_pose(pos, rot), size=_v3(ob.size), color=_OBSTACLE))
        elif isinstance(ob, Plane):
            centre = pos - 0.5 * PLANE_THICKNESS * ob.normal
            cubes.append(CubePrimitive(pose=_pose(centre, rot),
                                       size=_v3([2 * PLANE_HALF_EXTENT, 2 * PLANE_HALF_EXTENT, PLANE_THICKNESS]),
                                       color=_OBSTACLE))
    return SceneEntity(timestamp=timestamp(t_ns), frame_id=ROOT_LINK, id='obstacles', cubes=cubes, spheres=spheres,
                       cylinders=cylinders)


def line_entity(entity_id: str, points: np.ndarray, t_ns: int, color: Color, thickness: float) -> SceneEntity:
    """A line strip through ``points`` (n, 3) in ``world``."""
    line = LinePrimitive(type=LinePrimitiveLineType.LineStrip, thickness=thickness, scale_invariant=True,
                         points=[_p3(p) for p in np.asarray(points, float).reshape(-1, 3)], color=color)
    return SceneEntity(timestamp=timestamp(t_ns), frame_id=ROOT_LINK, id=entity_id, lines=[line])


def distance_entity(points: np.ndarray, vectors: np.ndarray, valid: np.ndarray, t_ns: int,
                    sensing_range: float | None = None) -> SceneEntity:
    """An arrow from each valid sensor point along its distance vector (red near, green at the range;
    ``sensing_range`` [m] None: the proximity sensors' default, from their schema)."""
    if sensing_range is None:
        sensing_range = load_schema('proximity_sensor_sim').default('sensing_range')
    arrows = []
    for p, v in zip(np.asarray(points)[valid], np.asarray(vectors)[valid]):
        length = float(np.linalg.norm(v))
        if length < 1e-6:
            continue
        u = min(1.0, length / sensing_range)
        rot = _x_onto(v / length)
        head = min(0.15, 0.3 * length)
        arrows.append(ArrowPrimitive(pose=_pose(p, rot), shaft_length=length - head, shaft_diameter=0.03,
                                     head_length=head, head_diameter=0.08,
                                     color=Color(r=1.0 - u, g=u, b=0.1, a=1.0)))
    return SceneEntity(timestamp=timestamp(t_ns), frame_id=ROOT_LINK, id='distances', arrows=arrows,
                       lifetime=Duration(0, 500_000_000))


class SceneBuilder:
    """Accumulates the run (TCP path, last band, obstacles, distances) and builds SceneUpdates."""

    def __init__(self, model: BoomModel):
        self.model = model
        self.kin = Kinematics(model)
        self.data = self.kin.pin_model.createData()   # placements of the frames (the kin's data: metrics)
        self.path: list[np.ndarray] = []
        self.band: np.ndarray | None = None
        self.world: ObstacleSet | None = None
        self.distances: tuple | None = None   # (points, vectors, valid)
        self.setpoint: np.ndarray | None = None
        self.q: np.ndarray | None = None
        self.stamp_ns = 0                     # header stamp of the configuration q
        self._path_sent = 0                   # path chunks before this one were sent complete

    def take(self, topic: str, msg) -> list[LinkFrame] | None:
        """Apply a decoded message of an input topic; the link frames when it set a new configuration.

        Invalid messages (the boom_ros decoders refuse them) are ignored.
        """
        from boom_ros.joint_msgs import JointMsgError, joint_state_from_msg
        from boom_ros.obstacle_msgs import apply_marker_array
        from boom_ros.proximity_msgs import ProximityMsgError, proximity_from_msg
        if topic == '/joint_states':
            try:
                sample = joint_state_from_msg(msg)
            except JointMsgError:
                return None
            self.stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            return self.set_configuration(sample.q)
        if topic == '/obstacles':
            self.world, _ = apply_marker_array(self.world or ObstacleSet(), msg)
        elif topic == '/planner/band':
            self.band = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                                  for p in msg.poses]).reshape(-1, 3)
        elif topic == '/proximity':
            try:
                r = proximity_from_msg(msg)
            except ProximityMsgError:
                return None
            self.distances = (r.points, r.vector, r.valid())
        elif topic == '/boom_controller/setpoint':
            p = msg.pose.position
            self.setpoint = np.array([p.x, p.y, p.z])
        return None

    def metrics(self, clearance: bool = True) -> dict | None:
        """:func:`metrics` of the latest configuration (None before the first one); the clearance only
        when ``clearance`` (it is the costly part)."""
        if self.q is None:
            return None
        return metrics(self.kin, self.q, self.setpoint, self.world if clearance else None)

    def boom_entities(self, t_ns: int) -> list[SceneEntity]:
        """The link capsules, each in its link frame (frame_locked: it follows the FrameTransforms)."""
        out = []
        for joint in self.model.chain:
            cyl, sph = _capsule_primitives(joint.capsule_from, joint.capsule_to, joint.radius, _BOOM)
            out.append(SceneEntity(timestamp=timestamp(t_ns), frame_id=joint.link, id=f'boom/{joint.link}',
                                   frame_locked=True, cylinders=cyl, spheres=sph))
        return out

    def set_configuration(self, q: np.ndarray) -> list[LinkFrame]:
        """Take a new configuration: its link frames; the TCP joins the path when it moved > PATH_STEP."""
        self.q = np.asarray(q, dtype=float)
        frames = link_frames(self.kin, self.q, self.data)
        last = self.data.oMi[len(self.model.chain)]
        tcp = last.rotation @ np.asarray(self.model.tcp_offset) + last.translation
        if not self.path or np.linalg.norm(tcp - self.path[-1]) > PATH_STEP:
            self.path.append(tcp)
        return frames

    def path_entities(self, t_ns: int, full: bool) -> list[SceneEntity]:
        """The TCP path as entities ``tcp_path/<k>`` of PATH_CHUNK segments (consecutive chunks share their
        end point); ``full``: every chunk, else the chunks completed since the last call and the growing one."""
        n = len(self.path)
        if n < 2:
            return []
        last = (n - 2) // PATH_CHUNK                 # chunk k spans the points k C .. (k + 1) C
        first = 0 if full else min(self._path_sent, last)
        self._path_sent = last                       # chunks before `last` are complete and sent
        return [line_entity(f'tcp_path/{k}', np.array(self.path[k * PATH_CHUNK:(k + 1) * PATH_CHUNK + 1]),
                            t_ns, _PATH, 3.0) for k in range(first, last + 1)]

    def cylinder_entity(self, t_ns: int) -> SceneEntity | None:
        """The hydraulic cylinders at the last configuration (call after :meth:`set_configuration`)."""
        if self.q is None:
            return None
        cylinders, spheres = [], []
        for p0, p1 in cylinder_pivots(self.kin, self.data):
            c, s = _capsule_primitives(p0, p1, 0.06, _CYLINDER)
            cylinders += c
            spheres += s
        return SceneEntity(timestamp=timestamp(t_ns), frame_id=ROOT_LINK, id='cylinders', cylinders=cylinders,
                           spheres=spheres)

    def update(self, t_ns: int, with_boom: bool = False, full_path: bool = True) -> SceneUpdate:
        """A SceneUpdate of everything known: path (every chunk when ``full_path``, else the growing one),
        band, obstacles, distances, cylinders, and the link capsules when ``with_boom``."""
        entities = self.boom_entities(t_ns) if with_boom else []
        entities += self.path_entities(t_ns, full_path)
        if self.band is not None and len(self.band):
            entities.append(line_entity('band', self.band, t_ns, _BAND, 4.0))
        if self.world is not None:
            entities.append(obstacle_entity(self.world, t_ns))
        if self.distances is not None:
            entities.append(distance_entity(*self.distances, t_ns))
        cyl = self.cylinder_entity(t_ns)
        if cyl is not None:
            entities.append(cyl)
        return SceneUpdate(entities=entities)


def metrics(kin: Kinematics, q: np.ndarray, setpoint: np.ndarray | None, world: ObstacleSet | None) -> dict:
    """``tracking_error_m`` = |p_tcp(q) - p_setpoint| and ``min_clearance_m`` = the smallest signed distance
    between a link capsule and an obstacle (:func:`boom_core.world.distances.capsule_clearance`); None when
    the input is missing. Also the TCP position ``tcp`` [m]."""
    from boom_core.world.distances import capsule_clearance
    kin.update(q)
    tcp = kin.tcp_position()
    out = {'tcp': [float(v) for v in tcp], 'tracking_error_m': None, 'min_clearance_m': None}
    if setpoint is not None:
        out['tracking_error_m'] = float(np.linalg.norm(tcp - setpoint))
    if world is not None and len(world):
        seg, radii = kin.link_capsules()
        out['min_clearance_m'] = float(capsule_clearance(seg, radii, world, CLEARANCE_ITERATIONS).minimum)
    return out
