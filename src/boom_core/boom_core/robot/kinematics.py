"""Forward kinematics and Jacobians in actuator coordinates (pinocchio).

The open chain is a pinocchio model whose joint coordinates
:math:`\\theta` (chain order, base to tool) relate to the actuator
coordinates :math:`q` (paper eq. 1 order) through the linkage transmissions:

.. math::

    \\theta = g(q), \\quad \\dot\\theta = T(q)\\,\\dot q, \\quad
    \\ddot\\theta = T(q)\\,\\ddot q + c(q, \\dot q),

with :math:`T = \\mathrm{diag}(d\\theta/ds)` for the linkage-driven joints
(1 elsewhere, columns permuted to eq. 1 order) and
:math:`c_i = (d^2\\theta_i/ds_i^2)\\,\\dot s_i^2`. For any point :math:`x`
with pinocchio Jacobian :math:`J_\\theta` the actuator Jacobian and the bias
term of eq. 3 are

.. math::

    J = J_\\theta T, \\qquad \\dot J \\dot q = J_\\theta c + \\dot J_\\theta \\dot\\theta,

where :math:`\\dot J_\\theta\\dot\\theta` is the classical acceleration of the
point at :math:`\\ddot\\theta = 0`. Everything is expressed in "world".
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from boom_core.geometry.orientation import cross3
from boom_core.robot.linkage import transmission, transmission_lists
from boom_core.robot.model import JOINT_NAMES, LINKAGE_NAMES, BoomModel, capsule_inertia

_WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: name of the TCP operational frame in the pinocchio model
TCP_FRAME = 'tcp'


def _joint_model(kind: str, axis: np.ndarray):
    if kind == 'revolute':
        return pin.JointModelRevoluteUnaligned(float(axis[0]), float(axis[1]), float(axis[2]))
    return pin.JointModelPrismaticUnaligned(float(axis[0]), float(axis[1]), float(axis[2]))


def _capsule_inertia(mass: float, p0: np.ndarray, p1: np.ndarray, radius: float) -> pin.Inertia:
    """Solid cylinder of ``mass`` [kg] along the segment p0-p1 with ``radius`` [m] (:func:`capsule_inertia`)."""
    com, inertia = capsule_inertia(mass, p0, p1, radius)
    return pin.Inertia(mass, com, inertia)


def build_pinocchio_model(model: BoomModel) -> pin.Model:
    """The chain as a pinocchio model: one joint per chain entry, one body each."""
    pm = pin.Model()
    pm.name = model.name
    parent = 0
    for joint in model.chain:
        placement = pin.SE3(np.eye(3), np.asarray(joint.origin, dtype=float))
        parent = pm.addJoint(parent, _joint_model(joint.kind, joint.axis), placement, joint.coordinate)
        pm.appendBodyToJoint(parent, _capsule_inertia(joint.mass, joint.capsule_from, joint.capsule_to,
                                                      joint.radius), pin.SE3.Identity())
        if joint.link == model.tcp_link:
            tcp_parent = parent
    pm.addFrame(pin.Frame(TCP_FRAME, tcp_parent, pin.SE3(np.eye(3), np.asarray(model.tcp_offset, dtype=float)),
                          pin.FrameType.OP_FRAME))
    return pm


def _levi_civita() -> np.ndarray:
    eps = np.zeros((3, 3, 3))
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        eps[i, j, k], eps[i, k, j] = 1.0, -1.0
    return eps


#: (p x w)_i = sum_jl eps_ijl p_j w_l, arranged so that  P @ (EPS_J @ W) gives all cross products
_EPS_J = _levi_civita().transpose(1, 0, 2).reshape(9, 3)   # row (j, i), column l


def _cross_columns(points: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """:math:`p_s \\times w_k` for every point (ns, 3) and column (3, n) -> (ns, 3, n).

    Two matrix products: :math:`(p \\times w)_i = \\sum_j p_j \\sum_l \\epsilon_{ijl} w_l`
    (``np.cross`` costs ~15 us per call here).
    """
    n = cols.shape[1]
    w = (_EPS_J @ cols).reshape(3, 3 * n)          # row j, columns (i, k)
    return (points @ w).reshape(-1, 3, n)


def sensor_frame_name(index: int) -> str:
    """Name of the pinocchio operational frame of proximity sensor ``index``."""
    return f'sensor_{index}'


class Kinematics:
    """Cached kinematics of one configuration: call :meth:`update`, then query.

    Shapes: q, qd (12,) in eq. 1 order; Jacobians have 12 columns in eq. 1 order.
    ``update`` runs pinocchio once (placements, joint Jacobians, bias
    accelerations) and extracts the TCP Jacobian and bias; every other query
    reads pinocchio's data on demand (one C++ call per frame: each sensor is an
    operational frame of the model, so its position and Jacobian come without
    Python-side products), so a caller pays only for what it asks.
    """

    def __init__(self, model: BoomModel):
        self.model = model
        self.pin_model = build_pinocchio_model(model)
        n = len(model.chain)
        chain_coords = [j.coordinate for j in model.chain]
        #: for chain joint k, the index of its actuator coordinate in q
        self.actuator_of_chain = np.array([JOINT_NAMES.index(c) for c in chain_coords])
        #: for actuator coordinate i, its chain joint index
        self.chain_of_actuator = np.argsort(self.actuator_of_chain)
        self._link_joint = {j.link: k + 1 for k, j in enumerate(model.chain)}  # pinocchio joint ids
        # support[jid, i]: actuator coordinate i moves the body of pinocchio joint jid
        support = np.zeros((n + 1, 12))
        for jid in range(1, n + 1):
            for sup in self.pin_model.supports[jid]:
                if sup > 0:
                    support[jid, self.actuator_of_chain[sup - 1]] = 1.0
        self._support = support
        self._tcp_frame = self.pin_model.getFrameId(TCP_FRAME)
        #: pinocchio frame id of every proximity sensor (a point fixed on its link)
        self._sensor_frames = [
            self.pin_model.addFrame(pin.Frame(sensor_frame_name(i), self._link_joint[s.link],
                                              pin.SE3(np.eye(3), np.asarray(s.offset, dtype=float)),
                                              pin.FrameType.OP_FRAME))
            for i, s in enumerate(model.sensors)]
        self.data = self.pin_model.createData()
        sensor_joints = [self._link_joint[s.link] for s in model.sensors]
        self._sensor_mask = support[sensor_joints][:, None, :] if sensor_joints else np.zeros((0, 1, 12))
        self._caps_from = np.array([j.capsule_from for j in model.chain])
        self._caps_to = np.array([j.capsule_to for j in model.chain])
        self._zeros = np.zeros(n)
        self._zero_tail = [0.0] * (n - 5)
        self._scale = np.ones(n)                 # T diagonal (actuator order), s1..s5 set by update
        if n != 12 or [j.coordinate for j in model.chain if j.coordinate in LINKAGE_NAMES] != list(LINKAGE_NAMES):
            raise ValueError('the chain must have 12 joints and visit s1..s5 in order')
        self.update(model.q_home)

    # ------------------------------------------------------------------ update
    def joint_angles(self, q: np.ndarray) -> np.ndarray:
        """Chain joint coordinates :math:`\\theta = g(q)` (chain order) [rad or m]."""
        qa = np.array(q, dtype=float)
        qa[:5] = transmission(self.model.linkages, qa[:5])[0]
        return qa[self.actuator_of_chain]

    def update(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Compute placements, joint Jacobians and bias accelerations for (q, qd).

        s1..s5 are ``q[:5]`` (eq. 1 order); their transmission (on floats) gives the joint angles,
        :math:`T` (``scale``, the diagonal) and :math:`c`; pinocchio then runs once on the
        chain-ordered :math:`(\\theta, \\dot\\theta, \\ddot\\theta) = (g(q), T\\dot q, c)`: with
        :math:`\\ddot\\theta = c` (the joint acceleration at :math:`\\ddot q = 0`) every classical
        acceleration pinocchio returns is already :math:`\\dot J\\dot q = J_\\theta c + \\dot J_\\theta\\dot\\theta`.
        """
        ql = q.tolist() if isinstance(q, np.ndarray) else np.asarray(q, dtype=float).tolist()
        th, d1, d2 = transmission_lists(self.model.linkages, ql[:5])
        self._scale[:5] = d1                                    # T diagonal, ones beyond s5
        act = [th + ql[5:]]
        if qd is not None:
            qdl = qd.tolist() if isinstance(qd, np.ndarray) else np.asarray(qd, dtype=float).tolist()
            act.append([a * b for a, b in zip(d1, qdl)] + qdl[5:])                  # T qd
            act.append([a * b * b for a, b in zip(d2, qdl)] + self._zero_tail)       # c
        chain = np.array(act).take(self.actuator_of_chain, axis=1)                  # (1 or 3, 12)
        pm, data = self.pin_model, self.data
        if qd is None:
            pin.forwardKinematics(pm, data, chain[0], self._zeros, self._zeros)
        else:
            pin.forwardKinematics(pm, data, chain[0], chain[1], chain[2])
        pin.computeJointJacobians(pm, data)
        self._jac_world = None                         # extracted on demand
        self._tcp_pose = None
        self._segs = None
        # TCP: frame Jacobian (world-aligned axes) and classical acceleration at qdd = 0
        self._j_tcp = self._frame_jacobian(self._tcp_frame)
        self._b_tcp = pin.getFrameClassicalAcceleration(pm, data, self._tcp_frame, _WORLD_ALIGNED).vector

    # ------------------------------------------------------------- primitives
    def _frame_jacobian(self, frame: int) -> np.ndarray:
        """(6, 12) world-aligned Jacobian of a frame origin in actuator coordinates, :math:`J_\\theta T`."""
        jac = pin.getFrameJacobian(self.pin_model, self.data, frame, _WORLD_ALIGNED)
        return jac.take(self.chain_of_actuator, axis=1) * self._scale

    def _world_jacobian(self) -> tuple[np.ndarray, np.ndarray]:
        """(J_v, J_w) (3, 12) each: the world joint Jacobian columns in actuator order, times T."""
        if self._jac_world is None:
            jac = self.data.J.take(self.chain_of_actuator, axis=1) * self._scale
            self._jac_world = (jac[:3], jac[3:])
        return self._jac_world

    def _tcp(self) -> np.ndarray:
        """TCP placement (4, 4) world <- tcp of the current configuration."""
        if self._tcp_pose is None:
            self._tcp_pose = pin.updateFramePlacement(self.pin_model, self.data, self._tcp_frame).homogeneous
        return self._tcp_pose

    def _point_jacobian(self, support: np.ndarray, point: np.ndarray) -> np.ndarray:
        """Linear Jacobian (3, 12) of a world point on a body: :math:`v = v_O + \\omega \\times p`."""
        jv, jw = self._world_jacobian()
        x, y, z = point.tolist()
        skew = np.array(((0.0, -z, y), (z, 0.0, -x), (-y, x, 0.0)))      # [p]x: [p]x w = p x w
        return (jv - skew @ jw) * support

    def _point_bias(self, jid: int, rot: np.ndarray, offset: np.ndarray) -> np.ndarray:
        """Acceleration of a body point at :math:`\\ddot q = 0` (its classical acceleration: the joint
        accelerations of :meth:`update` are :math:`c`, which includes :math:`J_\\theta c`).

        With body twist (v, w) and spatial acceleration (a, alpha) at the joint
        origin (local frame) and r the offset: :math:`\\ddot p = R(a + \\alpha\\times r +
        w \\times (v + w \\times r))`.
        """
        v, a = self.data.v[jid], self.data.a[jid]
        w = v.angular
        vp = v.linear + cross3(w, offset)
        ap = a.linear + cross3(a.angular, offset) + cross3(w, vp)
        return rot @ ap

    def _sensor_frame_ids(self, index) -> list[int]:
        return self._sensor_frames if index is None else [self._sensor_frames[i] for i in index]

    # ----------------------------------------------------------------- queries
    def tcp_position(self) -> np.ndarray:
        """TCP position in world [m], shape (3,)."""
        return self._tcp()[:3, 3].copy()

    def tcp_rotation(self) -> np.ndarray:
        """TCP rotation matrix world <- tcp, shape (3, 3)."""
        return self._tcp()[:3, :3].copy()

    def tcp_jacobian_and_bias(self) -> tuple[np.ndarray, np.ndarray]:
        """(:math:`J_{tcp}` (6, 12), :math:`\\dot J_{tcp}\\dot q` (6,)) without copies: the arrays of this
        update, valid until the next one; read-only use (the 500 Hz loop; :meth:`jacobian_tcp` and
        :meth:`bias_tcp` return copies)."""
        return self._j_tcp, self._b_tcp

    def jacobian_tcp(self) -> np.ndarray:
        """:math:`J_{tcp}` (6, 12): rows [linear velocity; angular velocity] in world."""
        return self._j_tcp.copy()

    def bias_tcp(self) -> np.ndarray:
        """:math:`\\dot J_{tcp}\\dot q` (6,): TCP acceleration at :math:`\\ddot q = 0`."""
        return self._b_tcp.copy()

    def point_position(self, link: str, offset: np.ndarray) -> np.ndarray:
        """World position of a point ``offset`` [m] in the frame of ``link``."""
        m = self.data.oMi[self._link_joint[link]]
        return m.rotation @ np.asarray(offset, dtype=float) + m.translation

    def point_jacobian(self, link: str, offset: np.ndarray) -> np.ndarray:
        """Linear-velocity Jacobian (3, 12) of a point on ``link``, world frame."""
        jid = self._link_joint[link]
        return self._point_jacobian(self._support[jid], self.point_position(link, offset))

    def point_bias(self, link: str, offset: np.ndarray) -> np.ndarray:
        """:math:`\\dot J_i\\dot q` (3,) of a point on ``link``: its acceleration at qdd = 0."""
        jid = self._link_joint[link]
        offset = np.asarray(offset, dtype=float)
        rot = self.data.oMi[jid].rotation
        return self._point_bias(jid, rot, offset)

    def sensor_points(self, index=None) -> np.ndarray:
        """World positions [m] of the proximity sensors ``index`` (sequence of sensor indices;
        None: all), shape (len(index), 3)."""
        pm, data = self.pin_model, self.data
        pts = [pin.updateFramePlacement(pm, data, f).translation for f in self._sensor_frame_ids(index)]
        return np.array(pts).reshape(-1, 3)

    def sensor_jacobians(self, index=None, points: np.ndarray | None = None) -> np.ndarray:
        """Linear Jacobians :math:`J_i = (J_v - [p_i]_\\times J_\\omega)\\,M_i` (len(index), 3, 12) of the
        sensors ``index`` (None: all), with :math:`M_i` the support mask of the sensor's link;
        ``points``: their :meth:`sensor_points` if already known. Eq. 4 uses :math:`J_i^T`."""
        pts = self.sensor_points(index) if points is None else points
        mask = self._sensor_mask if index is None else self._sensor_mask[index]
        jv, jw = self._world_jacobian()
        return (jv[None] - _cross_columns(pts, jw)) * mask

    def sensor_normal_rows(self, index, normals: np.ndarray) -> np.ndarray:
        """Directional Jacobians :math:`n_i^T J_i` (len(index), 12) of the sensors ``index`` along the
        unit vectors ``normals`` (len(index), 3): row i times :math:`\\dot q` is the rate of the
        distance along :math:`n_i`. One pinocchio frame Jacobian per sensor (the columns of joints
        not supporting the sensor's link are zero there), then the actuator columns :math:`J_\\theta T`."""
        pm, data = self.pin_model, self.data
        jac = np.array([pin.getFrameJacobian(pm, data, self._sensor_frames[i], _WORLD_ALIGNED)[:3]
                        for i in index]).reshape(-1, 3, 12)
        rows = np.matmul(np.asarray(normals, dtype=float)[:, None, :], jac)[:, 0]    # (k, 12) chain order
        return rows.take(self.chain_of_actuator, axis=1) * self._scale

    def link_point_rows(self, links, points, normals) -> np.ndarray:
        """Directional Jacobians :math:`n_i^T J_i` (len(links), 12) of points on the capsule axes of the
        chain links ``links`` (indices into ``model.link_names``): each of ``points`` (world, e.g. the
        closest point of a proximity reading taken at a slightly older configuration) is projected on
        its link's capsule axis at this configuration, :math:`J_i = (J_v - [p_i]_\\times J_\\omega) M_i`
        with the link's support mask :math:`M_i`, along the unit vectors ``normals`` (len(links), 3)."""
        idx = np.asarray(links)
        seg = self._segments()[idx]
        a, ab = seg[:, 0], seg[:, 1] - seg[:, 0]
        den = np.einsum('ki,ki->k', ab, ab)
        t = np.einsum('ki,ki->k', np.asarray(points, dtype=float) - a, ab) / np.where(den > 0.0, den, 1.0)
        pts = a + np.minimum(np.maximum(t, 0.0), 1.0)[:, None] * ab
        jv, jw = self._world_jacobian()
        jac = (jv[None] - _cross_columns(pts, jw)) * self._support[idx + 1][:, None, :]
        return np.matmul(np.asarray(normals, dtype=float)[:, None, :], jac)[:, 0]

    def _segments(self) -> np.ndarray:
        """The capsule segments (n_links, 2, 3) of this update (computed once, read-only use)."""
        if self._segs is None:
            self._segs = self.link_capsules()[0]
        return self._segs

    def link_capsules(self) -> tuple[np.ndarray, np.ndarray]:
        """Collision capsules in world: (segments (n_links, 2, 3) [m], radii (n_links,) [m])."""
        h = np.array([m.homogeneous for m in self.data.oMi[1:]])
        rot, trans = h[:, :3, :3], h[:, None, :3, 3]
        ends = np.stack((self._caps_from, self._caps_to), axis=1)      # (n, 2, 3)
        return np.einsum('nij,nkj->nki', rot, ends) + trans, self.model.link_radii


def forward_tcp(model: BoomModel, q: np.ndarray, kin: Kinematics | None = None) -> tuple[np.ndarray, np.ndarray]:
    """TCP (position (3,), rotation (3, 3)) at configuration ``q``."""
    kin = kin or Kinematics(model)
    kin.update(q)
    return kin.tcp_position(), kin.tcp_rotation()
