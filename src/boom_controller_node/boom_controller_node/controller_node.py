"""``boom_controller``: the redundancy-resolved IK controller (paper eq. 3-4) as a node.

Thin wrapper of :class:`boom_core.control.controller.Controller` (all the math lives there):

* subscribes ``/joint_states`` (sensor_msgs/JointState), ``/proximity`` and ``/proximity/links``
  (sensor_msgs/PointCloud2, boom_ros.proximity_msgs: the sensors, the closest point of every link
  capsule), ``/tcp/trajectory`` (trajectory_msgs/MultiDOFJointTrajectory,
  boom_ros.trajectory_msgs) and ``/joy`` (sensor_msgs/Joy);
* a loop thread at ``rate`` (:class:`boom_ros.node_utils.FixedRateLoop`: absolute deadlines, SCHED_FIFO
  ``rt_priority`` where the OS allows it; the executor thread, which serves /tcp/trajectory, /joy,
  parameters and diagnostics, keeps normal scheduling) runs one control step and publishes
  ``/drive/command`` (trajectory_msgs/JointTrajectory, one point q, qd, qdd) once a valid joint state
  was received. /joint_states and /proximity are not callbacks: each step takes the newest message
  queued since the last one (:class:`boom_ros.node_utils.LatestInput`), so a step always uses the
  latest data and the node decodes each message at most once, without an executor wake-up;
* ``/boom_controller/progress`` (sensor_msgs/TimeReference at ``setpoint_rate``): ``time_ref`` the
  trajectory clock (the trajectory time the step sampled, docs/interfaces.md), ``header.stamp`` the
  step time, ``source`` the status name: how far along the plan the boom really is (the planner
  uses it for its conflict window and its DONE);
* ``/boom_controller/status`` (``~/status``: follows the node name; std_msgs/String, transient local:
  the ControlStatus name, on change
  and at ``viz_rate``), ``/boom_controller/setpoint`` (geometry_msgs/PoseStamped at
  ``setpoint_rate``: the TCP setpoint the step used, stamped with the step time, so that a
  recording shows what was tracked), ``/visualization`` (MarkerArray at ``viz_rate``),
  ``/diagnostics``.

Inputs and safety:

* joint states or proximity older than ``joint_state_timeout`` / ``proximity_timeout`` (node clock,
  time of reception) are missing: the core brakes within the limits and reports STALE_INPUT;
* a physically impossible joint state (positions outside the limits by more than a tolerance, a
  change no actuator can make since the last accepted one: :mod:`boom_ros.plausibility`) is dropped
  and counted (``joint_implausible``); the previous valid state keeps ageing, so a foreign publisher
  cannot make the boom move, and a lost real stream still ends in STALE_INPUT;
  a /proximity message with the STALE_STATE flag on any sensor counts as missing;
* a malformed or non-finite message is refused (logged, counted) and does not replace the last
  valid one, which keeps ageing: a foreign publisher's garbage interleaved with the real stream
  neither brakes nor moves the boom. When no valid message is fresh but refused ones are (the
  source itself sends garbage), the steps report INVALID_INPUT (brake), else STALE_INPUT; nothing
  non-finite is ever published (the core guarantees finite in-limit commands, joint_msgs refuses
  non-finite values);
* a trajectory received while none is active must start at the measured TCP (within
  ``max_start_offset``): a restarted controller does not follow the
  latched plan of its predecessor from its beginning (a jump back along the path), it holds and
  the planner replans from the measured state; one received before the first joint state waits for it;
* the trajectory is a plan, not a stream: it has no timeout. Before any trajectory the core holds
  the TCP pose (HOLD). :class:`boom_core.planning.tcp_trajectory.PlanFollower` keeps the trajectory clock
  (started at the first reception, advanced by ``task_scale * dt`` per step: the core's time
  scaling near obstacles / singularities) and switches to a new trajectory when that clock
  reaches its t0, where the planner made it continue the active one; past the end the final
  pose is held (TRAJECTORY_DONE);
* manual mode: while the deadman button is held (and /joy is fresh), the joystick twist replaces
  the trajectory (``Controller.step_velocity``); using the joystick discards the current trajectory,
  so that releasing the deadman holds the pose reached instead of jumping back to the plan.
"""
from __future__ import annotations

import gc
import math
from dataclasses import replace
import sys
import threading
import time

