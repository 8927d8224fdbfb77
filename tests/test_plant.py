"""The plant interface (boom_core.plant.base) and its fault injection, on every registered plant."""
import numpy as np
import pytest
import yaml

from boom_core.plant.base import (
    DriveCommand,
    Plant,
    PlantError,
    SensorOffset,
    SlowedActuator,
    StuckActuator,
)
from boom_core.plant.kinematic import advance, initial_state, load_drive_params
from boom_core.plant.registry import PLANT_KINDS, make_plant


def _mid(model):
    return 0.5 * (model.q_min + model.q_max)


def _toward(model, q0, fraction=0.2):
    """A command towards q0 + fraction of each range (no feedforward)."""
    target = q0 + fraction * (model.q_max - model.q_min) * np.where(np.arange(12) % 2, 1.0, -1.0)
    z = np.zeros(12)
    return DriveCommand(target, z, z)


@pytest.fixture(scope='module')
def leak_free_drives(tmp_path_factory):
    """config/drives.yaml without leakage: a held load then stays exactly put on every plant (the
    creep of the modelled leakage is checked in test_plant_dynamic.py)."""
    from boom_core.robot.model import default_config_dir
    cfg = yaml.safe_load((default_config_dir() / 'drives.yaml').read_text())
    for row in cfg.get('hydraulic', {}).get('actuators', {}).values():
        row['leakage'] = 0.0
    path = tmp_path_factory.mktemp('drives') / 'drives.yaml'
    path.write_text(yaml.safe_dump(cfg))
    return path


@pytest.fixture(params=sorted(PLANT_KINDS))
def plant(request, model, leak_free_drives):
    return make_plant(request.param, model, _mid(model), leak_free_drives)


def test_every_registered_plant_implements_the_interface(plant, model):
    assert isinstance(plant, Plant) and plant.kind in PLANT_KINDS
    m = plant.measure()
    np.testing.assert_array_equal(m.q, _mid(model))
    np.testing.assert_array_equal(m.qd, np.zeros(12))
    assert m.t == 0.0 and plant.dt > 0.0


def test_advance_integrates_whole_steps_and_holds_without_a_command(plant, model):
    assert plant.advance(None, 0.5 * plant.dt) == 0.0
    assert plant.advance(None, float('nan')) == 0.0
    assert plant.advance(None, 10.5 * plant.dt) == pytest.approx(10 * plant.dt)
    np.testing.assert_allclose(plant.measure().q, _mid(model), atol=1e-12)   # held (no leakage here)


def test_a_non_finite_command_is_never_integrated(plant, model):
    bad = DriveCommand(np.full(12, np.nan), np.zeros(12), np.zeros(12))
    plant.advance(bad, 0.2)
    assert np.all(np.isfinite(plant.measure().q))
    np.testing.assert_allclose(plant.measure().q, _mid(model), atol=1e-12)


def test_reset_outside_the_end_stops_is_refused(plant, model):
    with pytest.raises(PlantError, match='outside'):
        plant.reset(model.q_max + 1.0)
    with pytest.raises(PlantError):
        make_plant('no_such_model', model, _mid(model))


def test_the_kinematic_plant_is_the_functional_drive_model(model):
    params = load_drive_params(model=model)
    plant = make_plant('kinematic', model, _mid(model))
    cmd = _toward(model, _mid(model))
    state = initial_state(params, _mid(model))
    for _ in range(50):
        plant.advance(cmd, 0.002)
        state = advance(state, cmd, params, 0.002)
    m = plant.measure()
    np.testing.assert_array_equal(m.q, state.q)
    np.testing.assert_array_equal(m.qd, state.qd)
    assert m.t == pytest.approx(state.t)


def test_a_stuck_actuator_does_not_move_and_the_others_do(plant, model):
    q0 = _mid(model)
    plant.inject(StuckActuator('s3'))
    plant.advance(_toward(model, q0), 1.0)
    q = plant.measure().q
    assert q[2] == pytest.approx(q0[2], abs=1e-12)
    moved = np.abs(q - q0) > 1e-3
    assert moved.sum() == 11 and not moved[2]


def test_a_slowed_actuator_moves_at_its_fraction_of_the_speed(model):
    q0 = _mid(model)
    free = make_plant('kinematic', model, q0)
    slow = make_plant('kinematic', model, q0)
    slow.inject(SlowedActuator(0, factor=0.25))
    far = DriveCommand(np.asarray(model.q_max, float), np.zeros(12), np.zeros(12))
    free.advance(far, 0.5)
    slow.advance(far, 0.5)
    # saturated valve: the speed is the factor times the free one
    assert slow.measure().qd[0] == pytest.approx(0.25 * free.measure().qd[0], rel=1e-9)
    np.testing.assert_array_equal(slow.measure().q[1:], free.measure().q[1:])


def test_a_sensor_offset_shifts_only_the_measurement(plant, model):
    q0 = _mid(model)
    plant.inject(SensorOffset('beta2', offset=0.01))
    m = plant.measure()
    assert m.q[7] == pytest.approx(q0[7] + 0.01) and np.array_equal(np.delete(m.q, 7), np.delete(q0, 7))
    plant.clear_faults()
    assert plant.faults == () and plant.measure().q[7] == pytest.approx(q0[7])


def test_a_bad_fault_is_refused(plant):
    with pytest.raises(PlantError):
        plant.inject(StuckActuator('s9'))
    with pytest.raises(PlantError):
        SlowedActuator(0, factor=0.0)
    with pytest.raises(PlantError):
        plant.inject('stuck')


def test_a_measurement_with_a_non_finite_value_is_not_finite():
    from boom_core.plant.base import PlantMeasurement
    z = np.zeros(12)
    assert PlantMeasurement(0.0, z, z).is_finite()
    assert PlantMeasurement(0.0, z, z, z, np.zeros((12, 2))).is_finite()
    for field in range(4):
        values = [z.copy(), z.copy(), z.copy(), np.zeros((12, 2))]
        values[field].flat[3] = np.nan if field % 2 else np.inf
        assert not PlantMeasurement(0.0, *values).is_finite()
