"""The closed loop on fault 12's recorded graph timing (boom_core.simulation.recorded_timing,
tests/data/fault12_timing.npz: the run in which beta2 swung, docs/reliability.md)."""
import dataclasses
import pathlib

import numpy as np

from boom_core.plant.dynamic import DynamicPlant
from boom_core.plant.registry import make_plant
from boom_core.robot.model import JOINT_NAMES
from boom_core.simulation.lockstep import node_parameters
from boom_core.simulation.recorded_timing import mode_amplitude, replay_timing
from boom_core.world.scenario import load_scenario

TIMING = pathlib.Path(__file__).resolve().parent / 'data' / 'fault12_timing.npz'
BETA2 = JOINT_NAMES.index('beta2')


def test_the_mode_amplitude_of_a_sine_in_the_band_is_its_amplitude_and_outside_it_nothing():
    t = np.arange(0.0, 2.0, 0.004) + np.random.default_rng(1).uniform(-5e-4, 5e-4, 500)  # jittered ticks
    assert abs(mode_amplitude(t, 0.3 * np.sin(2 * np.pi * 18.0 * t + 0.4)) - 0.3) < 0.01
    assert mode_amplitude(t, 0.3 * np.sin(2 * np.pi * 4.0 * t) + 0.1 * t) < 0.005


def test_on_fault_12s_recorded_timing_beta2_stays_within_its_limit_with_the_feedforward_filter_only(model):
    """18 s of the paper task on the recorded ticks and receipts, with the recording's 0.2 s stall of
    the drive and proximity at 10.4 s: with the shipped drives beta2 stays below half its velocity
    limit and no path-tolerance stop occurs (measured 0.21x); without the acceleration feedforward
    filter its hydraulic mode grows to more than the limit (measured 2.18x, the recording's swing)."""
    timing = np.load(TIMING)
    scenario = load_scenario('paper', model)
    shipped = replay_timing(model, scenario, timing, 18.0, 0.5)
    assert shipped.peak[BETA2] < 0.5, shipped.peak
    assert 'PATH_TOLERANCE_VIOLATED' not in shipped.statuses, shipped.statuses
    params = make_plant(node_parameters('hydraulic_drive_sim')['plant'], model, model.q_home).params
    unfiltered = DynamicPlant(model, dataclasses.replace(params, accel_feedforward_time=0.0), model.q_home)
    swing = replay_timing(model, scenario, timing, 18.0, 0.5, unfiltered)
    assert swing.peak[BETA2] > 1.0, swing.peak
