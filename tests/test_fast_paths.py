"""The 500 Hz shortcuts equal the general computations they replace.

Oracles: the all-sensor queries indexed afterwards, the finite-difference-tested point Jacobian,
solve_kkt's own factorisation, and the SNS iteration forced past its first solve.
"""
import numpy as np
import pytest
from boom_core.control.limits import AccelerationBox, LimitBox, acceleration_bounds
from boom_core.control.redundancy import (
    kkt_factor,
    solve_kkt,
    solve_saturated,
    weighted_sigma_min,
    weighting_diagonal,
)
from boom_core.control.terms.joint_limits import limit_acceleration, limit_gradient


def test_sensor_queries_for_a_subset_equal_the_full_queries_indexed(model, kin):
    rng = np.random.default_rng(11)
    for _ in range(30):
        kin.update(rng.uniform(model.q_min, model.q_max), rng.uniform(-model.qd_max, model.qd_max))
        idx = np.sort(rng.choice(len(model.sensors), rng.integers(1, len(model.sensors)), replace=False))
        np.testing.assert_allclose(kin.sensor_points(idx), kin.sensor_points()[idx], atol=1e-12)
        np.testing.assert_allclose(kin.sensor_jacobians(idx), kin.sensor_jacobians()[idx], atol=1e-12)


def test_sensor_jacobians_equal_the_point_jacobians_of_the_sensor_offsets(model, kin):
    rng = np.random.default_rng(12)
    kin.update(rng.uniform(model.q_min, model.q_max))
    jacs = kin.sensor_jacobians()
    for i, s in enumerate(model.sensors):
        np.testing.assert_allclose(jacs[i], kin.point_jacobian(s.link, s.offset), atol=1e-12)


def test_a_given_factorisation_gives_the_same_kkt_solution_and_sigma(model, kin):
    rng = np.random.default_rng(13)
    pd = weighting_diagonal(model.qdd_max, rng.uniform(0.5, 2.0, 12))
    for _ in range(20):
        kin.update(rng.uniform(model.q_min + 0.05, model.q_max - 0.05))
        jac = kin.jacobian_tcp()
        p, b = rng.normal(size=12), rng.normal(size=(6, 2))
        fac = kkt_factor(pd, jac, 0.2, 0.1)
        assert fac.sigma_min == pytest.approx(weighted_sigma_min(pd, jac), rel=1e-12)
        ref = solve_kkt(pd, jac, p, b, 0.2, 0.1)
        np.testing.assert_allclose(fac.solve(p, b)[0], ref.qdd, rtol=1e-12, atol=1e-12)


def test_unsaturated_result_is_the_plain_kkt_solution_and_a_given_factorisation_changes_nothing(model, kin):
    """Covers both the first-solve return and the SNS loop (tight boxes force saturation)."""
    rng = np.random.default_rng(14)
    pd = weighting_diagonal(model.qdd_max)
    loops = 0
    for _ in range(40):
        q = rng.uniform(model.q_min + 0.05, model.q_max - 0.05)
        qd = rng.uniform(-0.5, 0.5, 12) * model.qd_max
        kin.update(q, qd)
        jac, bias = kin.jacobian_tcp(), kin.bias_tcp()
        lo, hi = acceleration_bounds(q, qd, model.q_min, model.q_max, model.qd_max,
                                     model.qdd_max * rng.uniform(0.05, 1.0), 0.002, 0.9)
        task, p = rng.normal(size=6) * 0.3, rng.normal(size=12) * 0.1
        a = solve_saturated(pd, jac, p, task, bias, lo, hi, 0.2, 0.1)
        b = solve_saturated(pd, jac, p, task, bias, lo, hi, 0.2, 0.1, factor=kkt_factor(pd, jac, 0.2, 0.1))
        np.testing.assert_allclose(a.qdd, b.qdd, atol=1e-12)
        assert (a.scale, a.iterations, a.clamped) == (b.scale, b.iterations, b.clamped)
        assert np.all(a.qdd >= lo - 1e-9) and np.all(a.qdd <= hi + 1e-9)
        if a.iterations == 1:
            assert a.scale == 1.0 and not a.saturated.any()
            np.testing.assert_allclose(a.qdd, solve_kkt(pd, jac, p, task - bias, 0.2, 0.1).qdd, atol=1e-10)
        loops += a.iterations > 1
    assert 0 < loops < 40


