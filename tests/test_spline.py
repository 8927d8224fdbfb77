"""Cubic Bezier splines (eq. 13-14) against scipy's CubicSpline and BSpline and finite differences."""
import numpy as np
import pytest
from boom_core.planning.spline import BezierSpline, SplineKind
from scipy.integrate import quad
from scipy.interpolate import BSpline, CubicSpline

RNG = np.random.default_rng(11)


def _nodes(m, rng=RNG):
    return np.cumsum(rng.normal(size=(m, 3)), axis=0)


def _mu_dense(n=2001):
    return np.concatenate([np.linspace(0.0, 1.0, n), [1.0]])


@pytest.mark.parametrize('m', [2, 3, 5, 17])
def test_natural_interpolating_spline_equals_scipy_cubicspline(m):
    nodes = _nodes(m)
    sp = BezierSpline.from_nodes(nodes, SplineKind.INTERPOLATING)
    ref = CubicSpline(np.linspace(0.0, 1.0, m), nodes, bc_type='natural')
    mu = _mu_dense()
    for order in range(3):
        np.testing.assert_allclose(sp.evaluate(mu, order), ref(mu, order), atol=1e-12 * (m - 1) ** order * 10,
                                   rtol=1e-12)


@pytest.mark.parametrize('m', [2, 4, 9])
def test_clamped_interpolating_spline_equals_scipy_cubicspline(m):
    nodes = _nodes(m)
    t0, t1 = RNG.normal(size=(2, 3)) * 5
    sp = BezierSpline.from_nodes(nodes, 'interpolating', start_tangent=t0, end_tangent=t1)
    ref = CubicSpline(np.linspace(0.0, 1.0, m), nodes, bc_type=((1, t0), (1, t1)))
    mu = _mu_dense()
    for order in range(3):
        np.testing.assert_allclose(sp.evaluate(mu, order), ref(mu, order), atol=1e-11, rtol=1e-12)
    np.testing.assert_allclose(sp.evaluate(0.0, 1), t0, atol=1e-12)
    np.testing.assert_allclose(sp.evaluate(1.0, 1), t1, atol=1e-12)


def test_interpolating_spline_passes_through_every_node_at_uniform_mu():
    nodes = _nodes(12)
    sp = BezierSpline.from_nodes(nodes)
    np.testing.assert_allclose(sp(np.linspace(0, 1, 12)), nodes, atol=1e-12)


@pytest.mark.parametrize('m', [2, 3, 6, 20])
def test_approximating_spline_equals_scipy_bspline_with_uniform_knots(m):
    nodes = _nodes(m)
    sp = BezierSpline.from_nodes(nodes, SplineKind.APPROXIMATING)
    h = 1.0 / (m - 1)
    ctrl = np.concatenate([2 * nodes[:1] - nodes[1:2], nodes, 2 * nodes[-1:] - nodes[-2:-1]])
    knots = h * np.arange(-3, m + 3)
    ref = BSpline(knots, ctrl, 3)
    mu = _mu_dense()
    for order in range(3):
        np.testing.assert_allclose(sp.evaluate(mu, order), ref(mu, order), atol=1e-11, rtol=1e-12)
    np.testing.assert_allclose(sp(0.0), nodes[0], atol=1e-13)
    np.testing.assert_allclose(sp(1.0), nodes[-1], atol=1e-13)


@pytest.mark.parametrize('kind', list(SplineKind))
def test_spline_is_c2_at_segment_joints(kind):
    m = 9
    sp = BezierSpline.from_nodes(_nodes(m), kind)
    joints = np.arange(1, m - 1) / (m - 1)
    eps = 1e-12
    for order in range(3):
        left = sp.evaluate(joints - eps, order)
        right = sp.evaluate(joints, order)
        np.testing.assert_allclose(left, right, atol=1e-8 * (m - 1) ** order)
    # the third derivative jumps in general: the test can tell a C2 joint from a C3 one
    assert np.abs(sp.evaluate(joints - eps, 3) - sp.evaluate(joints, 3)).max() > 1e-3


@pytest.mark.parametrize('kind', list(SplineKind))
def test_derivatives_match_finite_differences(kind):
    sp = BezierSpline.from_nodes(_nodes(7), kind)
    mu = RNG.uniform(0.01, 0.99, size=50)
    h = 1e-6
    for order in (1, 2, 3):
        fd = (sp.evaluate(mu + h, order - 1) - sp.evaluate(mu - h, order - 1)) / (2 * h)
        np.testing.assert_allclose(sp.evaluate(mu, order), fd, rtol=1e-5, atol=1e-4)


def test_eq14_last_segment_includes_mu_one_and_mu_is_clipped():
    sp = BezierSpline.from_nodes(_nodes(5))
    k, nu = sp.locate(np.array([0.0, 0.25, 0.5 - 1e-15, 1.0, 1.5, -0.2]))
    np.testing.assert_array_equal(k, [0, 1, 1, 3, 3, 0])
    np.testing.assert_allclose(nu, [0.0, 0.0, 1.0, 1.0, 1.0, 0.0], atol=1e-13)


def test_arc_length_matches_adaptive_quadrature_and_straight_line():
    sp = BezierSpline.from_nodes(_nodes(6, np.random.default_rng(3)), SplineKind.APPROXIMATING)
    q = np.array([0.0, 0.13, 0.5, 0.77, 1.0])
    joints = list(np.linspace(0, 1, 6))
    ref = [quad(lambda s: float(sp.speed(s)), 0.0, b, points=[j for j in joints if j < b], epsabs=1e-13,
                epsrel=1e-13, limit=200)[0] if b > 0 else 0.0 for b in q]
    np.testing.assert_allclose(sp.arc_length(q), ref, rtol=1e-8, atol=1e-12)
    line = BezierSpline.from_nodes(np.array([[0.0, 0, 0], [1.0, 2.0, 2.0], [2.0, 4.0, 4.0]]))
    assert line.arc_length(1.0) == pytest.approx(6.0, rel=1e-12)


def test_bad_inputs_are_rejected_with_the_field_name():
    with pytest.raises(ValueError, match='nodes'):
        BezierSpline.from_nodes(np.zeros((1, 3)))
    with pytest.raises(ValueError, match='kind'):
        BezierSpline.from_nodes(_nodes(3), 'wiggly')
    with pytest.raises(ValueError, match='start_tangent'):
        BezierSpline.from_nodes(_nodes(3), start_tangent=np.array([np.nan, 0, 0]))
    with pytest.raises(ValueError, match='order'):
        BezierSpline.from_nodes(_nodes(3)).evaluate(0.5, 4)
