"""Scenario files: validation, and the obstacle timeline applied at any time."""
import copy

import numpy as np
import pytest
import yaml

from boom_core.world.scenario import (ScenarioError, change_times, list_scenarios, load_scenario, obstacles_at,
                                scenario_from_dict, scenario_path)


@pytest.fixture(scope='module')
def paper_doc():
    with open(scenario_path('paper')) as fh:
        return yaml.safe_load(fh)


def test_every_shipped_scenario_loads(model):
    names = list_scenarios()
    assert 'paper' in names
    for name in names:
        if name.startswith('teleop'):
            continue
        s = load_scenario(name, model)
        assert s.duration > 0 and model.within_limits(s.q_start)


def test_a_move_with_duration_interpolates_and_sets_the_velocity(model, paper_doc):
    doc = copy.deepcopy(paper_doc)
    doc['obstacle_timeline'] = [{'t': 2.0, 'op': 'move', 'id': 1, 'position': [4.0, 0.0, 12.5], 'duration': 4.0}]
    s = scenario_from_dict(doc, model)
    p0 = np.array(doc['obstacles'][0]['position'], dtype=float)
    target = np.array([4.0, 0.0, 12.5])
    assert np.allclose(obstacles_at(s, 1.9).get(1).pose.position, p0)
    mid = obstacles_at(s, 3.0).get(1)
    np.testing.assert_allclose(mid.pose.position, p0 + 0.25 * (target - p0))
    np.testing.assert_allclose(mid.velocity, (target - p0) / 4.0)
    end = obstacles_at(s, 7.0).get(1)
    np.testing.assert_allclose(end.pose.position, target)
    np.testing.assert_allclose(end.velocity, 0.0)
    assert change_times(s) == [2.0, 6.0]


def test_add_and_remove_events(model, paper_doc):
    doc = copy.deepcopy(paper_doc)
    doc['obstacle_timeline'] = [
        {'t': 1.0, 'op': 'add', 'id': 9, 'type': 'sphere', 'radius': 0.5, 'position': [1.0, 2.0, 3.0]},
        {'t': 2.0, 'op': 'remove', 'id': 2}]
    s = scenario_from_dict(doc, model)
    assert 9 not in obstacles_at(s, 0.5) and 2 in obstacles_at(s, 0.5)
    assert 9 in obstacles_at(s, 1.0)
    assert 2 not in obstacles_at(s, 2.5) and 9 in obstacles_at(s, 2.5)
    assert 2 in s.obstacles  # the scenario itself is never modified


@pytest.mark.parametrize('mutate, words', [
    (lambda d: d['start'].update(q=[0.0] * 11), ['start.q', '12']),
    (lambda d: d['goal'].update(q=[9.0] * 12), ['goal.q[0]', 'outside']),
    (lambda d: d.update(duration=-1), ['duration', '> 0']),
    (lambda d: d.update(obstacle_timeline=[{'t': 1, 'op': 'move', 'id': 77, 'position': [0, 0, 0]}]),
     ['unknown obstacle id 77']),
    (lambda d: d.update(obstacle_timeline=[{'t': 1, 'op': 'teleport', 'id': 1}]), ['obstacle_timeline[0]', 'op']),
    (lambda d: d['obstacles'][0].update(radius=-1.0), ['obstacles[0]', 'radius']),
    (lambda d: d.pop('goal'), ['goal', 'missing']),
])
def test_invalid_scenario_is_refused_naming_the_field(model, paper_doc, mutate, words):
    doc = copy.deepcopy(paper_doc)
    mutate(doc)
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(doc, model)
    for w in words:
        assert w in str(err.value), str(err.value)


def test_the_expect_vocabulary_is_read_and_its_statuses_are_the_planners(model, paper_doc):
    from boom_core.planning.planner import PlanStatus
    from boom_core.world.scenario import PLANNER_STATUSES
    assert PLANNER_STATUSES == tuple(s.name for s in PlanStatus)
    doc = copy.deepcopy(paper_doc)
    doc['expect'] = {'reach_goal': False, 'planner_status': 'UNREACHABLE', 'hold': True}
    s = scenario_from_dict(doc, model)
    assert (s.reach_goal, s.planner_status, s.hold) == (False, 'UNREACHABLE', True)
    s = scenario_from_dict({k: v for k, v in paper_doc.items() if k != 'expect'}, model)
    assert (s.reach_goal, s.planner_status, s.hold) == (True, None, False)


@pytest.mark.parametrize('expect, words', [
    ({'planner_status': 'STUCK'}, 'expect.planner_status'),
    ({'reach_goal': 'yes'}, 'expect.reach_goal'),
    ({'hold': 1}, 'expect.hold'),
    ({'reach': True}, 'expect.reach'),
    ([True], 'expect'),
])
def test_a_bad_expectation_is_refused_naming_the_key(model, paper_doc, expect, words):
    doc = copy.deepcopy(paper_doc)
    doc['expect'] = expect
    with pytest.raises(ScenarioError, match=words):
        scenario_from_dict(doc, model)
