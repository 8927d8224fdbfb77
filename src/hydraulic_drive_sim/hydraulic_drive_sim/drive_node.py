"""``hydraulic_drive_sim``: the 12 simulated electro-hydraulic drives as a node.

Thin wrapper of a :class:`boom_core.plant.base.Plant` (all the dynamics live there; the model is
chosen by the ``plant`` parameter from :data:`boom_core.plant.registry.PLANT_KINDS`):

* takes ``/drive/command`` (``trajectory_msgs/JointTrajectory``, one point
  q, qd, qdd at ``header.stamp``, docs/interfaces.md) at each tick: the newest command queued since
  the last tick (:class:`boom_ros.node_utils.LatestInput`, no executor wake-up per command).
  Malformed commands (names, lengths, NaN/inf) are **refused**: the valves close at once (HOLD) and
  the reason goes to the log (throttled) and ``/diagnostics``. Physically impossible ones
  (:mod:`boom_ros.plausibility`: set points outside the limits by more than its tolerance, faster
  than 2x the velocity limit, or farther from the last accepted command than the actuators can move
  in the time since; a stamp in the future) are **dropped** (counted ``commands_implausible``, WARN):
  the last accepted command goes on ageing. Set points outside the limits within the tolerance are
  **clamped** to the end stops (feedforward zeroed on those actuators) and reported (WARN);
* the command is a trajectory point, not a set point
  (:func:`boom_core.plant.base.extrapolate_command`): each tick drives the plant with the last
  command extrapolated to the middle of the integrated interval, q + qd tau + qdd tau^2 / 2 and
  qd + qdd tau, tau = that time minus the command's stamp, for tau <= ``extrapolation_horizon``; a
  late command (a busy controller) is thus followed on its path instead of stopping the boom and
  jumping when the next arrives. Past the horizon the valves close and the actuators brake and hold (LATE), past
  ``command_timeout`` the state is TIMEOUT;
* a loop thread at ``rate`` (:class:`boom_ros.node_utils.FixedRateLoop`, SCHED_FIFO ``rt_priority``
  where the OS allows it) advances the model to the node clock in fixed
  ``integration_step`` sub-steps (config/drives.yaml, 1 kHz) and publishes
  ``/joint_states`` (stamp = node-clock time of the simulated state);
* ``~/status`` (``std_msgs/String``, transient local): RUNNING (valid command
  not older than ``extrapolation_horizon``), HOLD (no valid command yet / since a refusal or a
  resume), LATE (older than the horizon: braking, holding), TIMEOUT (last command older than
  ``command_timeout``), STOPPED (``~/stop``
  until ``~/resume``; commands are validated but not applied while stopped,
  after a resume the drives wait for the next command). In every state but RUNNING the valves close with the
  spool dynamics and the actuators hold position;
* ``/diagnostics`` every ``diagnostics_period`` s;
* ``state_file`` (optional, :mod:`boom_core.plant.persist`): the simulated state is kept in this file
  at every step; a drive (re)started within ``state_max_age`` s of the last save starts the boom
  there instead of at the scenario start (a respawned drive: the physical boom stays where it was).
"""
from __future__ import annotations

import enum
import math
import sys
import threading
import time

import numpy as np
from boom_core.plant.persist import StateFile, resume_state
from boom_core.plant.base import CommandStatus, DriveCommand, PlantError, check_command, extrapolate_command
from boom_core.plant.registry import make_plant
from boom_core.robot.model import JOINT_NAMES, ModelError, load_model
from boom_core.world.scenario import ScenarioError, load_scenario
from boom_ros.joint_msgs import JointMsgError, command_from_bytes, joint_state_bytes
from boom_ros.node_utils import (
    LATCHED_QOS,
    ConfigError,
    FixedRateLoop,
    LatestInput,
    declare_parameters,
    diagnostic_array,
    input_node,
    payload_from_params,
    run_node,
)
from boom_ros.plausibility import POSITION_TOLERANCE, JointPlausibility
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

NODE_NAME = 'hydraulic_drive_sim'
LOG_THROTTLE = 1.0  # [s] between repeated warnings of one kind

def pressures_to_msg(pressures) -> Float64MultiArray:
    """Chamber pressures (12, 2) [Pa] as a ``Float64MultiArray``, dims ``actuator`` (12, eq. 1 order)
    x ``chamber`` (2: A, B), row-major (docs/interfaces.md)."""
    arr = np.asarray(pressures, dtype=float)
    msg = Float64MultiArray()
    n, k = arr.shape
    msg.layout.dim = [MultiArrayDimension(label='actuator', size=n, stride=n * k),
                      MultiArrayDimension(label='chamber', size=k, stride=k)]
    msg.data = arr.reshape(-1).tolist()
    return msg


class DriveMode(enum.Enum):
    """What the drives do; published on ``~/status``."""

    RUNNING = 'RUNNING'
    HOLD = 'HOLD'
    LATE = 'LATE'
    TIMEOUT = 'TIMEOUT'
    STOPPED = 'STOPPED'


