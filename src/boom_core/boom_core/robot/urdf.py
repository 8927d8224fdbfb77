"""URDF of the boom generated from its :class:`~boom_core.robot.model.BoomModel` (config/boom.yaml).

The open chain of ``boom.yaml`` becomes a URDF tree rooted at the link
``world``: one joint per chain entry, in chain order, with parent = the
previous link, ``origin xyz`` = the joint's ``origin`` (no rotation: every
link frame is parallel to its parent at zero angle, as in
:func:`boom_core.robot.kinematics.build_pinocchio_model`), ``axis`` = the
joint's axis, and a fixed joint ``tcp_joint`` to the link ``tcp`` at the TCP
offset. The URDF joint coordinates are the chain coordinates
:math:`\\theta = g(q)` (:meth:`~boom_core.robot.kinematics.Kinematics.joint_angles`):

* ``s1..s5`` act through closed triangle linkages, which URDF cannot express;
  their URDF joints are revolute joints ``theta1..theta5`` in the linkage
  angle :math:`\\theta_i = \\gamma_i(s_i) - c_i` with limits
  :math:`[\\theta_i(s_{min}), \\theta_i(s_{max})]` (:math:`\\theta` grows with
  :math:`s`) and velocity limit :math:`\\dot s_{max}\\max_s d\\theta/ds` over the stroke;
* ``s6`` and ``beta1..beta6`` keep their names, limits and velocity limits.

Every link has its capsule (``from`` -> ``to``, ``radius``) as visual and
collision: a cylinder between the two centres plus a sphere at each end
(URDF has no capsule), and an ``inertial`` of the solid cylinder of
:func:`~boom_core.robot.model.capsule_inertia`. Effort limits are not modelled
(``effort="0"``). Angles [rad], lengths [m], masses [kg], inertias [kg m^2].
"""
from __future__ import annotations

import numpy as np

from boom_core.robot.linkage import joint_angle, transmission
from boom_core.robot.model import JOINT_NAMES, LINKAGE_NAMES, BoomModel, ChainJoint, capsule_inertia

#: name of the URDF root link (the inertial frame "world")
ROOT_LINK = 'world'
#: name of the URDF link at the TCP (fixed to the TCP link of boom.yaml)
TCP_LINK = 'tcp'
#: samples of the stroke for the velocity limit of a linkage joint
_STROKE_SAMPLES = 201


def urdf_joint_name(coordinate: str) -> str:
    """URDF joint of a chain coordinate: ``theta<i>`` for the linkage stroke ``s<i>`` (i <= 5), else itself."""
    return f'theta{coordinate[1:]}' if coordinate in LINKAGE_NAMES else coordinate


def urdf_joint_names(model: BoomModel) -> tuple[str, ...]:
    """URDF joint names of the moving joints in chain order (the order of ``Kinematics.joint_angles``)."""
    return tuple(urdf_joint_name(j.coordinate) for j in model.chain)


