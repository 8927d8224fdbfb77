"""boom_core.control: eq. 3 KKT solve, p terms (limits, damping, eq. 4 repulsion), joint-limit box, SNS.

Oracles: numpy lstsq / scipy dense KKT solves, finite differences of the potentials,
scipy.optimize.linprog for the feasibility of the saturated task, a discrete braking simulation.
"""
import numpy as np
import pytest
import scipy.linalg
from boom_core.control.limits import acceleration_bounds
from boom_core.control.redundancy import (
    singular_damping,
    solve_kkt,
    solve_saturated,
    weighted_sigma_min,
    weighting_diagonal,
)
from boom_core.control.terms.damping import damping_acceleration
from boom_core.control.terms.joint_limits import limit_acceleration, limit_gradient, limit_potential
from boom_core.control.terms.repulsion import khatib_potential, repulsion_kappa, repulsion_term
from scipy.optimize import linprog


def _random_case(rng, model, kin):
    q = rng.uniform(model.q_min + 0.05, model.q_max - 0.05)
    qd = rng.uniform(-0.5, 0.5, 12) * model.qd_max
    kin.update(q, qd)
    return q, qd, kin.jacobian_tcp(), kin.bias_tcp()


def test_weighting_charges_the_slow_macro_axes_more_than_the_micro_axes(model):
    p = weighting_diagonal(model.qdd_max)
    np.testing.assert_allclose(p, 1.0 / model.qdd_max ** 2)
    assert p[:5].min() > 10.0 * p[7:].max()      # s1..s5 vs beta2..beta6
    assert p[6] > 10.0 * p[7:].max()             # slew