def drive_mode(stopped: bool, has_command: bool, command_age: float, timeout: float,
               horizon: float = math.inf) -> DriveMode:
    """STOPPED > HOLD (no valid command) > TIMEOUT (age > timeout > 0) > LATE (age > horizon) > RUNNING."""
    if stopped:
        return DriveMode.STOPPED
    if not has_command:
        return DriveMode.HOLD
    if timeout > 0.0 and command_age > timeout:
        return DriveMode.TIMEOUT
    if command_age > horizon:
        return DriveMode.LATE
    return DriveMode.RUNNING


def scenario_initial_q(path: str, model) -> np.ndarray:
    """The start configuration ``start.q`` of a scenario (boom_core.world.scenario); ConfigError otherwise."""
    try:
        return np.array(load_scenario(path, model).q_start)
    except ScenarioError as exc:
        raise ConfigError(f'scenario_file {path!r}: {exc}') from exc


class DriveNode(Node):
    """Integrates the drive model on a timer and publishes the joint states."""

    def __init__(self):
        super().__init__(NODE_NAME)
        self.p = declare_parameters(self, NODE_NAME, on_change=self._on_params)
        try:
            self.model = load_model(self.p['robot_file'] or None)
        except ModelError as exc:
            raise ConfigError(str(exc)) from exc
        if self.p['scenario_file']:
            q0 = scenario_initial_q(self.p['scenario_file'], self.model)
        else:                                   # empty: the robot's home
            q0 = self.p['initial_positions'] or self.model.q_home
        self.state_file = None
        if self.p['state_file']:              # a restarted drive: the boom is where it was
            q_saved, why = resume_state(self.p['state_file'], time.time(), self.p['state_max_age'],
                                        self.model.q_min, self.model.q_max, POSITION_TOLERANCE)
            self.get_logger().info(('resuming the saved state: ' if q_saved is not None
                                    else 'not resuming a saved state: ') + why)
            q0 = q0 if q_saved is None else q_saved
            self.state_file = StateFile(self.p['state_file'])
        try:
            self.plant = make_plant(self.p['plant'], self.model, q0, self.p['drives_file'] or None)
        except (ModelError, PlantError) as exc:  # DriveConfigError is a ModelError
            raise ConfigError(str(exc)) from exc
        self.plant.set_payload(payload_from_params(self.p, self.model))
        self.plant.reset(q0)
        self.state = self.plant.measure()
        self.t_anchor = self._now()          # node-clock time of state.t = 0 [s]
        self._published_t: float | None = None  # state.t of the last /joint_states
        self.command: DriveCommand | None = None
        self.command_time = -math.inf          # stamp of the command [s, node clock]
        self.plausible = JointPlausibility.of(self.model)
        self.plausible.reset(self.t_anchor, self.state.q)
        self._lock = threading.Lock()          # the loop thread and the stop / resume services
        self.stopped = False
        self.mode = DriveMode.HOLD
        self.counts = {'accepted': 0, 'refused': 0, 'implausible': 0, 'clamped': 0, 'overruns': 0,
                       'extrapolated': 0}
        self.last_problem = ''

        self.pub_js = self.create_publisher(JointState, '/joint_states', 10)
        self.pub_pressures = self.create_publisher(Float64MultiArray, '/drive/pressures', 10)
        self.pub_status = self.create_publisher(
            String, '~/status', LATCHED_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.inputs = input_node(self)
        self.cmd_in = LatestInput(self.inputs, JointTrajectory, '/drive/command', 10)
        self.create_service(Trigger, '~/stop', self._on_stop)
        self.create_service(Trigger, '~/resume', self._on_resume)
        self.loop = FixedRateLoop(1.0 / self.p['rate'], self._tick, 'drive_loop', self.p['rt_priority'],
                                  warn=self.get_logger().warning)
        self.loops = (self.loop,)              # started by run_node once the node is spun
        self.create_timer(self.p['diagnostics_period'], self._publish_diagnostics)
        self._publish_status()
        self.get_logger().info(
            f'drives ready: {len(JOINT_NAMES)} actuators, {self.plant.kind} plant, integration '
            f'{1.0 / self.plant.dt:.0f} Hz, '
            f'publishing at {self.p["rate"]:.0f} Hz, command timeout {self.p["command_timeout"]} s')

    def _on_params(self, changed: dict) -> None:
        """An accepted change (checked before it was set): a payload picked up or dropped changes the
        truth (the boom keeps its state); the other parameters are read where they are used."""
        if {'payload_mass', 'payload_com'} & changed.keys():
            self.plant.set_payload(payload_from_params(self.p, self.model))

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # -- inputs ----------------------------------------------------------
    def _on_command(self, data: bytes, now: float) -> None:
        try:
            sample = command_from_bytes(data)
        except JointMsgError as exc:
            self.command = None               # refuse: valves close now
            self._problem('refused', f'command refused: {exc}')
            return
        command = DriveCommand(q=sample.q, qd=sample.qd, qdd=sample.qdd, effort=sample.effort)
        m = self.model
        why = ('header.stamp: in the future by '
               f'{sample.stamp - now:.3f} s' if sample.stamp > now + max(self.p['extrapolation_horizon'], 0.01)
               else self.plausible.check(now, sample.q, sample.qd))
        if why is not None:                   # dropped: the last accepted command goes on ageing
            self._problem('implausible', f'command dropped (physically impossible): {why}')
            return
        if check_command(command, m.q_min, m.q_max) is CommandStatus.CLAMPED:
            over = [n for n, v, lo, hi in zip(JOINT_NAMES, sample.q, m.q_min, m.q_max) if not lo <= v <= hi]
            self._problem('clamped', f'command positions clamped to the limits: {over}')
        if self.stopped:
            return                            # validated, not applied while STOPPED
        self.counts['accepted'] += 1
        self.command = command
        self.command_time = sample.stamp

    def _problem(self, kind: str, text: str) -> None:
        self.counts[kind] += 1
        self.last_problem = text
        self.get_logger().warn(text, throttle_duration_sec=LOG_THROTTLE)

    def _on_stop(self, _request, response):
        with self._lock:
            self.stopped = True
            self.command = None
            self._step()
        response.success, response.message = True, 'stopped: valves closed, holding position'
        return response

    def _on_resume(self, _request, response):
        with self._lock:
            was = self.stopped
            self.stopped = False
            if was:
                self.command = None
            self._step()
        response.success = True
        response.message = 'resumed: holding until a fresh command' if was else 'was not stopped'
        return response

    # -- loop ------------------------------------------------------------
    def _tick(self) -> None:
        with self._lock:
            self._step()

    def _step(self) -> None:
        now = self._now()
        raw = self.cmd_in.take()
        if raw is not None:
            self._on_command(raw, now)
        horizon = self.p['extrapolation_horizon']
        mode = drive_mode(self.stopped, self.command is not None, now - self.command_time,
                          self.p['command_timeout'], horizon)
        lag = (now - self.t_anchor) - self.state.t
        if lag > self.p['max_catch_up']:
            self.t_anchor += lag - self.p['max_catch_up']
            self.counts['overruns'] += 1
            lag = self.p['max_catch_up']
        command = None
        if mode is DriveMode.RUNNING:
            # the command's trajectory point at the middle of the interval about to be integrated
            tau = min(self.t_anchor + self.state.t + 0.5 * lag - self.command_time, horizon)
            command = extrapolate_command(self.command, tau, self.model.q_min, self.model.q_max,
                                          self.model.qd_max)
            self.counts['extrapolated'] += tau > 0.0
        advanced = self.plant.advance(command, lag)
        if advanced > 0.0:
            state = self.plant.measure()
            if state.is_finite():
                self.state = state
                if self.state_file is not None:
                    self.state_file.save(time.time(), self.state.q)
            else:                             # never a NaN on the graph: the last finite state stays
                advanced = 0.0
                self.last_problem = f'plant state not finite at {state.t:.3f} s simulated: not published'
                self.get_logger().error(self.last_problem, throttle_duration_sec=LOG_THROTTLE)
        if advanced > 0.0 or self._published_t is None:
            # a tick that came early integrates no whole 1 kHz step: nothing new to publish
            self._published_t = self.state.t
            self.pub_js.publish(joint_state_bytes(self.t_anchor + self.state.t, self.state.q, self.state.qd,
                                                  effort=self.state.effort))
            if self.state.pressures is not None:
                self.pub_pressures.publish(pressures_to_msg(self.state.pressures))
        if mode is not self.mode:
            self.get_logger().info(f'drive state {self.mode.value} -> {mode.value}')
            self.mode = mode
            self._publish_status()

    def _publish_status(self) -> None:
        self.pub_status.publish(String(data=self.mode.value))

    def _publish_diagnostics(self) -> None:
        level = 'OK' if self.mode in (DriveMode.RUNNING, DriveMode.HOLD) else 'WARN'
        if self.last_problem:
            level = 'WARN'
        values = {'state': self.mode.value, 'sim_time': f'{self.state.t:.3f}',
                  **{f'commands_{k}' if k not in ('overruns', 'extrapolated') else k: v
                     for k, v in self.counts.items()},
                  'loop_overruns': self.loop.overruns,
                  'rt_priority': self.loop.rt_priority if self.loop.rt_active else 0,
                  'last_problem': self.last_problem or 'none'}
        message = self.mode.value + (f'; {self.last_problem}' if self.last_problem else '')
        self.pub_diag.publish(diagnostic_array(self, level, message, values))
        self.last_problem = ''
        self._publish_status()

    def on_shutdown(self) -> None:
        """Log the final state (the model simply stops being integrated)."""
        self.get_logger().info(f'shutting down in {self.mode.value} after {self.state.t:.3f} s simulated')


def main(args=None) -> int:
    return run_node(DriveNode, args)


if __name__ == '__main__':
    sys.exit(main())