def test_sensor_normal_rows_equal_the_normals_times_the_sensor_jacobians(model, kin):
    rng = np.random.default_rng(15)
    for _ in range(10):
        kin.update(rng.uniform(model.q_min, model.q_max), rng.uniform(-model.qd_max, model.qd_max))
        idx = np.sort(rng.choice(len(model.sensors), rng.integers(1, len(model.sensors)), replace=False))
        normals = rng.normal(size=(len(idx), 3))
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        ref = np.einsum('si,sij->sj', normals, kin.sensor_jacobians()[idx])
        np.testing.assert_allclose(kin.sensor_normal_rows(idx.tolist(), normals), ref, atol=1e-12)


def test_dead_zone_limit_acceleration_is_the_scaled_negative_potential_gradient(model):
    rng = np.random.default_rng(16)
    span = model.q_max - model.q_min
    for margin in (0.02, 0.05, 0.3, 0.5):
        x = rng.uniform(-0.1, 1.1, 12)             # inside, in the margins and beyond the limits
        q = model.q_min + x * span
        ref = -0.3 * margin * model.qdd_max * span * limit_gradient(q, model.q_min, model.q_max, margin)
        np.testing.assert_allclose(limit_acceleration(q, model.q_min, model.q_max, model.qdd_max, margin, 0.3),
                                   ref, rtol=1e-9, atol=1e-12)


def test_the_box_far_from_the_limits_equals_the_full_braking_computation(model):
    """Oracle: the braking-distance / no-overshoot / velocity-limit formula of acceleration_bounds
    evaluated directly for each limit (axes where the two velocity bounds cross are left out)."""
    rng = np.random.default_rng(17)
    box = AccelerationBox.of(model.q_min, model.q_max, model.qd_max, model.qdd_max, 0.9)
    a_b2 = 2.0 * 0.9 * model.qdd_max
    span, far = model.q_max - model.q_min, 0
    for _ in range(200):
        q = model.q_min + rng.uniform(-0.05, 1.05, 12) * span
        qd = rng.uniform(-1.2, 1.2, 12) * model.qd_max
        dt = float(rng.choice([0.001, 0.002, 0.01]))
        lo, hi = box.bounds(q, qd, dt)
        v, acc = [], []
        for room, xd in ((model.q_max - q, qd), (q - model.q_min, -qd)):
            br = room - np.maximum(xd * dt, 0.0)
            v.append(np.minimum(np.minimum(model.qd_max, np.sign(br) * np.sqrt(a_b2 * np.abs(br))),
                                2.0 * room / dt - xd))
            acc.append(np.clip((v[-1] - xd) / dt, -model.qdd_max, model.qdd_max))
        ok = v[0] + v[1] >= 0.0
        np.testing.assert_allclose(hi[ok], acc[0][ok], rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(-lo[ok], acc[1][ok], rtol=1e-12, atol=1e-9)
        far += not np.any(np.minimum(model.q_max - q, q - model.q_min)
                          < (np.abs(qd) + model.qd_max) * dt + model.qd_max ** 2 / a_b2)
    assert far > 0


def test_the_controllers_interior_box_equals_the_general_box_and_implies_q_inside_the_limits(model):
    """LimitBox.bounds at random references (positions over and beyond the range, speeds within the
    limits as the reference always is) against acceleration_bounds; an interior reference has every
    axis more than max_lead inside its limits, so the measured q (within max_lead) is inside too."""
    from boom_core.control.params import ControllerParams
    params = ControllerParams.defaults()
    rng = np.random.default_rng(18)
    box = LimitBox(model, params.brake_fraction, params.max_lead)
    span, kinds = model.q_max - model.q_min, set()
    for _ in range(400):
        q = model.q_min + rng.choice([rng.uniform(0.2, 0.8, 12), rng.uniform(-0.02, 1.02, 12)]) * span
        qd = rng.uniform(-1.0, 1.0, 12) * model.qd_max
        dt = float(rng.choice([0.001, 0.002, 0.01]))
        lo, hi, interior = box.bounds(np.concatenate((q, qd)), dt)
        ref_lo, ref_hi = acceleration_bounds(q, qd, model.q_min, model.q_max, model.qd_max, model.qdd_max,
                                             dt, params.brake_fraction)
        np.testing.assert_array_equal(lo, ref_lo)            # the same arithmetic: bit-exact
        np.testing.assert_array_equal(hi, ref_hi)
        if interior:
            assert np.all(np.minimum(model.q_max - q, q - model.q_min) > params.max_lead)
        kinds.add(interior)
    assert kinds == {True, False}
