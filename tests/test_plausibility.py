"""Physically impossible joint values are refused with the reason; the bound grows with the time."""
import numpy as np
import pytest
from boom_core.robot.model import load_model
from boom_ros.plausibility import JointPlausibility


@pytest.fixture(scope='module')
def model():
    return load_model()


def test_positions_outside_the_limits_beyond_the_tolerance_are_refused(model):
    gate = JointPlausibility.of(model, position_tolerance=0.05)
    q = np.array(model.q_home)
    assert gate.check(0.0, q) is None
    far = q.copy()
    far[0] = 1e6
    assert 'position[s1] = 1000000.0 is outside the limits' in gate.check(10.0, far)
    near = q.copy()
    near[0] = model.q_max[0] + 0.04                      # inside the tolerance, and reachable in 10 s
    assert gate.check(10.0, near) is None
    assert gate.refused == 1


def test_a_change_faster_than_the_actuators_is_refused_until_enough_time_has_passed(model):
    gate = JointPlausibility.of(model, position_tolerance=0.01, rate_factor=2.0)
    q = np.array(model.q_home)
    gate.check(0.0, q)
    moved = q.copy()
    moved[6] += 0.5                                      # beta1: 0.15 rad/s limit -> 0.3 rad/s plausible
    allowed_after = (0.5 - 0.01) / (2.0 * model.qd_max[6])
    assert 'position[beta1] moved +0.5' in gate.check(0.9 * allowed_after, moved)
    assert gate.check(1.1 * allowed_after, moved) is None


def test_velocities_above_the_factor_times_the_limit_are_refused(model):
    gate = JointPlausibility.of(model)
    qd = np.zeros(12)
    qd[11] = 2.5 * model.qd_max[11]
    assert 'velocity[beta6]' in gate.check(0.0, np.array(model.q_home), qd)
