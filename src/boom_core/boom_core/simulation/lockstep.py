"""Deterministic lockstep closed loop of the whole graph, without ROS.

Planner, proximity sensors, controller and drive run with exactly the
functions the nodes call, each at its node's rate, on one simulated clock
(no transport delay, no jitter): faster than real time, bit-for-bit
repeatable. Data flow per controller tick (``dt_c = 1 / controller_rate``):

1. the obstacle publisher's world: :func:`boom_core.world.scenario.obstacles_at` at
   ``obstacle_rate``;
2. ``/joint_states``: the drive state, sampled every ``1 / joint_state_rate``;
3. ``/proximity`` and ``/proximity/links``: :meth:`ProximityWorld.sensor_distances` of the sensor
   points and :meth:`ProximityWorld.link_distances` of the link capsules of the last joint state
   (the scenario's allowed contacts removed), every ``1 / proximity_rate``;
4. ``/tcp/trajectory``: :meth:`Planner.update` every ``1 / planner_rate``;
5. ``/drive/command``: :meth:`Controller.step` with the latest of each, the setpoint
   from :class:`~boom_core.planning.tcp_trajectory.PlanFollower` (switches at each trajectory's
   t0 on the controller's trajectory clock, which runs at ``task_scale``);
6. the drive integrates the command at its fixed 1 kHz step for ``dt_c``.

The result is a :class:`~boom_core.simulation.runlog.RunLog`, judged by
:mod:`boom_core.simulation.metrics` exactly like a recording of the node graph.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from boom_core.plant.base import DriveCommand, Fault, Plant
from boom_core.plant.registry import make_plant
from boom_core.config.checks import finite_number
from boom_core.config.schema import load_schema, node_values
from boom_core.control.controller import Controller
from boom_core.control.inverse_dynamics import InverseDynamics
from boom_core.control.params import ControllerParams
from boom_core.robot.kinematics import Kinematics
from boom_core.robot.model import BoomModel, Payload
from boom_core.geometry.orientation import quat_to_matrix
from boom_core.world.obstacles import Pose
from boom_core.planning.planner import Planner, PlannerParams, initial_band_from_joint_line
from boom_core.world.proximity import ProximityWorld
from boom_core.simulation.runlog import RunLog
from boom_core.world.scenario import Scenario, obstacles_at
from boom_core.planning.tcp_trajectory import PlanFollower


#: the params file of each simulated node in the config directory (as config/launch.yaml starts them)
PARAMS_FILES = {'boom_controller': 'boom_controller.yaml', 'boom_planner': 'boom_planner.yaml',
                'proximity_sensor_sim': 'proximity_sensor_sim.yaml', 'hydraulic_drive_sim': 'hydraulic_drive_sim.yaml',
                'obstacle_publisher': 'boom_teleop.yaml'}


@dataclass(frozen=True)
class SimConfig:
    """Rates [Hz] of the simulated nodes and the sensor range [m], read from the nodes' parameters
    (:meth:`from_nodes`): controller ``rate``, drive ``rate`` (joint states), proximity ``rate`` and
    ``sensing_range``, planner ``rate`` and ``joint_line_nodes``, controller ``switch_blend_time``
    [s] (its :class:`PlanFollower`), obstacle publisher ``rate`` (the
    world is re-sampled at it; the node itself publishes a moving obstacle at its ``timeline_rate``).
    ``log_rate``: the run log's state sampling (the simulation's own setting)."""

    controller_rate: float
    joint_state_rate: float
    proximity_rate: float
    planner_rate: float
    obstacle_rate: float
    sensing_range: float
    joint_line_nodes: int
    switch_blend_time: float
    log_rate: float = 50.0

    def __post_init__(self):
        for name in ('controller_rate', 'joint_state_rate', 'proximity_rate', 'planner_rate',
                     'obstacle_rate', 'sensing_range', 'switch_blend_time', 'log_rate'):
            finite_number(getattr(self, name), f'SimConfig.{name}', positive=True)

    @classmethod
    def from_nodes(cls, values: Mapping[str, Mapping] | None = None) -> SimConfig:
        """From ``{node: parameters}`` (a missing node or parameter: its schema default)."""
        values = values or {}

        def get(node, name):
            return values.get(node, {}).get(name, load_schema(node).default(name))
        return cls(controller_rate=float(get('boom_controller', 'rate')),
                   joint_state_rate=float(get('hydraulic_drive_sim', 'rate')),
                   proximity_rate=float(get('proximity_sensor_sim', 'rate')),
                   planner_rate=float(get('boom_planner', 'rate')),
                   obstacle_rate=float(get('obstacle_publisher', 'rate')),
                   sensing_range=float(get('proximity_sensor_sim', 'sensing_range')),
                   joint_line_nodes=int(get('boom_planner', 'joint_line_nodes')),
                   switch_blend_time=float(get('boom_controller', 'switch_blend_time')))


def _every(rate: float, base_rate: float) -> int:
    """Tick divider: run every ``n`` base ticks for ``rate`` (rounded, >= 1)."""
    return max(1, int(round(base_rate / rate)))


def goal_pose(model: BoomModel, scenario: Scenario, kin: Kinematics | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Goal TCP position and rotation: FK of ``goal.q`` or the given pose."""
    if scenario.q_goal is not None:
        kin = kin or Kinematics(model)
        kin.update(scenario.q_goal)
        return kin.tcp_position(), kin.tcp_rotation()
    return np.asarray(scenario.goal_position, float), quat_to_matrix(np.asarray(scenario.goal_orientation))


