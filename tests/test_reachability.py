"""Reachability of a TCP pose within the joint limits (boom_core.planning.reachability).

Oracles: the forward kinematics of the configuration the check returns (an IK answer is right when
FK of it is the goal), random configurations for the reach radius, and an independent bound on the
workspace (the lowest TCP position any configuration within the limits reaches, maximised with
scipy's SLSQP, a different solver than the check's least squares).
"""
import numpy as np
import pytest
from scipy.optimize import minimize

from boom_core.planning.reachability import check_reachable, reach_radius
from boom_core.robot.kinematics import Kinematics


def _random_q(model, rng):
    return model.q_min + rng.random(12) * (model.q_max - model.q_min)


def test_the_reach_radius_holds_every_tcp_position_and_is_close_to_the_farthest_one(model, kin):
    centre, radius = reach_radius(model)
    rng = np.random.default_rng(3)
    dist = []
    for _ in range(2000):
        kin.update(_random_q(model, rng))
        dist.append(np.linalg.norm(kin.tcp_position() - centre))
    assert max(dist) <= radius
    assert max(dist) >= 0.9 * radius       # a bound, but not a loose one


@pytest.mark.parametrize('seed', range(6))
def test_a_pose_of_a_configuration_within_the_limits_is_reachable_and_fk_of_the_answer_is_that_pose(model, kin, seed):
    rng = np.random.default_rng(100 + seed)
    kin.update(_random_q(model, rng))
    p, rot = kin.tcp_position(), kin.tcp_rotation()
    result = check_reachable(model, p, rot)
    assert result.reachable, result.reason
    assert model.within_limits(result.q)
    check = Kinematics(model)
    check.update(result.q)
    assert np.linalg.norm(check.tcp_position() - p) <= 1e-3
    cos = np.clip(0.5 * (np.trace(rot.T @ check.tcp_rotation()) - 1.0), -1.0, 1.0)
    assert np.degrees(np.arccos(cos)) <= 0.1


def test_a_goal_beyond_the_reach_radius_is_unreachable_without_an_ik_solve(model):
    centre, radius = reach_radius(model)
    result = check_reachable(model, centre + np.array([radius + 0.5, 0.0, 0.0]), np.eye(3))
    assert not result.reachable and result.seeds_tried == 0
    assert 'beyond the reach' in result.reason and f'{radius:.2f}' in result.reason


def test_a_goal_inside_the_radius_but_below_the_lowest_reachable_point_is_unreachable(model, kin):
    def height(q):
        kin.update(q)
        return kin.tcp_position()[2]
    bounds = list(zip(model.q_min, model.q_max))
    rng = np.random.default_rng(7)
    z_min = min(minimize(height, _random_q(model, rng), method='SLSQP', bounds=bounds).fun for _ in range(6))
    centre, radius = reach_radius(model)
    goal = np.array([0.0, 0.0, z_min - 0.3])
    assert np.linalg.norm(goal - centre) < radius          # the cheap test cannot refuse it
    result = check_reachable(model, goal, np.eye(3))
    assert not result.reachable, result.reason
    assert result.seeds_tried >= 3 and result.position_error > 1e-3
    assert 'no configuration within the joint limits' in result.reason


def test_bad_goals_are_refused_with_the_reason(model):
    with pytest.raises(ValueError, match='position'):
        check_reachable(model, [np.nan, 0.0, 0.0], np.eye(3))
    with pytest.raises(ValueError, match='rotation'):
        check_reachable(model, [10.0, 0.0, 5.0], 2.0 * np.eye(3))
