"""The closed loop of a scenario on a graph run's recorded timing instead of the lockstep's regular
ticks (:func:`replay_timing`; the CLI is tools/replay_timing.py).

``timing``: int32 arrays (n, 2) [us] ``cmd``, ``js``, ``prox``: the header stamp of each
/drive/command, /joint_states and /proximity message of a recording relative to the first command,
and its receipt delay (the recorder's log time minus the stamp). Simulation time is that time minus
``shift``. The model of the graph:

* the controller ticks at the command stamps with the node's period rule (the measured period
  clipped to [0.25, 4] x 1/rate); it sees the newest joint state and proximity reading received, or
  none once they are older than its ``joint_state_timeout`` / ``proximity_timeout``;
* the drive ticks at the joint-state stamps: it integrates the plant up to the tick (at most
  ``max_catch_up``, then it skips ahead) with the newest command received, extrapolated to the
  interval's middle (:func:`~boom_core.plant.base.extrapolate_command`; valves closed past
  ``extrapolation_horizon``), as the drive node does;
* each proximity reading is computed from the joint state of its stamp;
* the planner runs at its rate, the obstacles are re-sampled at the publisher's rate.

Parameters are the nodes' (schema + params files, :func:`~boom_core.simulation.lockstep.node_parameters`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from boom_core.plant.base import DriveCommand, Plant, extrapolate_command
from boom_core.robot.kinematics import Kinematics
from boom_core.robot.model import BoomModel
from boom_core.simulation.lockstep import default_sim_setup, node_parameters, start_run
from boom_core.world.scenario import Scenario, obstacles_at


@dataclass
class TimingReplay:
    """``peak`` (12,) largest |qd| / qd_max; ``statuses`` {status name: controller ticks};
    ``errors`` (n, 2) [s, m] time and TCP position error against the setpoint of each tick with one;
    ``velocities`` (m, 13) [s, per s] each drive tick's time and qd."""

    peak: np.ndarray
    statuses: dict
    errors: np.ndarray
    velocities: np.ndarray


def mode_amplitude(t: np.ndarray, v: np.ndarray, band=(12.0, 25.0), step: float = 0.004) -> float:
    """Amplitude of ``v(t)`` in ``band`` [Hz]: resampled at ``step`` [s], its linear trend removed,
    :math:`2\\sqrt{\\sum_{f_k \\in band} |V_k|^2} / N` of its one-sided DFT (a sine of amplitude a at a
    bin inside the band: a)."""
    grid = np.arange(t[0], t[-1], step)
    y = np.interp(grid, t, v)
    y = y - np.polyval(np.polyfit(grid, y, 1), grid)           # without its linear trend
    spectrum = np.fft.rfft(y)
    f = np.fft.rfftfreq(len(y), step)
    inside = (f > band[0]) & (f < band[1])
    return float(2.0 * np.sqrt(np.sum(np.abs(spectrum[inside]) ** 2)) / len(y))