@dataclass
class SimResult:
    """The run log plus what the loop itself observed."""

    log: RunLog
    wall_time_s: float
    simulated_s: float
    controller_steps: int


@dataclass
class RunParts:
    """The simulated graph of one run before its first tick (:func:`start_run`): ``kin`` (a
    Kinematics for the loop's own FK), the ``controller``, the ``planner`` with its task set, the
    ``inverse`` dynamics feedforward (None: off), the ``proximity`` world, the plan ``follower``."""

    kin: Kinematics
    controller: Controller
    planner: Planner
    inverse: InverseDynamics | None
    proximity: ProximityWorld
    follower: PlanFollower


def start_run(model: BoomModel, scenario: Scenario, controller_params: ControllerParams,
              planner_params: PlannerParams, plant: Plant, config: SimConfig, payload: Payload | None = None,
              payload_estimate: Payload | None = None, inverse_dynamics: bool | None = None) -> RunParts:
    """The nodes of a run of ``scenario`` (arguments as :func:`run_scenario`): the planner's task from
    the start to the goal pose (the joint-line band when the goal is a configuration), ``plant`` given
    its payload and reset to the start."""
    kin = Kinematics(model)
    controller = Controller(model, controller_params)
    planner = Planner(model, planner_params, allowed=scenario.allowed_contacts)
    goal_p, goal_r = goal_pose(model, scenario, kin)
    kin.update(scenario.q_start)
    start_p, start_r = kin.tcp_position(), kin.tcp_rotation()
    if scenario.q_goal is not None:
        nodes = initial_band_from_joint_line(model, scenario.q_start, scenario.q_goal, config.joint_line_nodes)
    else:
        nodes = np.vstack((start_p, goal_p))
    planner.set_task(Pose(start_p, start_r), Pose(goal_p, goal_r), nodes,
                     seeds=[q for q in (scenario.q_start, scenario.q_goal) if q is not None])
    truth = payload or scenario.payload or model.payload
    plant.set_payload(truth)
    plant.reset(scenario.q_start)
    if inverse_dynamics is None:
        inverse_dynamics = load_schema('boom_controller').default('inverse_dynamics')
    inverse = InverseDynamics(model, payload_estimate or truth) if inverse_dynamics else None
    proximity = ProximityWorld(allowed=scenario.allowed_contacts, sensor_links=[s.link for s in model.sensors],
                               link_names=model.link_names)
    follower = PlanFollower(config.switch_blend_time, model.tcp_limits['acc'], model.tcp_limits['ang_acc'])
    return RunParts(kin, controller, planner, inverse, proximity, follower)


