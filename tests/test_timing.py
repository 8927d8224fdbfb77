"""Time law (eq. 15-18, 27): limits hold everywhere (dense sampling), near time-optimal vs TOPP-RA and closed forms."""
import importlib.util
import pathlib
import sys

import numpy as np
import pytest
from boom_core.planning.spline import BezierSpline, SplineKind
from boom_core.planning.timing import (
    LimitMode,
    TcpLimits,
    TimeLawError,
    path_velocity_acceleration,
    plan_time_law,
)

_BENCH = pathlib.Path(__file__).resolve().parents[1] / 'benchmarks' / 'bench_timing.py'
sys.path.insert(0, str(_BENCH.parent))            # the TOPP-RA reference problem lives in the benchmark
_spec = importlib.util.spec_from_file_location('bench_timing', _BENCH)
bench_timing = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench_timing)

SLACK = 1e-9


def _curved_spline(kind=SplineKind.INTERPOLATING, m=12, seed=4):
    rng = np.random.default_rng(seed)
    th = np.linspace(0.0, 2.0, m)
    nodes = np.stack([3 * np.cos(th), 3 * np.sin(th), 0.5 * th], 1) + 0.2 * rng.normal(size=(m, 3))
    return BezierSpline.from_nodes(nodes, kind)


def _dense_ratios(law, spline, limits, angle, n=20001):
    t = np.linspace(law.t0, law.t_end, n)
    mu, md, mdd = law.evaluate(t)
    v, a = path_velocity_acceleration(spline, mu, md, mdd)
    vel = np.linalg.norm(v, axis=1) if limits.velocity_mode is LimitMode.NORM else np.abs(v).max(axis=1)
    return {'vel': vel / limits.vel, 'acc': np.abs(a).max(axis=1) / limits.acc,
            'ang_vel': angle * md / limits.ang_vel, 'ang_acc': angle * np.abs(mdd) / limits.ang_acc}


@pytest.mark.parametrize('kind', list(SplineKind))
@pytest.mark.parametrize('mode', list(LimitMode))
@pytest.mark.parametrize('angle', [0.0, 2.5])
def test_sampled_velocity_and_acceleration_never_exceed_the_limits(kind, mode, angle):
    spline = _curved_spline(kind)
    limits = TcpLimits(0.8, 1.5, 0.4, 0.6, mode)
    law = plan_time_law(spline, limits, angle, t0=3.0)
    for name, ratio in _dense_ratios(law, spline, limits, angle).items():
        assert ratio.max() <= 1.0 + SLACK, name
    # ... and the limits are actually used: the law is not trivially slow
    r = _dense_ratios(law, spline, limits, angle)
    assert max(r['vel'].max(), r['ang_vel'].max()) > 0.99
    assert max(r['acc'].max(), r['ang_acc'].max()) > 0.99


def test_limits_hold_between_grid_points_with_one_coarse_interval_per_segment():
    spline = _curved_spline(m=5)                      # long segments, strongly curved
    limits = TcpLimits(2.0, 1.0, 1.0, 1.0, LimitMode.BOX)
    law = plan_time_law(spline, limits, intervals_per_segment=1)
    for name, ratio in _dense_ratios(law, spline, limits, 0.0, n=40001).items():
        assert ratio.max() <= 1.0 + SLACK, name


@pytest.mark.parametrize('angle', [0.0, 2.0])
def test_duration_within_one_percent_of_toppra_on_the_same_box_problem(angle):
    spline = bench_timing.benchmark_path(m=20, length=6.0)
    limits = TcpLimits(1.0, 2.0, 0.5, 1.0, LimitMode.BOX)
    ref, _ = bench_timing.toppra_duration_and_solver(spline, angle, limits, 1001)
    law = plan_time_law(spline, limits, angle)
    assert law.duration <= 1.01 * ref
    assert law.duration >= 0.995 * ref                 # TOPP-RA is near optimal: ours cannot be much faster


def test_straight_line_matches_the_closed_form_trapezoid():
    length, v, a = 4.0, 1.0, 0.5
    nodes = np.linspace([0.0, 0, 0], [length, 0, 0], 9)
    spline = BezierSpline.from_nodes(nodes)
    law = plan_time_law(spline, TcpLimits(v, a, 1.0, 1.0, LimitMode.BOX), intervals_per_segment=4)
    assert law.duration == pytest.approx(length / v + v / a, rel=1e-9)    # accel phase ends on a grid point
    short = plan_time_law(BezierSpline.from_nodes(nodes * 0.1), TcpLimits(v, a, 1.0, 1.0))
    optimum = 2.0 * np.sqrt(0.4 / a)                                      # triangle profile
    assert optimum * (1 - 1e-12) <= short.duration <= 1.01 * optimum