def test_kkt_with_p_zero_is_the_weighted_minimum_norm_solution(model, kin):
    rng = np.random.default_rng(1)
    pd = weighting_diagonal(model.qdd_max)
    for _ in range(20):
        _, _, jac, _ = _random_case(rng, model, kin)
        b = rng.normal(size=6)
        sol = solve_kkt(pd, jac, np.zeros(12), b)
        # oracle: x = P^-1/2 y with y the least-norm solution of (J P^-1/2) y = b
        w = 1.0 / np.sqrt(pd)
        y = np.linalg.lstsq(jac * w, b, rcond=None)[0]
        np.testing.assert_allclose(sol.qdd, w * y, rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(jac @ sol.qdd, b, atol=1e-9)


def test_kkt_equals_the_dense_symmetric_kkt_solve_for_any_p(model, kin):
    rng = np.random.default_rng(2)
    pd = weighting_diagonal(model.qdd_max, rng.uniform(0.5, 2.0, 12))
    for _ in range(20):
        _, _, jac, _ = _random_case(rng, model, kin)
        p, b = rng.normal(size=12), rng.normal(size=6)
        kkt = np.block([[np.diag(pd), jac.T], [jac, np.zeros((6, 6))]])
        ref = scipy.linalg.solve(kkt, np.concatenate((p, b)), assume_a='sym')
        sol = solve_kkt(pd, jac, p, b)
        np.testing.assert_allclose(sol.qdd, ref[:12], rtol=1e-8, atol=1e-9)
        np.testing.assert_allclose(sol.lam, ref[12:], rtol=1e-8, atol=1e-9)
        assert sol.residual < 1e-9 and sol.damping == 0.0


def test_kkt_with_several_right_hand_sides_equals_separate_solves(model, kin):
    rng = np.random.default_rng(3)
    pd = weighting_diagonal(model.qdd_max)
    _, _, jac, _ = _random_case(rng, model, kin)
    p, b = rng.normal(size=12), rng.normal(size=(6, 2))
    both = solve_kkt(pd, jac, p, b)
    for k in range(2):
        np.testing.assert_allclose(both.qdd[:, k], solve_kkt(pd, jac, p, b[:, k]).qdd, atol=1e-12)


def test_damped_kkt_equals_the_regularised_kkt_and_stays_bounded_at_rank_loss():
    rng = np.random.default_rng(4)
    pd = rng.uniform(0.5, 3.0, 12)
    jac = rng.normal(size=(6, 12))
    jac[5] = jac[4]                              # exact rank loss
    b = rng.normal(size=6)
    b[5] = b[4] + 1.0                            # inconsistent: no exact solution exists
    p = rng.normal(size=12)
    sol = solve_kkt(pd, jac, p, b, sigma_threshold=0.5, damping_max=0.3)
    assert sol.sigma_min < 1e-7
    assert sol.damping == pytest.approx(0.09)
    kkt = np.block([[np.diag(pd), jac.T], [jac, -sol.damping * np.eye(6)]])
    ref = np.linalg.solve(kkt, np.concatenate((p, b)))
    np.testing.assert_allclose(sol.qdd, ref[:12], rtol=1e-8, atol=1e-9)
    # undamped: still finite (minimum-norm multipliers), no exception
    raw = solve_kkt(pd, jac, p, b)
    assert np.all(np.isfinite(raw.qdd)) and raw.residual > 0.1


def test_singular_damping_ramps_continuously_from_zero_at_the_threshold():
    assert singular_damping(0.3, 0.2, 0.1) == 0.0
    assert singular_damping(0.2, 0.2, 0.1) == 0.0
    assert singular_damping(0.0, 0.2, 0.1) == pytest.approx(0.01)
    vals = [singular_damping(s, 0.2, 0.1) for s in np.linspace(0.0, 0.2, 21)]
    assert np.all(np.diff(vals) <= 0.0)


def test_weighted_sigma_min_equals_the_smallest_singular_value_of_j_p_to_the_minus_half(model, kin):
    rng = np.random.default_rng(5)
    pd = weighting_diagonal(model.qdd_max)
    _, _, jac, _ = _random_case(rng, model, kin)
    ref = np.linalg.svd(jac / np.sqrt(pd), compute_uv=False)[-1]
    assert weighted_sigma_min(pd, jac) == pytest.approx(ref, rel=1e-9)


def test_repulsion_changes_only_the_nullspace_motion(model, kin):
    rng = np.random.default_rng(6)
    pd = weighting_diagonal(model.qdd_max)
    _, _, jac, _ = _random_case(rng, model, kin)
    jacs = kin.sensor_jacobians()
    normals = rng.normal(size=(len(model.sensors), 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    d = rng.uniform(0.3, 1.5, len(model.sensors))
    p_ext = repulsion_term(np.einsum('si,sij->sj', normals, jacs), d, 2.0, 0.5, 0.1)
    b = rng.normal(size=6)
    base = solve_kkt(pd, jac, np.zeros(12), b)
    pushed = solve_kkt(pd, jac, p_ext, b)
    np.testing.assert_allclose(jac @ pushed.qdd, jac @ base.qdd, atol=1e-9)
    assert np.linalg.norm(pushed.qdd - base.qdd) > 1e-3


def test_repulsion_is_the_negative_gradient_of_the_khatib_potential(model, kin):
    """Sphere obstacle: d_i(q) = |x_i(q) - c| - r; p_ext = -dU/dq by central differences."""
    rng = np.random.default_rng(7)
    q = model.q_home + rng.uniform(-0.05, 0.05, 12)
    kin.update(q)
    pts = kin.sensor_points()
    centre = pts[7] + np.array([0.0, 0.4, 0.9])      # near arm3_b
    radius, d0, k = 0.3, 2.0, 0.7

    def distances(qq):
        kin.update(qq)
        x = kin.sensor_points()
        return np.linalg.norm(x - centre, axis=1) - radius, x

    def energy(qq):
        return float(np.sum(khatib_potential(distances(qq)[0], d0, k)))

    d, x = distances(q)
    assert np.sum(d < d0) >= 2
    normals = (x - centre) / np.linalg.norm(x - centre, axis=1, keepdims=True)
    kin.update(q)
    p_ext = repulsion_term(np.einsum('si,sij->sj', normals, kin.sensor_jacobians()), d, d0, k, 1e-6)
    h = 1e-6
    grad = np.array([(energy(q + h * e) - energy(q - h * e)) / (2 * h) for e in np.eye(12)])
    np.testing.assert_allclose(p_ext, -grad, rtol=1e-5, atol=1e-7)


def test_kappa_matches_eq4_is_zero_beyond_d0_and_capped_near_contact():
    d = np.array([0.5, 1.0, 2.0, 3.0])
    np.testing.assert_allclose(repulsion_kappa(d, 2.0, 1.5, 0.01),
                               [1.5 * (2.0 - 0.5) / 0.25, 1.5 * 0.5, 0.0, 0.0])
    tiny = repulsion_kappa(np.array([0.0, 1e-9, -0.2, 0.1]), 2.0, 1.0, 0.1)
    assert np.all(np.isfinite(tiny))
    np.testing.assert_allclose(tiny, repulsion_kappa(np.array([0.1]), 2.0, 1.0, 0.1)[0])
    # kappa = -dU/dd
    dd = np.linspace(0.2, 1.9, 9)
    h = 1e-6
    fd = -(khatib_potential(dd + h, 2.0, 1.5) - khatib_potential(dd - h, 2.0, 1.5)) / (2 * h)
    np.testing.assert_allclose(repulsion_kappa(dd, 2.0, 1.5, 0.01), fd, rtol=1e-6)


def test_limit_gradient_matches_finite_differences_of_the_potential(model):
    rng = np.random.default_rng(8)
    span = model.q_max - model.q_min
    for _ in range(10):
        # mix of coordinates inside the margins and in the middle
        x = rng.choice([0.01, 0.03, 0.5, 0.97, 0.99], 12) + rng.uniform(-0.005, 0.005, 12)
        q = model.q_min + x * span
        h = 1e-7 * span
        fd = np.array([(limit_potential(q + h[i] * e, model.q_min, model.q_max, 0.05, 2.0)
                        - limit_potential(q - h[i] * e, model.q_min, model.q_max, 0.05, 2.0)) / (2 * h[i])
                       for i, e in enumerate(np.eye(12))])
        np.testing.assert_allclose(limit_gradient(q, model.q_min, model.q_max, 0.05, 2.0), fd,
                                   rtol=1e-5, atol=1e-6)


def test_limit_acceleration_pushes_away_from_the_nearest_limit_and_vanishes_in_the_middle(model):
    span = model.q_max - model.q_min
    a_lo = limit_acceleration(model.q_min + 0.01 * span, model.q_min, model.q_max, model.qdd_max, 0.05, 0.3)
    a_hi = limit_acceleration(model.q_max - 0.01 * span, model.q_min, model.q_max, model.qdd_max, 0.05, 0.3)
    a_mid = limit_acceleration(model.q_min + 0.5 * span, model.q_min, model.q_max, model.qdd_max, 0.05, 0.3)
    assert np.all(a_lo > 0.0) and np.all(a_hi < 0.0) and np.all(a_mid == 0.0)
    np.testing.assert_allclose(a_lo, 0.3 * model.qdd_max * 0.8)       # linear ramp: 1 - 0.01/0.05


def test_damping_acceleration_opposes_the_velocity():
    np.testing.assert_allclose(damping_acceleration(np.array([1.0, -2.0]), np.array([2.0, 0.5])), [-2.0, 1.0])


def test_acceleration_bounds_keep_velocity_acceleration_and_a_braking_path_inside_the_limits(model):
    """Any qdd in the box, then full braking at brake_fraction * qdd_max (discrete, same dt):
    the position never leaves [q_min, q_max] and the velocity never exceeds qd_max."""
    rng = np.random.default_rng(9)
    dt, frac = 0.002, 0.9
    lim = (model.q_min, model.q_max, model.qd_max, model.qdd_max)
    for _ in range(300):
        q = rng.uniform(model.q_min, model.q_max)
        qd = rng.uniform(-1.0, 1.0, 12) * model.qd_max
        # only start from states from which stopping is possible at all
        room = np.where(qd > 0, model.q_max - q, q - model.q_min)
        if np.any(qd ** 2 / (2 * frac * model.qdd_max) > room):
            continue
        lo, hi = acceleration_bounds(q, qd, *lim, dt, frac)
        assert np.all(lo <= hi + 1e-12)
        assert np.all(np.abs(lo) <= model.qdd_max + 1e-12) and np.all(np.abs(hi) <= model.qdd_max + 1e-12)
        qdd = rng.uniform(lo, hi)
        qd1 = qd + qdd * dt
        q1 = q + 0.5 * (qd + qd1) * dt
        assert np.all(np.abs(qd1) <= model.qd_max + 1e-12)
        assert np.all(q1 <= model.q_max + 1e-12) and np.all(q1 >= model.q_min - 1e-12)
        # brake with the box itself (as the controller does), until at rest
        for _ in range(2000):
            lo, hi = acceleration_bounds(q1, qd1, *lim, dt, frac)
            a = np.clip(-qd1 / dt, lo, hi)
            qd2 = qd1 + a * dt
            q1, qd1 = q1 + 0.5 * (qd1 + qd2) * dt, qd2
            assert np.all(q1 <= model.q_max + 1e-9) and np.all(q1 >= model.q_min - 1e-9)
            if np.all(qd1 == 0.0):
                break


def test_acceleration_bounds_drive_an_axis_beyond_its_limit_back(model):
    q = model.q_max + 0.01
    _, hi = acceleration_bounds(q, np.zeros(12), model.q_min, model.q_max, model.qd_max, model.qdd_max, 0.002, 0.9)
    assert np.all(hi < 0.0)


def test_saturated_solution_equals_the_kkt_solution_when_the_box_is_inactive(model, kin):
    rng = np.random.default_rng(10)
    pd = weighting_diagonal(model.qdd_max)
    _, _, jac, bias = _random_case(rng, model, kin)
    task, p = 0.01 * rng.normal(size=6), 0.01 * rng.normal(size=12)
    free = solve_kkt(pd, jac, p, task - bias)
    sat = solve_saturated(pd, jac, p, task, bias, -np.full(12, 1e3), np.full(12, 1e3))
    np.testing.assert_allclose(sat.qdd, free.qdd, atol=1e-12)
    assert sat.scale == 1.0 and not sat.saturated.any() and not sat.clamped


def _max_feasible_scale(jac, task, bias, lo, hi):
    """linprog: max s in [0, 1] s.t. J x - s task = -bias, lo <= x <= hi (None: infeasible even at 0)."""
    c = np.zeros(13)
    c[12] = -1.0
    a_eq = np.hstack((jac, -task[:, None]))
    res = linprog(c, A_eq=a_eq, b_eq=-bias, bounds=list(zip(lo, hi)) + [(0.0, 1.0)], method='highs')
    return res.x[12] if res.status == 0 else None


def test_saturated_solution_stays_in_the_box_and_scales_the_task_close_to_the_feasible_maximum(model, kin):
    rng = np.random.default_rng(11)
    pd = weighting_diagonal(model.qdd_max)
    exact = cases = 0
    ratios = []
    for _ in range(60):
        q, qd, jac, bias = _random_case(rng, model, kin)
        lo, hi = acceleration_bounds(q, qd, model.q_min, model.q_max, model.qd_max, model.qdd_max, 0.002, 0.9)
        task = rng.normal(size=6) * rng.choice([0.1, 1.0, 5.0])
        p = pd * damping_acceleration(qd, 2.0)
        sol = solve_saturated(pd, jac, p, task, bias, lo, hi)
        s_lp = _max_feasible_scale(jac, task, bias, lo, hi)
        assert np.all(sol.qdd >= lo - 1e-9) and np.all(sol.qdd <= hi + 1e-9)
        if s_lp is None:
            assert sol.clamped
            continue
        cases += 1
        assert not sol.clamped
        # the task holds exactly at the reported scale, which can never exceed the feasible maximum
        np.testing.assert_allclose(jac @ sol.qdd, sol.scale * task - bias, atol=1e-6)
        assert sol.scale <= s_lp + 1e-7
        exact += sol.scale == 1.0
        ratios.append(sol.scale / s_lp)
    # SNS is a greedy active-set scheme, not the LP optimum: close to it, and exact when s* = 1 is easy
    assert cases >= 30 and exact >= 10
    assert min(ratios) >= 0.8 and np.median(ratios) >= 0.97


def test_saturated_solution_is_feasible_whenever_the_lp_says_so_even_if_the_box_excludes_the_s0_solution(model, kin):
    """The box of an axis next to its limit can exclude the unconstrained s = 0 solution (the paper
    scenario: s6 0.3 um from its end stop, lo = +0.6 m/s^2). SNS must then saturate that axis, not an
    unrelated critical one: before the fix it clamped all 12 axes to their bounds (task residual
    3.8 m/s^2 where an exact solution existed)."""
    rng = np.random.default_rng(12)
    pd = weighting_diagonal(model.qdd_max)
    feasible = 0
    for _ in range(60):
        q, qd, jac, bias = _random_case(rng, model, kin)
        lo, hi = -model.qdd_max.copy(), model.qdd_max.copy()
        task = 0.05 * rng.normal(size=6)
        p = pd * damping_acceleration(qd, 2.0)
        x0 = solve_kkt(pd, jac, p, -bias).qdd
        i = int(rng.integers(12))                 # exclude the s = 0 solution on one axis
        lo[i] = x0[i] + rng.uniform(0.05, 0.6) * (hi[i] - x0[i])
        sol = solve_saturated(pd, jac, p, task, bias, lo, hi)
        assert np.all(sol.qdd >= lo - 1e-9) and np.all(sol.qdd <= hi + 1e-9)
        if _max_feasible_scale(jac, task, bias, lo, hi) is None:
            continue
        feasible += 1
        assert not sol.clamped, 'the LP finds a feasible scale, SNS clamped'
        np.testing.assert_allclose(jac @ sol.qdd, sol.scale * task - bias, atol=1e-6)
    assert feasible >= 40


def test_when_nothing_is_feasible_the_fallback_is_the_box_least_squares_closest_to_the_task(model, kin):
    """Nothing feasible even at s = 0: the returned acceleration minimises the task residual
    |J qdd + bias| over the box (checked against scipy's SLSQP on the same problem), instead of
    the clip of some active set's solution."""
    from scipy.optimize import minimize
    rng = np.random.default_rng(13)
    pd = weighting_diagonal(model.qdd_max)
    cases = 0
    for _ in range(40):
        q, qd, jac, bias = _random_case(rng, model, kin)
        bias = bias + rng.normal(size=6) * 2.0          # a bias the box cannot cancel
        lo, hi = -0.05 * model.qdd_max, 0.05 * model.qdd_max
        p = pd * damping_acceleration(qd, 2.0)
        if _max_feasible_scale(jac, np.zeros(6), bias, lo, hi) is not None:
            continue
        cases += 1
        sol = solve_saturated(pd, jac, p, np.zeros(6), bias, lo, hi)
        assert sol.clamped and sol.scale == 0.0
        assert np.all(sol.qdd >= lo - 1e-12) and np.all(sol.qdd <= hi + 1e-12)
        ref = minimize(lambda x, a=jac, b=bias: float(np.sum((a @ x + b) ** 2)), np.zeros(12),
                       jac=lambda x, a=jac, b=bias: 2.0 * a.T @ (a @ x + b), bounds=list(zip(lo, hi)),
                       method='SLSQP', options={'ftol': 1e-14, 'maxiter': 500})
        ours = float(np.linalg.norm(jac @ sol.qdd + bias))
        assert ours <= np.sqrt(ref.fun) * (1.0 + 1e-3) + 1e-6
    assert cases >= 10