def replay_timing(model: BoomModel, scenario: Scenario, timing, duration: float, shift: float,
                  plant: Plant | None = None) -> TimingReplay:
    """Run ``scenario`` for ``duration`` [s] on ``timing`` (module doc) shifted by ``shift`` [s];
    ``plant``: instead of the drive's default plant."""
    setup = default_sim_setup(model)
    config = setup['config']
    plant = setup['plant'] if plant is None else plant
    run = start_run(model, scenario, setup['controller_params'], setup['planner_params'], plant, config,
                    inverse_dynamics=setup['inverse_dynamics'])
    ctl, drv = node_parameters('boom_controller'), node_parameters('hydraulic_drive_sim')
    period, horizon = 1.0 / ctl['rate'], drv['extrapolation_horizon']
    # (times [s], receipts [s]) of each message in simulation time
    cmd, js, prox = ((timing[k][:, 0] * 1e-6 - shift, (timing[k][:, 0] + timing[k][:, 1]) * 1e-6 - shift)
                     for k in ('cmd', 'js', 'prox'))
    events = sorted([(t, 0, i) for i, t in enumerate(js[0]) if t > 0.0]
                    + [(t, 1, i) for i, t in enumerate(cmd[0]) if t > 0.0])
    kin_prox = Kinematics(model)
    state = plant.measure()
    anchor = 0.0                      # the drive's clock offset (grows when it skips ahead)
    published = []                    # (stamp, receipt, q, qd)
    commands = []                     # (receipt, stamp, DriveCommand)
    reading = None                    # (receipt, sensors, links)
    next_prox, next_plan, next_obstacles = 0, 0.0, 0.0
    world = signature = last_tick = None
    peak = np.zeros(len(model.qd_max))
    errors, velocities, statuses = [], [], {}
    for t, kind, i in events:
        if t > duration:
            break
        if kind == 0:                                   # drive tick
            lag = (t - anchor) - state.t
            if lag > drv['max_catch_up']:
                anchor += lag - drv['max_catch_up']
                lag = drv['max_catch_up']
            command = None
            received = [c for c in commands[-8:] if c[0] <= t]
            if received and t - received[-1][1] <= horizon:
                tau = min(t - 0.5 * lag - received[-1][1], horizon)
                command = extrapolate_command(received[-1][2], tau, model.q_min, model.q_max, model.qd_max)
            plant.advance(command, lag)
            state = plant.measure()
            published.append((t, js[1][i], np.array(state.q), np.array(state.qd)))
            peak = np.maximum(peak, np.abs(state.qd) / model.qd_max)
            velocities.append((t, *state.qd))
            continue
        while next_prox < len(prox[0]) and prox[1][next_prox] <= t:     # readings received by now
            source = [p for p in published[-60:] if abs(p[0] - prox[0][next_prox]) < 1e-4]
            if source:
                kin_prox.update(source[-1][2])
                reading = (prox[1][next_prox],
                           run.proximity.sensor_distances(kin_prox.sensor_points(), config.sensing_range),
                           run.proximity.link_distances(*kin_prox.link_capsules(), config.sensing_range))
            next_prox += 1
        if t >= next_obstacles:
            world = obstacles_at(scenario, t)
            if world.pose_signature() != signature:
                signature = world.pose_signature()
                run.proximity.sync(world)
            next_obstacles += 1.0 / config.obstacle_rate
        if t >= next_plan:
            update = run.planner.update(t, world)
            if update.trajectory is not None:
                run.follower.push(update.trajectory, t)
            next_plan += 1.0 / config.planner_rate
        seen = [p for p in published[-30:] if p[1] <= t]
        q = qd = None
        if seen and t - seen[-1][1] <= ctl['joint_state_timeout']:
            q, qd = seen[-1][2], seen[-1][3]
        sensors = links = None
        if reading is not None and t - reading[0] <= ctl['proximity_timeout']:
            sensors, links = reading[1], reading[2]
        dt = period if last_tick is None else min(max(t - last_tick, 0.25 * period), 4.0 * period)
        last_tick = t
        setpoint = run.follower.sample()
        out = run.controller.step(q, qd, setpoint, sensors, dt, links)
        run.follower.advance(out.task_scale * dt)
        statuses[out.status.name] = statuses.get(out.status.name, 0) + 1
        if setpoint is not None and q is not None:
            run.kin.update(q)
            errors.append((t, float(np.linalg.norm(run.kin.tcp_position() - setpoint.p))))
        if not out.placeholder:
            effort = run.inverse.effort(out.q_cmd, out.qd_cmd, out.qdd_cmd) if run.inverse is not None else None
            commands.append((cmd[1][i], t, DriveCommand(out.q_cmd, out.qd_cmd, out.qdd_cmd, effort)))
    return TimingReplay(peak, statuses, np.array(errors).reshape(-1, 2), np.array(velocities))