import numpy as np
from boom_core.control.controller import Controller
from boom_core.control.inverse_dynamics import InverseDynamics
from boom_core.control.params import ControllerConfigError, ControllerParams, feedforward_gain_warning
from boom_core.control.status import ControlStatus
from boom_core.geometry.tcp_state import TcpState
from boom_core.robot.model import ModelError, load_model
from boom_core.geometry.orientation import matrix_to_quat
from boom_core.planning.tcp_trajectory import PlanFollower, start_offset
from boom_core.robot.kinematics import Kinematics, forward_tcp
from boom_core.world.proximity import ProximityFlag
from boom_ros.joint_msgs import JointMsgError, command_bytes, joint_state_from_bytes, sec_to_stamp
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
from boom_ros.plausibility import JointPlausibility
from boom_ros.proximity_msgs import ProximityMsgError, proximity_from_bytes
from boom_ros.trajectory_msgs import TrajectoryMsgError, trajectory_from_bytes
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import JointState, Joy, PointCloud2, TimeReference
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory
from visualization_msgs.msg import MarkerArray

from boom_controller_node.conversions import joy_twist, visualization_markers

NODE_NAME = 'boom_controller'
LOG_THROTTLE = 1.0  # [s] between repeated warnings of one kind
_STALE_FLAG = int(ProximityFlag.STALE_STATE)

#: the control law's parameters among the node's (boom_core/config/schemas/boom_controller.yaml)
CONTROL_PARAMS = frozenset(ControllerParams.names())


def control_params(values: dict) -> ControllerParams:
    """The :class:`ControllerParams` of the node's parameter values."""
    return ControllerParams.from_dict({k: values[k] for k in CONTROL_PARAMS})