def urdf_joint_state(model: BoomModel, q: np.ndarray, qd: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """URDF joint positions and velocities (chain order, :func:`urdf_joint_names`) of the state (q, qd).

    .. math:: \\theta = g(q), \\qquad \\dot\\theta = T(q)\\,\\dot q

    with :math:`\\theta_i = \\gamma_i(s_i) - c_i`, :math:`T_{ii} = d\\theta_i/ds_i` for s1..s5 and the
    identity elsewhere; q, qd (12,) in eq. 1 order [m | rad, m/s | rad/s]; qd None = zero.
    """
    q = np.asarray(q, dtype=float)
    qd = np.zeros_like(q) if qd is None else np.asarray(qd, dtype=float)
    theta, d1, _ = transmission(model.linkages, q[:5])
    pos, vel = q.copy(), qd.copy()
    pos[:5], vel[:5] = theta, d1 * qd[:5]
    order = [JOINT_NAMES.index(j.coordinate) for j in model.chain]
    return pos[order], vel[order]


def joint_limits(model: BoomModel, joint: ChainJoint) -> tuple[float, float, float]:
    """(lower, upper, velocity) of the URDF joint of ``joint`` [rad or m, rad/s or m/s].

    For a linkage stroke s_i: :math:`\\theta_i(s_{min})`, :math:`\\theta_i(s_{max})` and
    :math:`\\dot s_{max} \\max_{s} d\\theta_i/ds` (sampled on the stroke, endpoints included).
    """
    i = JOINT_NAMES.index(joint.coordinate)
    lo, hi, vel = float(model.q_min[i]), float(model.q_max[i]), float(model.qd_max[i])
    if joint.coordinate not in LINKAGE_NAMES:
        return lo, hi, vel
    k = LINKAGE_NAMES.index(joint.coordinate)

    def strokes(s: float) -> np.ndarray:     # the 5 linkage strokes, home except s_k = s
        v = np.array(model.q_home[:5])
        v[k] = s
        return v
    gain = max(float(transmission(model.linkages, strokes(s))[1][k])
               for s in np.linspace(lo, hi, _STROKE_SAMPLES))
    return (float(joint_angle(model.linkages, strokes(lo))[k]),
            float(joint_angle(model.linkages, strokes(hi))[k]), vel * gain)


def _fmt(values) -> str:
    return ' '.join(f'{float(v) + 0.0:.12g}' for v in np.ravel(values))   # + 0.0: no '-0'


def cylinder_rpy(direction: np.ndarray) -> np.ndarray:
    """URDF ``rpy`` (roll, pitch, yaw) [rad] turning a cylinder's z axis onto the unit ``direction`` d.

    URDF: :math:`R = R_z(\\psi) R_y(\\vartheta) R_x(\\phi)`; with :math:`\\phi = 0`,
    :math:`R e_z = (\\cos\\psi \\sin\\vartheta, \\sin\\psi \\sin\\vartheta, \\cos\\vartheta)`, so
    :math:`\\vartheta = \\arccos d_z`, :math:`\\psi = \\mathrm{atan2}(d_y, d_x)`.
    """
    d = np.asarray(direction, dtype=float)
    return np.array([0.0, float(np.arccos(np.clip(d[2], -1.0, 1.0))), float(np.arctan2(d[1], d[0]))])


def _capsule_geometry(tag: str, joint: ChainJoint) -> list[str]:
    """``<visual>`` or ``<collision>`` elements of a capsule: cylinder between the centres, sphere at each end."""
    p0, p1, r = np.asarray(joint.capsule_from), np.asarray(joint.capsule_to), joint.radius
    axis = p1 - p0
    length = float(np.linalg.norm(axis))
    out = []
    if length > 1e-9:
        rpy = cylinder_rpy(axis / length)
        out.append(f'    <{tag}><origin xyz="{_fmt(0.5 * (p0 + p1))}" rpy="{_fmt(rpy)}"/>'
                   f'<geometry><cylinder radius="{r:.12g}" length="{length:.12g}"/></geometry></{tag}>')
    for p in (p0, p1) if length > 1e-9 else (p0,):
        out.append(f'    <{tag}><origin xyz="{_fmt(p)}" rpy="0 0 0"/>'
                   f'<geometry><sphere radius="{r:.12g}"/></geometry></{tag}>')
    return out


def _link(joint: ChainJoint) -> list[str]:
    com, inertia = capsule_inertia(joint.mass, joint.capsule_from, joint.capsule_to, joint.radius)
    i = inertia
    lines = [f'  <link name="{joint.link}">',
             f'    <inertial><origin xyz="{_fmt(com)}" rpy="0 0 0"/><mass value="{joint.mass:.12g}"/>'
             f'<inertia ixx="{i[0, 0]:.12g}" ixy="{i[0, 1]:.12g}" ixz="{i[0, 2]:.12g}" iyy="{i[1, 1]:.12g}" '
             f'iyz="{i[1, 2]:.12g}" izz="{i[2, 2]:.12g}"/></inertial>']
    lines += _capsule_geometry('visual', joint) + _capsule_geometry('collision', joint)
    return lines + ['  </link>']


def urdf_from_model(model: BoomModel) -> str:
    """The URDF text (XML) of ``model``; see the module docstring for the mapping."""
    lines = ['<?xml version="1.0"?>',
             f'<!-- generated by boom_core.robot.urdf from {model.source or "a BoomModel"}; do not edit -->',
             f'<robot name="{model.name}">', f'  <link name="{ROOT_LINK}"/>']
    parent = ROOT_LINK
    for joint in model.chain:
        lower, upper, vel = joint_limits(model, joint)
        lines += _link(joint)
        lines += [f'  <joint name="{urdf_joint_name(joint.coordinate)}" type="{joint.kind}">',
                  f'    <parent link="{parent}"/><child link="{joint.link}"/>',
                  f'    <origin xyz="{_fmt(joint.origin)}" rpy="0 0 0"/><axis xyz="{_fmt(joint.axis)}"/>',
                  f'    <limit lower="{lower:.12g}" upper="{upper:.12g}" velocity="{vel:.12g}" effort="0"/>',
                  '  </joint>']
        parent = joint.link
    lines += [f'  <link name="{TCP_LINK}"/>',
              f'  <joint name="{TCP_LINK}_joint" type="fixed">',
              f'    <parent link="{model.tcp_link}"/><child link="{TCP_LINK}"/>',
              f'    <origin xyz="{_fmt(model.tcp_offset)}" rpy="0 0 0"/>',
              '  </joint>', '</robot>', '']
    return '\n'.join(lines)
