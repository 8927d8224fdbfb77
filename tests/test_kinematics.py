"""Kinematics checked against finite differences and hand-computed poses."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from boom_core.robot.kinematics import forward_tcp
from boom_core.robot.linkage import displacement, joint_angle, transmission

N_CONFIGS = 100
H = 1e-6


def random_states(model, n, seed):
    rng = np.random.default_rng(seed)
    margin = 1e-3 * (model.q_max - model.q_min)
    q = rng.uniform(model.q_min + margin, model.q_max - margin, size=(n, 12))
    qd = rng.uniform(-model.qd_max, model.qd_max, size=(n, 12))
    return q, qd


def test_linkage_derivatives_match_finite_differences(model):
    lk = model.linkages
    rng = np.random.default_rng(1)
    for _ in range(N_CONFIGS):
        s = rng.uniform(model.q_min[:5] + 1e-3, model.q_max[:5] - 1e-3)
        _, d1, d2 = transmission(lk, s)
        fd1 = (joint_angle(lk, s + H) - joint_angle(lk, s - H)) / (2 * H)
        fd2 = (transmission(lk, s + H)[1] - transmission(lk, s - H)[1]) / (2 * H)
        np.testing.assert_allclose(d1, fd1, rtol=1e-7, atol=1e-8)
        np.testing.assert_allclose(d2, fd2, rtol=1e-6, atol=1e-7)


def test_linkage_inverse_returns_the_stroke(model):
    s = np.linspace(model.q_min[:5], model.q_max[:5], 7)
    for row in s:
        np.testing.assert_allclose(displacement(model.linkages, joint_angle(model.linkages, row)), row, atol=1e-12)


def test_linkage_right_angle_closed_form(model):
    lk = model.linkages
    # gamma = pi/2 -> L^2 = a^2 + b^2 (Pythagoras), theta = pi/2 - offset
    s = np.sqrt(lk.pivot_a ** 2 + lk.pivot_b ** 2) - lk.retracted_length
    np.testing.assert_allclose(joint_angle(lk, s), np.pi / 2 - lk.offset, atol=1e-12)
    _, d1, _ = transmission(lk, s)
    np.testing.assert_allclose(d1, np.sqrt(lk.pivot_a ** 2 + lk.pivot_b ** 2) / (lk.pivot_a * lk.pivot_b))


def _rotvec_rate(r_plus, r_minus):
    """World angular velocity from central differences of rotation matrices."""
    return Rotation.from_matrix(r_plus @ r_minus.T).as_rotvec() / (2 * H)


def test_tcp_jacobian_matches_finite_differences(model, kin):
    q_all, _ = random_states(model, N_CONFIGS, seed=2)
    for q in q_all:
        kin.update(q)
        jac = kin.jacobian_tcp()
        for i in range(12):
            dq = np.zeros(12)
            dq[i] = H
            p1, r1 = forward_tcp(model, q + dq, kin)
            p0, r0 = forward_tcp(model, q - dq, kin)
            np.testing.assert_allclose(jac[:3, i], (p1 - p0) / (2 * H), atol=2e-6)
            np.testing.assert_allclose(jac[3:, i], _rotvec_rate(r1, r0), atol=2e-6)


def test_point_and_sensor_jacobians_match_finite_differences(model, kin):
    q_all, _ = random_states(model, N_CONFIGS, seed=3)
    rng = np.random.default_rng(4)
    for q in q_all:
        kin.update(q)
        sens = kin.sensor_jacobians()
        link = model.chain[rng.integers(len(model.chain))].link
        offset = rng.normal(size=3)
        jac = kin.point_jacobian(link, offset)
        fd = np.empty((3, 12))
        fds = np.empty((len(model.sensors), 3, 12))
        for i in range(12):
            dq = np.zeros(12)
            dq[i] = H
            kin.update(q + dq)
            p1, s1 = kin.point_position(link, offset), kin.sensor_points()
            kin.update(q - dq)
            p0, s0 = kin.point_position(link, offset), kin.sensor_points()
            fd[:, i] = (p1 - p0) / (2 * H)
            fds[:, :, i] = (s1 - s0) / (2 * H)
        np.testing.assert_allclose(jac, fd, atol=2e-6)
        np.testing.assert_allclose(sens, fds, atol=2e-6)


def test_bias_terms_match_finite_differences_of_jacobian_times_qd(model, kin):
    """Jdot qd = d/dt [J(q + t qd) qd] at t = 0 (the acceleration at qdd = 0)."""
    q_all, qd_all = random_states(model, N_CONFIGS, seed=5)
    for q, qd in zip(q_all, qd_all):
        kin.update(q, qd)
        b_tcp = kin.bias_tcp()
        b_pt = kin.point_bias('arm3', np.array([2.0, 0.1, -0.2]))
        kin.update(q + H * qd)
        j1, jp1 = kin.jacobian_tcp(), kin.point_jacobian('arm3', np.array([2.0, 0.1, -0.2]))
        kin.update(q - H * qd)
        j0, jp0 = kin.jacobian_tcp(), kin.point_jacobian('arm3', np.array([2.0, 0.1, -0.2]))
        np.testing.assert_allclose(b_tcp, (j1 - j0) @ qd / (2 * H), atol=1e-7)
        np.testing.assert_allclose(b_pt, (jp1 - jp0) @ qd / (2 * H), atol=1e-7)


def _q_for_angles(model, theta_macro, **others):
    q = model.q_home.copy()
    q[:5] = displacement(model.linkages, np.asarray(theta_macro, dtype=float))
    names = ('s1', 's2', 's3', 's4', 's5', 's6', 'beta1', 'beta2', 'beta3', 'beta4', 'beta5', 'beta6')
    for key, value in others.items():
        q[names.index(key)] = value
    return q


def test_stretched_boom_pose_by_hand(model):
    """All joint angles zero: the boom lies along x at the shoulder height."""
    q = _q_for_angles(model, [0, 0, 0, 0, 0], s6=0.2, beta1=0.0, beta2=0, beta3=0, beta4=0, beta5=0, beta6=0)
    p, r = forward_tcp(model, q)
    reach = 0.4 + 6.0 + 5.5 + 5.0 + 4.0 + 3.0 + 0.25 + 0.25 + 0.30 + 0.2 + 0.10 + 0.25 + 0.35
    np.testing.assert_allclose(p, [reach, 0.0, 2.0], atol=1e-12)
    np.testing.assert_allclose(r, np.eye(3), atol=1e-12)


def test_slewed_and_lifted_pose_by_hand(model):
    """beta1 = 90 deg turns the boom onto +y; theta1 lifts the straight boom (sin, cos)."""
    th = 0.6
    q = _q_for_angles(model, [th, 0, 0, 0, 0], s6=0.0, beta1=np.pi / 2, beta2=0, beta3=0, beta4=0,
                      beta5=0, beta6=0.7)
    p, r = forward_tcp(model, q)
    along = 6.0 + 5.5 + 5.0 + 4.0 + 3.0 + 0.25 + 0.25 + 0.30 + 0.10 + 0.25 + 0.35
    np.testing.assert_allclose(p, [0.0, 0.4 + along * np.cos(th), 2.0 + along * np.sin(th)], atol=1e-12)
    expected = Rotation.from_euler('ZYX', [np.pi / 2, -th, 0.7]).as_matrix()
    np.testing.assert_allclose(r, expected, atol=1e-12)


def test_capsules_follow_the_links(model, kin):
    kin.update(model.q_home)
    seg, radii = kin.link_capsules()
    assert seg.shape == (len(model.chain), 2, 3) and radii.shape == (len(model.chain),)
    # arm2 capsule starts where arm1 ends (joint 2) and is 5.5 m long
    i1, i2 = model.link_names.index('arm1'), model.link_names.index('arm2')
    np.testing.assert_allclose(seg[i1, 1], seg[i2, 0], atol=1e-12)
    assert np.linalg.norm(seg[i2, 1] - seg[i2, 0]) == pytest.approx(5.5)