class ControllerNode(Node):
    """Runs :class:`boom_core.control.controller.Controller` on a timer (see module doc)."""

    def __init__(self):
        super().__init__(NODE_NAME)
        self.p = declare_parameters(self, NODE_NAME, on_change=self._on_params)
        try:
            self.model = load_model(self.p['robot_file'] or None)
            params = control_params(self.p)
        except (ModelError, ControllerConfigError) as exc:
            raise ConfigError(str(exc)) from exc
        self.ctrl = Controller(self.model, params)
        self._check_gains()
        self.inverse = InverseDynamics(self.model, payload_from_params(self.p, self.model))
        self.period = 1.0 / self.p['rate']
        self.ns = len(self.model.sensors)

        self.joint = None                   # (receive time, q, qd) of the last valid joint state
        self.prox = None                    # (receive time, ProximityReading) of the last valid /proximity
        self.links = None                   # (receive time, link capsule SensorDistances | None if stale)
        #: receive time of the last refused message per input ('joint', 'prox', 'links')
        self.refused_at: dict[str, float] = {}
        self.n_links = len(self.model.link_names)
        self.joy = None                     # (receive time, twist | None)
        lim = self.model.tcp_limits         # trajectories, the trajectory clock and its switch blends
        self.follower = PlanFollower(self.p['switch_blend_time'], lim['acc'], lim['ang_acc'])
        self._pending = None                # a trajectory received before any valid joint state
        self._offer_kin = Kinematics(self.model)   # _offer's FK (building one takes ms, with the lock held)
        self.setpoint = None                # TcpState of the last step
        self._setpoint_every = max(1, round(self.p['rate'] / self.p['setpoint_rate']))
        self._ticks_since_setpoint = self._setpoint_every
        self.last_tick = None
        self.status = None
        self.last_out = None
        self.counts = {'steps': 0, 'joint_refused': 0, 'joint_implausible': 0, 'proximity_refused': 0,
                       'trajectory_refused': 0, 'trajectories': 0}
        self.plausible = JointPlausibility.of(self.model)
        # the loop thread and the executor thread (trajectories, joystick, parameters) share the core
        # and the follower: one lock, held for a step and for each change from a callback
        self._lock = threading.Lock()
        self.last_problem = ''
        self._warned: dict[str, float] = {}

        self.pub_cmd = self.create_publisher(JointTrajectory, '/drive/command', 10)
        self.pub_status = self.create_publisher(String, '~/status', LATCHED_QOS)   # /<node name>/status
        self.pub_viz = self.create_publisher(MarkerArray, '/visualization', 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.inputs = input_node(self)
        self.js_in = LatestInput(self.inputs, JointState, '/joint_states', 10)
        self.prox_in = LatestInput(self.inputs, PointCloud2, '/proximity', 10)
        self.links_in = LatestInput(self.inputs, PointCloud2, '/proximity/links', 10)
        self.pub_setpoint = self.create_publisher(PoseStamped, '/boom_controller/setpoint', 10)
        self.pub_progress = self.create_publisher(TimeReference, '~/progress', 10)  # /<node name>/progress
        plan_qos = QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(MultiDOFJointTrajectory, '/tcp/trajectory', self._on_trajectory, plan_qos,
                                 raw=True)
        self.create_subscription(Joy, '/joy', self._on_joy, 10)
        self.loop = FixedRateLoop(self.period, self._tick, 'control_loop', self.p['rt_priority'],
                                  warn=self.get_logger().warning)
        self.loops = (self.loop,)             # started by run_node once the node is spun
        # markers and the status republish run in the slack right after a control tick,
        # never as an independent timer callback that could delay the next tick
        self._slow_every = max(1, round(self.p['rate'] / self.p['viz_rate']))
        self._ticks_since_slow = 0
        self.create_timer(self.p['diagnostics_period'], self._publish_diagnostics)
        self.get_logger().info(f'controller running at {self.p["rate"]:.0f} Hz, {self.ns} sensors')

    # ------------------------------------------------------------ parameters
    def _on_params(self, changed: dict) -> None:
        """An accepted change (checked before it was set, node_utils.declare_parameters): the control
        law's parameters and the payload estimate (inverse dynamics) take effect at the next step;
        the node's own parameters are read where they are used."""
        with self._lock:
            if changed.keys() & CONTROL_PARAMS:
                self.ctrl.set_params(control_params(self.p))
            if changed.keys() & {'kp', 'inverse_dynamics'}:
                self._check_gains()
            if {'payload_mass', 'payload_com'} & changed.keys():
                self.inverse.set_payload(payload_from_params(self.p, self.model))

    def _check_gains(self) -> None:
        text = feedforward_gain_warning(self.ctrl.params, self.p['inverse_dynamics'])
        if text is not None:
            self.get_logger().warning(text)

    # ------------------------------------------------------------ inputs

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _warn(self, kind: str, text: str) -> None:
        self.last_problem = text
        now = time.monotonic()
        if now - self._warned.get(kind, -math.inf) >= LOG_THROTTLE:
            self._warned[kind] = now
            self.get_logger().warning(text)

    def _on_joint_state(self, data: bytes, now: float) -> bool:
        try:
            sample = joint_state_from_bytes(data)
        except (JointMsgError, ValueError, TypeError) as exc:
            self.counts['joint_refused'] += 1
            self.refused_at['joint'] = now
            self._warn('joint', f'/joint_states refused: {exc}')
            return False
        why = self.plausible.check(now, sample.q, sample.qd)
        if why is not None:
            self.counts['joint_implausible'] += 1
            self._warn('joint_implausible', f'/joint_states dropped (physically impossible): {why}')
            return False
        self.joint = (now, sample.q, sample.qd)
        return True

    def _on_proximity(self, data: bytes, now: float) -> bool:
        try:
            self.prox = (now, proximity_from_bytes(data, self.ns))
            return True
        except (ProximityMsgError, ValueError, TypeError) as exc:
            self.counts['proximity_refused'] += 1
            self.refused_at['prox'] = now
            self._warn('proximity', f'/proximity refused: {exc}')
            return False

    def _on_links(self, data: bytes, now: float) -> bool:
        try:
            reading = proximity_from_bytes(data, self.n_links)
            self.links = (now, None if (reading.flags & _STALE_FLAG).any()
                          else replace(reading.sensor_distances(), points=reading.points))
            return True
        except (ProximityMsgError, ValueError, TypeError) as exc:
            self.counts['proximity_refused'] += 1
            self.refused_at['links'] = now
            self._warn('proximity_links', f'/proximity/links refused: {exc}')
            return False

    def _take_inputs(self, now: float) -> None:
        """The newest *valid* /joint_states, /proximity and /proximity/links queued since the last step:
        newest first, decoded until one is accepted (normally the newest: one decode; refused ones on
        the way are counted). Taking only the newest would let a foreign publisher's garbage, arriving
        after the real message within one period, hide it."""
        for inp, accept in ((self.js_in, self._on_joint_state), (self.prox_in, self._on_proximity),
                            (self.links_in, self._on_links)):
            for raw in reversed(inp.take_all()):
                if accept(raw, now):
                    break

    def _on_trajectory(self, data: bytes) -> None:
        try:
            traj = trajectory_from_bytes(data)
        except (TrajectoryMsgError, ValueError, TypeError) as exc:
            self.counts['trajectory_refused'] += 1
            self._warn('trajectory', f'/tcp/trajectory refused (previous plan kept): {exc}')
            return
        with self._lock:
            self._offer(traj)

    def _offer(self, traj) -> None:
        """Follow ``traj`` (lock held), unless none is active and it does not start at the measured TCP
        (``max_start_offset``); before the first valid joint state it waits for one (``_pending``).
        While the path tolerance monitor has stopped the task, a trajectory that starts at the measured
        TCP replaces the stopped one at once (the planner's plan from where the boom stopped; queued
        behind it, it would wait for a clock that stands still)."""
        stopped = self.ctrl.path_stopped and self.follower.active is not None
        if self.follower.active is None or stopped:
            joint = self.joint
            if joint is None:
                if not stopped:
                    self._pending = traj
                return
            offset = start_offset(traj, forward_tcp(self.model, joint[1], self._offer_kin)[0])
            if offset > self.p['max_start_offset']:
                self.counts['trajectory_refused'] += 1
                self._warn('trajectory', f'/tcp/trajectory refused (holding): it starts {offset:.3f} m from the '
                                         f'measured TCP (max_start_offset {self.p["max_start_offset"]} m)')
                return
        if stopped:
            self.follower.restart(traj)
        else:
            self.follower.push(traj, self._now())
        self.counts['trajectories'] += 1

    def _on_joy(self, msg: Joy) -> None:
        twist = joy_twist(msg.axes, msg.buttons, self.p['joy_axes'], self.p['deadman_button'],
                          self.p['joy_linear_scale'], self.p['joy_angular_scale'])
        self.joy = (self._now(), twist)

    # ------------------------------------------------------------ loop
    def _inputs(self, now: float):
        """(q, qd, sensors, links) as the core expects them: the last valid message of each input while
        fresh; when it is not but a refused one is (the source sends garbage), NaN / a non-reading
        object (the core reports INVALID_INPUT); else None (missing, STALE_INPUT).
        Once /proximity/links was received, a stale or missing one makes the sensors missing too
        (STALE_INPUT): the capsule protection is never silently off."""
        q = qd = sensors = links = None
        jt, pt = self.p['joint_state_timeout'], self.p['proximity_timeout']
        if self.joint is not None and now - self.joint[0] <= jt:
            _, q, qd = self.joint
        elif now - self.refused_at.get('joint', -math.inf) <= jt:
            q, qd = np.full(12, np.nan), np.zeros(12)
        if self.prox is not None and now - self.prox[0] <= pt:
            reading = self.prox[1]
            if not (reading.flags & _STALE_FLAG).any():
                sensors = reading.sensor_distances()
        elif now - self.refused_at.get('prox', -math.inf) <= pt:
            sensors = 'invalid'
        if self.links is not None and now - self.links[0] <= pt and self.links[1] is not None:
            links = self.links[1]
        elif now - self.refused_at.get('links', -math.inf) <= pt:
            links = 'invalid'
        elif self.links is not None:
            sensors = None
        return q, qd, sensors, links

    def _tick(self) -> None:
        with self._lock:
            self._step()

    def _step(self) -> None:
        now = self._now()
        self._take_inputs(now)
        if self._pending is not None and self.joint is not None:
            traj, self._pending = self._pending, None
            self._offer(traj)
        dt = self.period if self.last_tick is None else min(max(now - self.last_tick, 0.25 * self.period),
                                                             4.0 * self.period)
        self.last_tick = now
        q, qd, sensors, links = self._inputs(now)
        twist = None
        if self.joy is not None and now - self.joy[0] <= self.p['joy_timeout']:
            twist = self.joy[1]
        done = False
        self.setpoint = None
        clock = self.follower.clock         # the trajectory time this step samples
        if twist is not None:
            self.follower.clear()
            out = self.ctrl.step_velocity(q, qd, twist, sensors, dt, links)
        else:
            self.setpoint = self.follower.sample()
            if self.setpoint is not None:
                done = self.follower.done
            out = self.ctrl.step(q, qd, self.setpoint, sensors, dt, links)
            self.follower.advance(out.task_scale * dt)
        status = out.status
        if done and status is ControlStatus.OK:
            status = ControlStatus.TRAJECTORY_DONE
        self._ticks_since_setpoint += 1
        if self.setpoint is not None and self._ticks_since_setpoint >= self._setpoint_every:
            self._ticks_since_setpoint = 0
            self.pub_setpoint.publish(setpoint_msg(now, self.setpoint))
            self.pub_progress.publish(progress_msg(now, clock, status.value))
        self.counts['steps'] += 1
        self.last_out = out
        if not out.placeholder:
            effort = self.inverse.effort(out.q_cmd, out.qd_cmd, out.qdd_cmd) if self.p['inverse_dynamics'] else None
            self.pub_cmd.publish(command_bytes(now, out.q_cmd, out.qd_cmd, out.qdd_cmd, effort=effort))  # serialized
        if status is not self.status:
            self.status = status
            self.pub_status.publish(String(data=status.value))
            if status in (ControlStatus.PROTECTIVE_STOP, ControlStatus.PATH_TOLERANCE_VIOLATED):
                why = out.info.get('path_tolerance') or f'point {out.info.get("protective_stop")} in the stop zone'
                self._warn(status.value, f'{status.value}: {why}')
        self._ticks_since_slow += 1
        if self._ticks_since_slow >= self._slow_every:
            self._ticks_since_slow = 0
            self._publish_slow()

    def _publish_slow(self) -> None:
        if self.status is not None:
            self.pub_status.publish(String(data=self.status.value))
        stamp = self.get_clock().now().to_msg()
        sp_p = sp_r = pts = vec = ok = None
        if self.setpoint is not None:
            sp_p, sp_r = self.setpoint.p, self.setpoint.R
        if self.prox is not None:
            r = self.prox[1]
            pts, vec, ok = r.points, r.vector, (r.flags & int(ProximityFlag.NO_OBSTACLE_IN_RANGE)) == 0
        self.pub_viz.publish(visualization_markers(stamp, sp_p, sp_r, pts, vec, ok))

    def _publish_diagnostics(self) -> None:
        status = self.status.value if self.status else 'STARTING'
        level = 'OK' if status in ('OK', 'HOLD', 'TRAJECTORY_DONE') else (
            'ERROR' if status in ('HALT_FOR_COLLISION', 'PROTECTIVE_STOP', 'PATH_TOLERANCE_VIOLATED', 'INVALID_INPUT',
                                  'STARTING') else 'WARN')
        values = dict(self.counts)
        out = self.last_out
        if out is not None:
            values.update(min_distance=out.min_distance, task_scale=round(out.task_scale, 4),
                          sigma_min=round(out.info.get('sigma_min', float('nan')), 4),
                          pos_error=out.info.get('pos_error'),
                          reason=out.info.get('reason', '') or out.info.get('path_tolerance', ''),
                          protective_stop=out.info.get('protective_stop', ''))
        values.update(loop_overruns=self.loop.overruns, rt_priority=self.loop.rt_priority if self.loop.rt_active else 0,
                      trajectory_clock=f'{self.follower.clock:.3f}' if self.follower.clock is not None else 'none',
                      plan_switches=self.follower.switches, plan_switches_blended=self.follower.blended,
                      plan_switch_largest_offset=round(self.follower.largest_offset, 4),
                      plan_switch_largest_lateness=round(self.follower.largest_lateness, 4))
        if self.joint is not None:   # the measured state (viewers, the demo monitor)
            values['q'] = ' '.join(f'{v:.5f}' for v in self.joint[1])
        values['last_problem'] = self.last_problem
        self.pub_diag.publish(diagnostic_array(self, level, status, values))


def setpoint_msg(t: float, sp: TcpState) -> PoseStamped:
    """The setpoint pose as a PoseStamped in "world", stamped ``t`` [s]."""
    msg = PoseStamped()
    msg.header.frame_id = 'world'
    msg.header.stamp = sec_to_stamp(t)
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in sp.p)
    x, y, z, w = (float(v) for v in matrix_to_quat(sp.R))
    msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z, msg.pose.orientation.w = x, y, z, w
    return msg


def progress_msg(t: float, clock: float, status: str) -> TimeReference:
    """``/boom_controller/progress``: trajectory clock ``clock`` [s] (``time_ref``) at step time ``t`` [s]
    (``header.stamp``), ``source`` = the status name."""
    msg = TimeReference()
    msg.header.frame_id = 'world'
    msg.header.stamp = sec_to_stamp(t)
    msg.time_ref = sec_to_stamp(max(0.0, clock))
    msg.source = status
    return msg


def _frozen_node() -> ControllerNode:
    """The node, then ``gc.freeze()``: everything built so far (modules, model, pinocchio data,
    messages) lives for the whole run, and a full collection of that heap takes ~20 ms, ten
    periods at 500 Hz; frozen, a collection scans only what the loop itself allocates."""
    node = ControllerNode()
    gc.freeze()
    return node


def main(args=None) -> int:
    return run_node(_frozen_node, args)


if __name__ == '__main__':
    sys.exit(main())
