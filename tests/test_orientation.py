"""Geodesic orientation (eq. 19-27) and SO(3) helpers against scipy's Rotation/Slerp and finite differences."""
import numpy as np
import pytest
from boom_core.geometry.orientation import (
    Geodesic,
    cross3,
    exp_so3,
    log_so3,
    matrix_to_quat,
    quat_to_matrix,
    right_jacobian,
    right_jacobian_dot,
    right_jacobian_inv,
    rotation_tensor,
    skew,
)
from scipy.spatial.transform import Rotation, Slerp

RNG = np.random.default_rng(20240501)
MU = np.linspace(0.0, 1.0, 101)


def _random_rotation(rng):
    return Rotation.random(random_state=rng).as_matrix()


def _rotation_about(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return Rotation.from_rotvec(axis * angle).as_matrix()


@pytest.mark.parametrize('angle', [0.0, 1e-12, 1e-7, 0.3, 2.0, np.pi - 1e-3, np.pi - 1e-9, np.pi - 1e-12])
def test_geodesic_matches_scipy_slerp(angle):
    rng = np.random.default_rng(int(angle * 1e6) % 2**31)
    for _ in range(5):
        r0 = _random_rotation(rng)
        re = r0 @ _rotation_about(rng.normal(size=3), angle)
        geo = Geodesic.between(r0, re)
        ref = Slerp([0.0, 1.0], Rotation.from_matrix([r0, re]))(MU).as_matrix()
        np.testing.assert_allclose(geo.rotation(MU), ref, atol=1e-9)
        np.testing.assert_allclose(geo.angle, angle, atol=1e-9)


def test_geodesic_at_exactly_pi_is_one_of_the_two_geodesics_and_reaches_the_goal():
    rng = np.random.default_rng(7)
    for axis in [np.array([1.0, 0, 0]), np.array([0, 0, -1.0]), np.array([1.0, -2.0, 0.5]), rng.normal(size=3)]:
        u = axis / np.linalg.norm(axis)
        r0 = _random_rotation(rng)
        re = r0 @ (2.0 * np.outer(u, u) - np.eye(3))       # exactly pi about u
        geo = Geodesic.between(r0, re)
        assert geo.angle == pytest.approx(np.pi, abs=1e-12)
        np.testing.assert_allclose(geo.rotation(1.0), re, atol=1e-12)
        np.testing.assert_allclose(abs(geo.axis @ u), 1.0, atol=1e-12)
        sign = np.sign(geo.axis @ u)
        ref = Slerp([0.0, 0.5, 1.0], Rotation.from_matrix(
            [r0, r0 @ _rotation_about(sign * u, np.pi / 2), re]))(MU).as_matrix()
        np.testing.assert_allclose(geo.rotation(MU), ref, atol=1e-9)


def test_zero_angle_geodesic_holds_start_and_has_zero_rates():
    r0 = _random_rotation(RNG)
    geo = Geodesic.between(r0, r0)
    assert geo.angle == 0.0
    np.testing.assert_allclose(geo.rotation(MU), np.broadcast_to(r0, (MU.size, 3, 3)), atol=1e-15)
    assert np.all(geo.angular_velocity(np.ones(4)) == 0.0)


def test_rotation_tensor_eq19_equals_rotvec_rotation():
    for _ in range(20):
        u = RNG.normal(size=3)
        u /= np.linalg.norm(u)
        b = RNG.uniform(-4, 4)
        np.testing.assert_allclose(rotation_tensor(u, b), Rotation.from_rotvec(u * b).as_matrix(), atol=1e-14)


def test_world_angular_velocity_and_acceleration_match_finite_differences():
    r0, re = _random_rotation(RNG), _random_rotation(RNG)
    geo = Geodesic.between(r0, re)

    def mu(t):
        return 0.5 - 0.5 * np.cos(t)           # mu_dot = sin/2, mu_ddot = cos/2

    h = 1e-6
    for t in [0.3, 1.1, 2.5]:
        rp, rm = geo.rotation(mu(t + h)), geo.rotation(mu(t - h))
        r = geo.rotation(mu(t))
        dr = (rp - rm) / (2 * h)
        omega_body_skew = r.T @ dr                       # R^T dR = skew(omega_body)
        np.testing.assert_allclose(omega_body_skew, -omega_body_skew.T, atol=1e-8)
        omega_world = r @ np.array([omega_body_skew[2, 1], omega_body_skew[0, 2], omega_body_skew[1, 0]])
        np.testing.assert_allclose(geo.angular_velocity(0.5 * np.sin(t)), omega_world, atol=1e-8)
        # angular acceleration: derivative of the world angular velocity
        w_fd = (geo.angular_velocity(0.5 * np.sin(t + h)) - geo.angular_velocity(0.5 * np.sin(t - h))) / (2 * h)
        np.testing.assert_allclose(geo.angular_acceleration(0.5 * np.cos(t)), w_fd, atol=1e-8)


def test_exp_of_log_is_identity_for_random_and_near_pi_rotations():
    rots = [_random_rotation(RNG) for _ in range(200)]
    for d in [0.0, 1e-12, 1e-9, 1e-6, 1e-3]:
        rots += [_rotation_about(RNG.normal(size=3), np.pi - d) for _ in range(10)]
        rots += [_rotation_about(RNG.normal(size=3), d) for _ in range(5)]
    rots = np.array(rots)
    np.testing.assert_allclose(exp_so3(log_so3(rots)), rots, atol=1e-12)


def test_log_matches_scipy_rotvec_below_pi():
    rots = Rotation.random(300, random_state=3)
    phi = log_so3(rots.as_matrix())
    ref = rots.as_rotvec()
    ok = np.linalg.norm(ref, axis=1) < np.pi - 1e-6       # away from the +-u ambiguity
    np.testing.assert_allclose(phi[ok], ref[ok], atol=1e-12)
    np.testing.assert_allclose(exp_so3(ref), rots.as_matrix(), atol=1e-13)


def test_quaternion_round_trip_matches_scipy_xyzw():
    rots = Rotation.random(300, random_state=5)
    q = matrix_to_quat(rots.as_matrix())
    ref = rots.as_quat()
    ref = np.where(ref[:, 3:4] < 0, -ref, ref)
    np.testing.assert_allclose(q, ref, atol=1e-14)
    np.testing.assert_allclose(quat_to_matrix(q), rots.as_matrix(), atol=1e-14)
    assert np.all(q[:, 3] >= 0.0)


def test_skew_matches_cross_product():
    a, b = RNG.normal(size=(2, 3))
    np.testing.assert_allclose(skew(a) @ b, np.cross(a, b), atol=1e-15)


def test_the_single_vector_paths_equal_the_stacked_ones_and_scipy_on_both_sides_of_every_series_switch():
    """exp_so3, right_jacobian and right_jacobian_dot take a (3,) vector on Python floats (the 500 Hz
    trajectory sampling) and stacks with numpy: the two implementations agree to rounding, and the
    exponential is scipy's rotation."""
    rng = np.random.default_rng(5)
    angles = [0.0, 1e-9, 9.9e-7, 1.01e-6, 1e-4, 0.05, 0.1999, 0.2001, 0.7, 2.0, 3.1]
    phis = np.array([u / np.linalg.norm(u) * th for u, th in zip(rng.normal(size=(len(angles), 3)), angles)])
    rates = rng.normal(size=phis.shape)
    stacked_exp, stacked_jr = exp_so3(phis), right_jacobian(phis)
    stacked_jd = right_jacobian_dot(phis, rates)
    for i, (phi, rate) in enumerate(zip(phis, rates)):
        np.testing.assert_allclose(exp_so3(phi), stacked_exp[i], rtol=0, atol=1e-15, err_msg=f'angle {angles[i]}')
        np.testing.assert_allclose(exp_so3(phi), Rotation.from_rotvec(phi).as_matrix(), rtol=0, atol=1e-14)
        np.testing.assert_allclose(right_jacobian(phi), stacked_jr[i], rtol=0, atol=1e-15, err_msg=f'angle {angles[i]}')
        np.testing.assert_allclose(right_jacobian_dot(phi, rate), stacked_jd[i], rtol=0, atol=1e-14,
                                   err_msg=f'angle {angles[i]}')
    a, b = rng.normal(size=(2, 3))
    np.testing.assert_allclose(cross3(a, b), np.cross(a, b), rtol=0, atol=1e-15)


@pytest.mark.parametrize('bad', [np.inf, -np.inf, np.nan, 1e200])
def test_a_non_finite_or_huge_single_vector_gives_what_the_stacked_path_gives_and_never_raises(bad):
    """``math.sin(inf)`` and ``float ** 5`` overflow raise where numpy returns NaN / Inf: such a
    vector (a corrupted trajectory) must come out as the stacked path's values, for the callers'
    finiteness checks to refuse, not as an exception in the 500 Hz loop."""
    phi, rate = np.array([bad, 0.1, 0.2]), np.array([0.3, bad, 0.1])
    with np.errstate(all='ignore'):
        for got, want in ((exp_so3(phi), exp_so3(phi[None])[0]), (right_jacobian(phi), right_jacobian(phi[None])[0]),
                          (right_jacobian_dot(phi, rate), right_jacobian_dot(phi[None], rate[None])[0]),
                          (right_jacobian_dot(np.full(3, 0.1), rate), right_jacobian_dot(np.full((1, 3), 0.1), rate[None])[0])):
            np.testing.assert_array_equal(got, want)


def test_invalid_rotation_is_rejected_with_the_field_name():
    with pytest.raises(ValueError, match='rot_goal'):
        Geodesic.between(np.eye(3), 2.0 * np.eye(3))
    with pytest.raises(ValueError, match='quat'):
        quat_to_matrix(np.zeros(4))


def test_right_jacobian_maps_rotation_vector_rates_to_body_angular_velocity():
    rng = np.random.default_rng(21)
    r0 = _random_rotation(rng)
    for scale in [1e-8, 0.05, 0.15, 0.3, 1.2]:                 # both sides of the series switches
        a, b, c = rng.normal(size=(3, 3)) * scale

        def phi(t, a=a, b=b, c=c):
            return a + b * t + c * t * t

        t, h = 0.4, 1e-6
        r = r0 @ exp_so3(phi(t))
        dr = (r0 @ exp_so3(phi(t + h)) - r0 @ exp_so3(phi(t - h))) / (2 * h)
        w_skew = r.T @ dr
        w_body = np.array([w_skew[2, 1], w_skew[0, 2], w_skew[1, 0]])
        pd, pdd = b + 2 * c * t, 2 * c
        np.testing.assert_allclose(right_jacobian(phi(t)) @ pd, w_body, atol=1e-9)
        np.testing.assert_allclose(right_jacobian_inv(phi(t)) @ right_jacobian(phi(t)), np.eye(3), atol=1e-14)
        # body angular acceleration = J_r phi_ddot + (d/dt J_r) phi_dot; compare with d/dt of J_r phi_dot
        wd_fd = (right_jacobian(phi(t + h)) @ (b + 2 * c * (t + h))
                 - right_jacobian(phi(t - h)) @ (b + 2 * c * (t - h))) / (2 * h)
        np.testing.assert_allclose(right_jacobian(phi(t)) @ pdd + right_jacobian_dot(phi(t), pd), wd_fd,
                                   atol=1e-9 * max(1.0, scale ** 2))


def test_at_exactly_pi_the_axis_rule_picks_the_world_direction_with_its_largest_component_positive():
    """u and -u reach the same goal at pi; the rule (Geodesic docstring) must not depend on the rounding
    of the relative rotation: goals built about u and about -u give the same axis."""
    rng = np.random.default_rng(11)
    for _ in range(20):
        r0 = _random_rotation(rng)
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        k = int(np.argmax(np.abs(u)))
        expected = u if u[k] > 0 else -u
        axes = []
        for sign in (1.0, -1.0):
            re = _rotation_about(sign * u, np.pi) @ r0           # pi about the WORLD axis +-u
            geo = Geodesic.between(r0, re)
            assert geo.angle == np.pi
            np.testing.assert_allclose(geo.axis_world, expected, atol=1e-9)
            np.testing.assert_allclose(geo.rotation(1.0), re, atol=1e-12)
            axes.append(geo.axis)
        np.testing.assert_allclose(axes[0], axes[1], atol=1e-12)
    # just short of pi the geodesic is the shorter way, whatever the rule would say
    r0 = np.eye(3)
    geo = Geodesic.between(r0, _rotation_about([0.0, 0.0, -1.0], np.pi - 1e-9))
    np.testing.assert_allclose(geo.axis_world, [0.0, 0.0, -1.0], atol=1e-6)