def test_pure_rotation_matches_the_closed_form_trapezoid():
    spline = BezierSpline.from_nodes(np.zeros((3, 3)))
    w, alpha, angle = 0.5, 0.25, 3.0
    law = plan_time_law(spline, TcpLimits(1.0, 1.0, w, alpha), angle)
    optimum = angle / w + w / alpha
    assert optimum * (1 - 1e-12) <= law.duration <= 1.01 * optimum


def test_mu_is_monotone_and_meets_the_boundary_conditions():
    spline = _curved_spline()
    law = plan_time_law(spline, TcpLimits(0.8, 1.5, 0.4, 0.6), 1.0, t0=10.0)
    t = np.linspace(law.t0, law.t_end, 20001)
    mu, md, _ = law.evaluate(t)
    assert np.all(np.diff(mu) >= 0.0) and np.all(md >= 0.0)
    m0, md0, _ = law.evaluate(law.t0)
    m1, md1, mdd1 = law.evaluate(law.t_end)
    assert (m0, md0) == (0.0, 0.0) and (m1, md1, mdd1) == (1.0, 0.0, 0.0)
    mu_out, md_out, mdd_out = law.evaluate(np.array([law.t0 - 1.0, law.t_end + 1.0]))
    assert list(mu_out) == [0.0, 1.0] and np.all(md_out == 0.0) and np.all(mdd_out == 0.0)


def test_mu_dot_and_mu_ddot_match_finite_differences_of_mu():
    spline = _curved_spline()
    law = plan_time_law(spline, TcpLimits(0.8, 1.5, 0.4, 0.6), 1.0)
    rng = np.random.default_rng(1)
    t = rng.uniform(0.01, law.duration - 0.01, 200)
    t = t[np.min(np.abs(t[:, None] - law.t[None, :]), axis=1) > 1e-4]     # mu_ddot jumps at grid times
    h = 1e-6
    mu_p, md_p, _ = law.evaluate(t + h)
    mu_m, md_m, _ = law.evaluate(t - h)
    _, md, mdd = law.evaluate(t)
    np.testing.assert_allclose(md, (mu_p - mu_m) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(mdd, (md_p - md_m) / (2 * h), atol=1e-6)


def test_initial_path_velocity_is_kept_and_too_fast_a_start_is_rejected():
    spline = _curved_spline()
    limits = TcpLimits(0.8, 1.5, 0.4, 0.6)
    rest = plan_time_law(spline, limits)
    cruise = float(np.sqrt(rest.x.max()))
    moving = plan_time_law(spline, limits, mu_dot0=0.5 * cruise)
    assert moving.evaluate(0.0)[1] == pytest.approx(0.5 * cruise, rel=1e-12)
    assert moving.duration < rest.duration
    for ratio in _dense_ratios(moving, spline, limits, 0.0).values():
        assert ratio.max() <= 1.0 + SLACK
    with pytest.raises(TimeLawError, match='mu_dot0'):
        plan_time_law(spline, limits, mu_dot0=100.0 * cruise)


def test_bad_limits_are_rejected_with_the_field_name():
    with pytest.raises(TimeLawError, match='acc'):
        TcpLimits(1.0, 0.0, 1.0, 1.0)
    with pytest.raises(TimeLawError, match='velocity_mode'):
        TcpLimits(1.0, 1.0, 1.0, 1.0, 'sphere')
    with pytest.raises(TimeLawError, match='angle'):
        plan_time_law(_curved_spline(), TcpLimits(1.0, 1.0, 1.0, 1.0), angle=4.0)


def test_norm_limits_helper_bounds_the_acceleration_norm():
    spline = _curved_spline()
    limits = TcpLimits.from_norm_limits(0.8, 1.5, 0.4, 0.6)
    law = plan_time_law(spline, limits)
    t = np.linspace(0.0, law.duration, 20001)
    _, a = path_velocity_acceleration(spline, *law.evaluate(t))
    assert np.linalg.norm(a, axis=1).max() <= 1.5 * (1 + SLACK)