def run_scenario(model: BoomModel, scenario: Scenario, controller_params: ControllerParams,
                 planner_params: PlannerParams, plant: Plant,
                 config: SimConfig | None = None, duration: float | None = None,
                 progress: Callable[[float, str], None] | None = None,
                 faults: Sequence[tuple[float, Fault]] = (), payload: Payload | None = None,
                 payload_estimate: Payload | None = None, inverse_dynamics: bool | None = None) -> SimResult:
    """Run ``scenario`` in lockstep for ``duration`` [s] (default: the scenario's); ``config`` None:
    the rates of the nodes' schema defaults.

    ``plant`` is reset to the scenario's start; each ``(t, fault)`` of ``faults`` is injected into it
    at the first controller tick at or after ``t`` [s] (faults injected before the call stay).
    ``payload``: what the boom carries (default: the scenario's, else the description's);
    ``payload_estimate``: the controller's estimate of it (default: the same); ``inverse_dynamics``:
    send the feedforward forces of :class:`~boom_core.control.inverse_dynamics.InverseDynamics`
    (None: the controller's ``inverse_dynamics`` default).
    """
    config = SimConfig.from_nodes() if config is None else config
    duration = scenario.duration if duration is None else float(duration)
    rate = config.controller_rate
    dt = 1.0 / rate
    n_ticks = int(round(duration * rate))
    every_js = _every(config.joint_state_rate, rate)
    every_prox = _every(config.proximity_rate, rate)
    every_plan = _every(config.planner_rate, rate)
    every_obs = _every(config.obstacle_rate, rate)
    every_log = _every(config.log_rate, rate)

    run = start_run(model, scenario, controller_params, planner_params, plant, config, payload,
                    payload_estimate, inverse_dynamics)
    kin, controller, planner, inverse = run.kin, run.controller, run.planner, run.inverse
    proximity, follower = run.proximity, run.follower
    pending = sorted(faults, key=lambda item: item[0])
    state = plant.measure()
    log = RunLog(scenario=scenario.name)
    meas_q, meas_qd = np.array(state.q), np.array(state.qd)
    sensors = links = None
    setpoint = None
    world = None
    revision = None
    wall0 = time.perf_counter()
    for k in range(n_ticks):
        t = k * dt
        while pending and pending[0][0] <= t + 1e-12:
            plant.inject(pending.pop(0)[1])
        if k % every_obs == 0:
            world = obstacles_at(scenario, t)
            signature = world.pose_signature()
            if signature != revision:
                revision = signature
                log.add_obstacles(t, world)
                proximity.sync(world)
        if k % every_js == 0:
            meas_q, meas_qd = np.array(state.q), np.array(state.qd)
        if k % every_prox == 0:
            kin.update(meas_q)
            sensors = proximity.sensor_distances(kin.sensor_points(), config.sensing_range)
            links = proximity.link_distances(*kin.link_capsules(), config.sensing_range)
        if k % every_plan == 0:
            update = planner.update(t, world)
            if update.trajectory is not None:
                follower.push(update.trajectory, t)
                log.trajectories.append((t, update.trajectory))
            if update.band_nodes is not None:
                log.bands.append((t, np.array(update.band_nodes)))
            log.add_status(t, 'planner', f'{update.status.name}: {update.reason}')
        setpoint = follower.sample()
        out = controller.step(meas_q, meas_qd, setpoint, sensors, dt, links)
        follower.advance(out.task_scale * dt)
        if k % every_log == 0:
            log.add_state(t, meas_q, meas_qd)
            if setpoint is not None:
                log.add_setpoint(t, setpoint.p, setpoint.R)
        log.add_status(t, 'boom_controller', out.status.name)
        effort = inverse.effort(out.q_cmd, out.qd_cmd, out.qdd_cmd) if inverse is not None else None
        plant.advance(DriveCommand(out.q_cmd, out.qd_cmd, out.qdd_cmd, effort), dt)
        state = plant.measure()
        if k % every_log == 0 and state.effort is not None:
            log.add_drive(t, state.effort, state.pressures)
        if progress is not None and k % int(rate) == 0:
            progress(t, out.status.name)
    log.add_state(n_ticks * dt, np.array(state.q), np.array(state.qd))
    return SimResult(log=log, wall_time_s=time.perf_counter() - wall0, simulated_s=n_ticks * dt,
                     controller_steps=n_ticks)


def node_parameters(node_name: str, config_dir=None) -> dict:
    """Every parameter of ``node_name`` as the node runs with its params file of the config directory
    (:data:`PARAMS_FILES`): the schema defaults overlaid by the file, validated."""
    return node_values(node_name, PARAMS_FILES[node_name], config_dir)


def default_sim_setup(model: BoomModel, config_dir=None) -> dict:
    """Keyword arguments of :func:`run_scenario` from the nodes' own parameters (schema + params file).

    The simulation then runs the same parameters at the same rates as ``boom launch``.
    """
    values = {node: node_parameters(node, config_dir) for node in PARAMS_FILES}
    ctl, pln, drv = values['boom_controller'], values['boom_planner'], values['hydraulic_drive_sim']
    return dict(controller_params=ControllerParams.from_dict({k: ctl[k] for k in ControllerParams.names()}),
                planner_params=PlannerParams.from_dict({k: pln[k] for k in PlannerParams.names()}, model),
                plant=make_plant(drv['plant'], model, model.q_home), config=SimConfig.from_nodes(values),
                inverse_dynamics=ctl['inverse_dynamics'])
