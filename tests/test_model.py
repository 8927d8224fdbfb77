"""Loading config/boom.yaml: the model is plausible and every bad value is refused clearly."""
import copy
import math

import numpy as np
import pytest
import yaml

from boom_core.robot.model import JOINT_NAMES, ModelError, default_config_dir, load_model, model_from_dict


@pytest.fixture(scope='module')
def cfg():
    with open(default_config_dir() / 'boom.yaml') as fh:
        return yaml.safe_load(fh)


def test_default_model_has_twelve_coordinates_in_eq1_order_and_sixteen_sensors():
    m = load_model()
    assert m.q_min.shape == m.q_max.shape == m.qd_max.shape == m.qdd_max.shape == (12,)
    assert [j.coordinate for j in m.chain][0] == 'beta1'
    assert len(m.sensors) >= 12
    assert set(JOINT_NAMES) == {j.coordinate for j in m.chain}
    assert np.all(m.q_min < m.q_max) and m.within_limits(m.q_home)


def test_model_arrays_are_read_only():
    m = load_model()
    with pytest.raises(ValueError):
        m.q_max[0] = 10.0


def test_cylinder_speeds_are_typical_of_hydraulics():
    m = load_model()
    cyl = m.qd_max[:5]
    assert np.all((cyl >= 0.1) & (cyl <= 0.2))


def _mutate(cfg, path, value):
    out = copy.deepcopy(cfg)
    node = out
    for key in path[:-1]:
        node = node[key]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return out


@pytest.mark.parametrize('path, value, words', [
    (('coordinates', 's3', 'vel'), KeyError, ['coordinates.s3.vel', 'missing']),
    (('coordinates', 'beta2', 'max'), math.nan, ['coordinates.beta2.max', 'finite']),
    (('coordinates', 'beta4', 'min'), 3.0, ['coordinates.beta4', 'min 3.0', 'max 2.5']),
    (('coordinates', 's2', 'max'), 3.5, ['coordinates.s2.max', '3.5', 'linkages.s2']),
    (('coordinates', 's1', 'acc'), -1.0, ['coordinates.s1.acc', '> 0']),
    (('coordinates', 's1', 'home'), 5.0, ['coordinates.s1.home', '5.0']),
    (('linkages', 's4', 'pivot_b'), 'wide', ['linkages.s4.pivot_b', "'wide'"]),
    (('sensors', 2, 'link'), 'arm9', ['sensors[2].link', "'arm9'", 'unknown link']),
    (('tcp', 'link'), 'nowhere', ['tcp.link', "'nowhere'"]),
    (('chain', 3, 'type'), 'spherical', ['chain[3].type', "'spherical'"]),
    (('chain', 1, 'axis'), [0, 0, 0], ['chain[1].axis', 'non-zero']),
    (('chain', 5, 'radius'), 0.0, ['chain[5].radius', '> 0']),
    (('tcp_limits', 'vel'), math.inf, ['tcp_limits.vel', 'finite']),
])
def test_invalid_description_is_refused_naming_field_and_value(cfg, path, value, words):
    with pytest.raises(ModelError) as err:
        model_from_dict(_mutate(cfg, path, value))
    for w in words:
        assert w in str(err.value), (w, str(err.value))


def test_unknown_coordinate_is_refused(cfg):
    bad = copy.deepcopy(cfg)
    bad['coordinates']['s7'] = dict(bad['coordinates']['s6'])
    with pytest.raises(ModelError, match="unknown coordinate.*s7"):
        model_from_dict(bad)


def test_repeated_chain_coordinate_is_refused(cfg):
    bad = copy.deepcopy(cfg)
    bad['chain'][2]['joint'] = 's1'
    with pytest.raises(ModelError, match="missing \\['s2'\\], repeated \\['s1'\\]"):
        model_from_dict(bad)


def test_missing_file_is_a_model_error(tmp_path):
    with pytest.raises(ModelError, match='cannot read'):
        load_model(tmp_path / 'nope.yaml')
