"""``boom_planner``: the TCP planner as a node (thin wrapper of :mod:`boom_core.planning.planner`).

Inputs

* task: ``scenario`` parameter (``config/scenarios/<name>.yaml`` or a path, :mod:`boom_core.world.scenario`:
  ``start: {q}``, ``goal: {q}`` or ``{position, orientation}``); or ``/planner/goal``
  (``geometry_msgs/PoseStamped``, frame "world") with the start from the first ``/joint_states``
  (FK). A new goal is accepted only while the TCP is at rest (no trajectory, DONE or stopped).
* ``/planner/global_path`` (``nav_msgs/Path``): the initial band of the next task (default: the
  joint-space straight line when both configurations are known, else the straight TCP segment).
* ``/obstacles`` (``visualization_msgs/MarkerArray``, reliable, transient local, depth 1, like
  boom_teleop's publisher): applied with RViz semantics (:mod:`boom_ros.obstacle_msgs`), what queued
  since the last tick at once at the start of the tick (a burst costs one update per tick).

Outputs

* ``/tcp/trajectory`` (``trajectory_msgs/MultiDOFJointTrajectory``, transient local, depth 1,
  stamp = trajectory start time, :mod:`boom_ros.trajectory_msgs`), published when the planner
  makes a new one; the first starts at now + ``lead_time``;
* ``/planner/band`` (``nav_msgs/Path``, latched) and ``/visualization`` (band LINE_STRIP, ns
  ``planner_band``) when the band changed; ``/planner/status`` (``std_msgs/String``
  ``"<STATUS>: <reason>"``, transient local) on change; ``/diagnostics`` periodically.

A timer at ``rate`` calls :meth:`Planner.update` (continuous relaxation). Parameters: see
the node's schema ``boom_core/config/schemas/boom_planner.yaml`` and ``ros2 param describe``.

Plan time: the planner follows the controller's progress, not the wall clock. The controller
publishes its trajectory clock on ``/<wait_for_controller>/progress`` (sensor_msgs/TimeReference:
``time_ref`` = trajectory time at step time ``header.stamp``); the planner's time is that clock
advanced by the message's age (at most ``PROGRESS_EXTRAPOLATION``), wall time until the first
message. The controller's clock stops while it brakes and slows near obstacles, so this is where
the boom really is along the plan: the moving-obstacle conflict window, the start of a replanned
trajectory and the end of the motion are all judged on it. DONE is reported only once the controller
also reports TRAJECTORY_DONE (it has finished the trajectory and holds the goal pose); until then the
status stays OK ("finishing").
"""
from __future__ import annotations

import numpy as np
from boom_core.robot.kinematics import Kinematics, forward_tcp
from boom_core.robot.model import JOINT_NAMES, ModelError, load_model
from boom_core.world.obstacles import ObstacleError, ObstacleSet, Pose, with_estimated_velocities
from boom_core.planning.planner import (
    Planner,
    PlannerError,
    PlannerParams,
    PlanStatus,
    initial_band_from_joint_line,
)
from boom_core.planning.reachability import reach_radius
from boom_core.world.scenario import ScenarioError, load_scenario
from boom_ros.joint_msgs import JointMsgError, joint_state_from_msg, stamp_to_sec
from boom_ros.node_utils import (
    LATCHED_QOS,
    ConfigError,
    LatestInput,
    declare_parameters,
    diagnostic_array,
    input_node,
    run_node,
)
from boom_ros.marker_cdr import ADD, LINE_STRIP, MarkerArrayWriter
from boom_ros.obstacle_msgs import ObstacleMsgError, ObstacleQueue, apply_marker_array, coalesce_marker_arrays
from boom_ros.trajectory_msgs import FRAME_ID, TrajectoryMsgError, trajectory_bytes
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState, TimeReference
from std_msgs.msg import String
from trajectory_msgs.msg import MultiDOFJointTrajectory
from visualization_msgs.msg import MarkerArray

NODE_NAME = 'boom_planner'
LOG_THROTTLE = 2.0  # [s]
#: controller states in which it cannot follow a trajectory (no valid joint state or sensor data)
_NOT_READY = ('STALE_INPUT', 'INVALID_INPUT')
#: controller states in which it follows no trajectory of this planner's and holds the boom where it
#: stopped: HOLD (none, e.g. restarted), TRAJECTORY_DONE (finished), PATH_TOLERANCE_VIOLATED (it
#: stopped following one it could not track, latched until a setpoint within its tolerances)
_STOPPED = ('TRAJECTORY_DONE', 'HOLD', 'PATH_TOLERANCE_VIOLATED')
#: controller states that drop this planner's plan: plan again from the measured state
_PLAN_DROPPED = ('HOLD', 'PATH_TOLERANCE_VIOLATED')
#: PATH_TOLERANCE_VIOLATED stops of one task each answered with a plan from the measured state; one
#: more and the planner reports UNREACHABLE (a drive that does not follow, e.g. a stuck axis)
MAX_TOLERANCE_REPLANS = 3
#: [m/s] a measured TCP slower than this is at rest (a plan from the measured state starts there)
REST_SPEED = 0.005
#: [m] a TCP this close to the goal position stands at it (a finished trajectory ends within ~0.1 mm)
AT_GOAL = 0.005
#: largest age [s] by which a /<controller>/progress message is extrapolated (it comes at 50 Hz)
PROGRESS_EXTRAPOLATION = 0.1

#: the planner's own parameters among the node's (boom_core/config/schemas/boom_planner.yaml)
PLANNER_PARAMS = PlannerParams.names()


def pose_from_msg(msg: PoseStamped) -> Pose:
    """``PoseStamped`` in "world" -> :class:`Pose`; raises ObstacleError / ValueError naming the field."""
    if msg.header.frame_id not in ('', FRAME_ID):
        raise ValueError(f'header.frame_id: expected {FRAME_ID!r}, got {msg.header.frame_id!r}')
    p, o = msg.pose.position, msg.pose.orientation
    return Pose.from_orientation([p.x, p.y, p.z], [o.x, o.y, o.z, o.w])


def path_positions(msg: Path, reach: tuple[np.ndarray, float] | None = None) -> np.ndarray:
    """Positions (P,3) of a ``nav_msgs/Path`` (finite, P >= 2, and with ``reach`` = (centre, radius)
    of :func:`boom_core.planning.reachability.reach_radius` inside twice that sphere: a band through
    points no configuration comes near is not a path of this boom), else ValueError."""
    pts = np.array([[ps.pose.position.x, ps.pose.position.y, ps.pose.position.z] for ps in msg.poses])
    if pts.ndim != 2 or pts.shape[0] < 2 or not np.all(np.isfinite(pts)):
        raise ValueError(f'poses: expected >= 2 finite positions, got shape {pts.shape}')
    if reach is not None:
        far = np.linalg.norm(pts - reach[0], axis=1)
        if far.max() > 2.0 * reach[1]:
            k = int(np.argmax(far))
            raise ValueError(f'poses[{k}]: {far[k]:.3g} m from the boom base, beyond twice its reach '
                             f'({2.0 * reach[1]:.1f} m)')
    return pts


def resume_decision(controller_status: str | None, planned: bool, resuming: bool, tcp, goal,
                    at_rest: bool = True) -> str:
    """What a planner does about a trajectory it did not make (it was restarted mid-motion):

    * ``'normal'``: it has planned already, or the controller follows nothing (no status yet, HOLD):
      a fresh start, plan from the task's start;
    * ``'wait'``: the controller follows a trajectory of an earlier planner process (any other status
      before this one planned): let it finish (TRAJECTORY_DONE) or drop it (HOLD: a restarted
      controller; PATH_TOLERANCE_VIOLATED: it stopped following it) with the measured TCP known;
    * ``'done'``: it stopped (:data:`_STOPPED`) with the TCP position ``tcp`` within :data:`AT_GOAL` of ``goal``;
    * ``'plan'``: it stopped elsewhere: plan from the measured state.
    ``resuming``: a previous call said ``'wait'``, or the controller dropped this planner's plan;
    ``at_rest``: the measured TCP is at rest (a controller that stops braking is not there yet: a plan
    from where it brakes would start away from where it comes to rest)."""
    if planned or not (resuming or controller_status not in (None, 'HOLD')):
        return 'normal'
    if controller_status not in _STOPPED or tcp is None or not at_rest:
        return 'wait'
    if goal is not None and float(np.linalg.norm(np.asarray(tcp) - np.asarray(goal))) <= AT_GOAL:
        return 'done'
    return 'plan'


class PlannerNode(Node):
    """Timer-driven wrapper; all decisions are made in :class:`boom_core.planning.planner.Planner`."""

    def __init__(self):
        super().__init__(NODE_NAME)
        self.p = declare_parameters(self, NODE_NAME, on_change=self._on_param_change)
        try:
            self.model = load_model(self.p['robot_file'] or None)
            self.planner = Planner(self.model, self._planner_params())
        except (ModelError, PlannerError) as exc:
            raise ConfigError(str(exc)) from exc
        self._kin = Kinematics(self.model)     # one for every FK in this node (building one costs ms)
        self.obstacles = ObstacleSet()
        self._obstacles_time: float | None = None
        self.have_obstacles = False
        self.q_start = self.q_goal = None
        self.start_pose = self.goal_pose = None
        self.global_path = None
        self.task_set = False
        self.last = None            # last PlanUpdate
        self.last_status_text = ''
        self.last_band = None
        self.counts = {'trajectories': 0, 'refused': 0, 'ticks': 0,   # ticks: timer calls (its real rate)
                       'replans_from_measured': 0}
        self.allowed = None         # the scenario's allowed contacts (None: the default)
        if self.p['scenario']:
            self._load_scenario(self.p['scenario'])

        self.pub_traj = self.create_publisher(MultiDOFJointTrajectory, '/tcp/trajectory', LATCHED_QOS)
        self.pub_band = self.create_publisher(Path, '/planner/band', LATCHED_QOS)     # the last band is state
        self.pub_status = self.create_publisher(String, '/planner/status', LATCHED_QOS)
        self.pub_viz = self.create_publisher(MarkerArray, '/visualization', 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.obstacles_in = LatestInput(input_node(self), MarkerArray, '/obstacles', LATCHED_QOS)
        self.create_subscription(PoseStamped, '/planner/goal', self._on_goal, 10)
        self.create_subscription(Path, '/planner/global_path', self._on_path, 10)
        # the start comes from the first joint state without a scenario; with one, the measured state is
        # kept until the task is set (a restarted planner plans from it); the subscription ends then
        self.q_measured = self.qd_measured = None
        self._js_sub = self.create_subscription(JointState, '/joint_states', self._on_joint_states, 10)
        self.controller_status: str | None = None
        self._resuming = False      # restarted while a trajectory was active (_resume)
        self._tolerance_stops = 0   # PATH_TOLERANCE_VIOLATED stops of this task (replanned after each)
        self._given_up = ''         # the status once they exceed MAX_TOLERANCE_REPLANS (until a new goal)
        self.progress: tuple[float, float] | None = None   # (trajectory clock, its step time) [s]
        if self.p['wait_for_controller']:
            self._controller_status_topic = f'/{self.p["wait_for_controller"]}/status'
            # latched (the status before this node started) and deep enough that no transition between
            # two executor wake-ups is lost (HOLD -> OK -> PATH_TOLERANCE_VIOLATED each matter)
            self.create_subscription(String, self._controller_status_topic, self._on_controller_status,
                                     QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                                                durability=DurabilityPolicy.TRANSIENT_LOCAL))
            self.create_subscription(TimeReference, f'/{self.p["wait_for_controller"]}/progress',
                                     self._on_progress, 10)
        self.create_timer(1.0 / self.p['rate'], self._tick)
        self.create_timer(self.p['diagnostics_period'], self._publish_diagnostics)
        self._status_text('PLANNING: waiting for ' + ('obstacles' if self.start_pose else 'a start and a goal'))
        self.get_logger().info(f'planner ready at {self.p["rate"]:.0f} Hz'
                               + (f', scenario {self.p["scenario"]}' if self.p['scenario'] else ''))

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # -- configuration ---------------------------------------------------
    def _load_scenario(self, name: str) -> None:
        try:
            sc = load_scenario(name, self.model)
        except ScenarioError as exc:
            raise ConfigError(f'scenario: {exc}') from exc
        self.allowed = sc.allowed_contacts
        self.q_start = np.array(sc.q_start)
        self.start_pose = Pose(*forward_tcp(self.model, self.q_start, self._kin))
        if sc.q_goal is not None:
            self.q_goal = np.array(sc.q_goal)
            self.goal_pose = Pose(*forward_tcp(self.model, self.q_goal, self._kin))
        else:
            self.goal_pose = Pose.from_orientation(sc.goal_position, sc.goal_orientation)

    def _planner_params(self) -> PlannerParams:
        """The :class:`PlannerParams` of the current parameter values (TCP limits 0: the robot's)."""
        return PlannerParams.from_dict({k: self.p[k] for k in PLANNER_PARAMS}, self.model)

    def _on_param_change(self, changed: dict) -> None:
        """An accepted change (every check, e.g. safety_margin < d0, ran before it was set): the
        planner's parameters take effect at the next task, the node's where they are read."""
        if changed.keys() & set(PLANNER_PARAMS):
            self.get_logger().info(f'planner parameters changed: {changed} (applied to the next task)')

    # -- inputs ----------------------------------------------------------
    def _apply_obstacles(self) -> None:
        """The /obstacles arrays queued since the last tick, taken (no callback per message, no
        decoding in the executor) and applied at once (:func:`coalesce_marker_arrays`): a burst of
        1000 updates/s costs one update per tick; the topic's depth 1 (latched) bounds the queue."""
        raws = self.obstacles_in.take_all()
        if not raws:
            return
        queue = ObstacleQueue(len(raws))      # a complete set supersedes the arrays before it
        for raw in raws:
            queue.push(raw)
        msgs = []
        for msg in queue.take():
            if isinstance(msg, ObstacleMsgError):
                self._refuse(f'/obstacles: {msg}')
            else:
                msgs.append(msg)
        if not msgs:
            return
        msg = coalesce_marker_arrays(msgs)
        now = self._now()
        obstacles, errors = apply_marker_array(self.obstacles, msg)
        if self._obstacles_time is not None and now - self._obstacles_time > 1e-3:
            # obstacles published without a velocity: estimate it from successive messages, so
            # that the band's influence distance grows for moving ones (paper sec. 4)
            obstacles = with_estimated_velocities(self.obstacles, obstacles, now - self._obstacles_time,
                                                  only_missing=True)
        self.obstacles, self._obstacles_time = obstacles, now
        self.have_obstacles = True
        for err in errors:
            self._refuse(f'/obstacles: {err}')

    def _plan_time(self) -> float:
        """The controller's trajectory clock now [s] (module doc); wall time before its first report."""
        now = self._now()
        if self.progress is None:
            return now
        clock, stamp = self.progress
        return clock + min(max(now - stamp, 0.0), PROGRESS_EXTRAPOLATION)

    def _on_progress(self, msg: TimeReference) -> None:
        clock, stamp = stamp_to_sec(msg.time_ref), stamp_to_sec(msg.header.stamp)
        if np.isfinite(clock) and np.isfinite(stamp):
            self.progress = (clock, stamp)

    def _at_rest(self) -> bool:
        tr = self.planner.trajectory
        return tr is None or self._plan_time() >= tr.t0 + tr.duration

    def _on_goal(self, msg: PoseStamped) -> None:
        try:
            goal = pose_from_msg(msg)
        except (ValueError, ObstacleError) as exc:
            self._refuse(f'/planner/goal refused: {exc}')
            return
        if self.task_set and not self._given_up and not self._at_rest():
            self._refuse('/planner/goal refused: the TCP is moving (wait for DONE or BLOCKED at rest)')
            return
        if self._given_up:                  # the boom holds where it stopped, not at the plan's end
            self.start_pose, self.q_start, self.q_measured = None, None, None
            self._watch_joint_states()
        elif self.task_set and self.planner.trajectory is not None:
            tr = self.planner.trajectory
            s = tr.state_at(tr.t0 + tr.duration)
            self.start_pose, self.q_start = Pose(s.p, s.R), None
        self.goal_pose, self.q_goal, self.task_set = goal, None, False
        self._tolerance_stops, self._given_up = 0, ''

    def _on_path(self, msg: Path) -> None:
        try:
            self.global_path = path_positions(msg, reach_radius(self.model))
        except ValueError as exc:
            self._refuse(f'/planner/global_path refused: {exc}')
            return
        if self.task_set and self._at_rest():
            self.task_set = False                                  # re-plan along the new path

    def _on_joint_states(self, msg: JointState) -> None:
        try:
            sample = joint_state_from_msg(msg, JOINT_NAMES, require_velocity=False)
        except JointMsgError as exc:
            self._refuse(f'/joint_states refused: {exc}')
            return
        self.q_measured, self.qd_measured = sample.q, sample.qd
        if self.start_pose is None:
            self.q_start = sample.q
            self.start_pose = Pose(*forward_tcp(self.model, sample.q, self._kin))

    def _measured_speed(self) -> float:
        """TCP speed :math:`\\|J_{lin}(q)\\dot q\\|` [m/s] of the last joint state (0 without one, or
        without velocities)."""
        if self.q_measured is None or self.qd_measured is None:
            return 0.0
        self._kin.update(self.q_measured)
        return float(np.linalg.norm(self._kin.jacobian_tcp()[:3] @ self.qd_measured))

    def _watch_joint_states(self) -> None:
        """Subscribe /joint_states again (a plan from the measured state is due), unless subscribed."""
        if self._js_sub is None:
            self._js_sub = self.create_subscription(JointState, '/joint_states', self._on_joint_states, 10)

    def _end_joint_states(self) -> None:
        if self._js_sub is not None:            # the task is set: no more joint states needed
            self.destroy_subscription(self._js_sub)
            self._js_sub = None

    def _resume(self) -> bool:
        """:func:`resume_decision` applied; True while this planner waits or is done."""
        tcp = None if self.q_measured is None else forward_tcp(self.model, self.q_measured, self._kin)[0]
        goal = None if self.goal_pose is None else self.goal_pose.position
        speed = self._measured_speed()
        what = resume_decision(self.controller_status, self.task_set, self._resuming, tcp, goal,
                               speed <= REST_SPEED)
        self._resuming = what in ('wait', 'done')
        if what == 'wait':
            name = self.p['wait_for_controller']
            if tcp is None:
                self._status_text(f'PLANNING: waiting for {name} to finish or stop the active trajectory '
                                  'and for the measured state')
            else:
                self._status_text(f'PLANNING: waiting for {name} to finish or stop the active trajectory '
                                  f'and for the boom to come to rest (TCP moving at {speed:.3f} m/s)')
        elif what == 'done':
            self._end_joint_states()
            self._status_text('DONE: goal reached (by the trajectory active when this planner started)')
        elif what == 'plan':
            self.q_start = self.q_measured
            self.start_pose = Pose(*forward_tcp(self.model, self.q_measured, self._kin))
        return self._resuming

    def _on_controller_status(self, msg: String) -> None:
        if msg.data in _PLAN_DROPPED and self.controller_status != msg.data and self.task_set \
                and self.counts['trajectories'] and not self.last_status_text.startswith(('DONE', 'BLOCKED')):
            # HOLD = no trajectory: the controller was restarted and refused the plan it did not start
            # (max_start_offset); PATH_TOLERANCE_VIOLATED: it stopped following the plan and holds
            # where it stopped, its trajectory clock stopped. Either way the plan will never be
            # finished: plan again, from where the boom is (_resume)
            why = ('holds without a trajectory (restarted?)' if msg.data == 'HOLD'
                   else 'stopped following the trajectory (PATH_TOLERANCE_VIOLATED)')
            if msg.data == 'PATH_TOLERANCE_VIOLATED':
                self._tolerance_stops += 1
                if self._tolerance_stops > MAX_TOLERANCE_REPLANS:
                    # the drives do not follow plans from where the boom stands: a fault, not a plan to retry
                    self._given_up = (f'UNREACHABLE: the controller stopped following {self._tolerance_stops} plans '
                                      'in a row (PATH_TOLERANCE_VIOLATED): a drive does not follow its commands; '
                                      'the boom holds (a new goal plans again)')
                    self._status_text(self._given_up)
                    self.get_logger().error(self._given_up)
                    self.controller_status = msg.data
                    return
            self.counts['replans_from_measured'] += 1
            self.get_logger().warning(f'the controller {why}: replanning from the measured state')
            self.task_set = False
            self._resuming = True
            self.q_measured = None
            self._watch_joint_states()
        self.controller_status = msg.data

    def _controller_waiting(self) -> str | None:
        """Why the controller cannot follow a trajectory yet (None: it can): it does not subscribe
        /tcp/trajectory, it has not reported a status on /<name>/status yet, or its status says it has
        no valid joint state / sensor data. (DDS discovers a node's subscriptions and publishers
        separately, so "no status publisher seen" cannot mean "none exists".)"""
        name = self.p['wait_for_controller']
        if not any(info.node_name == name for info in self.get_subscriptions_info_by_topic('/tcp/trajectory')):
            return f'{name} to subscribe /tcp/trajectory'
        if self.controller_status is None:
            return f'the status of {name} on {self._controller_status_topic}'
        return f'{name} ({self.controller_status})' if self.controller_status in _NOT_READY else None

    def _refuse(self, text: str) -> None:
        self.counts['refused'] += 1
        self.get_logger().warn(text, throttle_duration_sec=LOG_THROTTLE)

    # -- loop ------------------------------------------------------------
    def _set_task(self) -> bool:
        if self.start_pose is None or self.goal_pose is None:
            return False
        try:
            if self.global_path is not None:
                nodes = self.global_path
            elif self.q_start is not None and self.q_goal is not None:
                nodes = initial_band_from_joint_line(self.model, self.q_start, self.q_goal,
                                                     self.p['joint_line_nodes'])
            else:
                nodes = np.vstack([self.start_pose.position, self.goal_pose.position])
            self.planner = Planner(self.model, self._planner_params(), allowed=self.allowed)
            self.planner.set_task(self.start_pose, self.goal_pose, nodes,
                                  seeds=[q for q in (self.q_start, self.q_goal) if q is not None])
        except (PlannerError, ValueError, OverflowError) as exc:   # e.g. a global path of 1e308 m
            self._status_text(f'PLANNING: task refused: {type(exc).__name__}: {exc}')
            self.goal_pose = None
            return False
        self.task_set = True
        self._end_joint_states()
        return True

    def _tick(self) -> None:
        self.counts['ticks'] += 1
        self._apply_obstacles()
        if self.p['wait_for_obstacles'] and not self.have_obstacles:
            return
        if self._given_up:
            return
        if self.p['wait_for_controller'] and not self.task_set:
            waiting = self._controller_waiting()
            if waiting is not None:
                self._status_text(f'PLANNING: waiting for {waiting}')
                return
        if self.p['wait_for_controller'] and self._resume():
            return
        if not self.task_set and not self._set_task():
            return
        t_now = self._plan_time()
        update = self.planner.update(t_now, self.obstacles)
        self.last = update
        if update.trajectory is not None:
            try:
                self.pub_traj.publish(trajectory_bytes(update.trajectory))
                self.counts['trajectories'] += 1
            except TrajectoryMsgError as exc:       # never publish a bad trajectory
                self.get_logger().error(f'trajectory not published: {exc}')
        self._publish_band(update.band_nodes)
        if update.status is PlanStatus.DONE and self.p['wait_for_controller'] \
                and self.controller_status != 'TRAJECTORY_DONE':
            self._status_text(f'OK: finishing: waiting for {self.p["wait_for_controller"]} to report '
                              f'TRAJECTORY_DONE (now {self.controller_status})')
            return
        self._status_text(f'{update.status.name}: {update.reason}')

    def _status_text(self, text: str) -> None:
        if text != self.last_status_text:
            self.last_status_text = text
            self.pub_status.publish(String(data=text))

    def _publish_band(self, nodes: np.ndarray) -> None:
        if self.last_band is not None and self.last_band.shape == nodes.shape \
                and np.array_equal(self.last_band, nodes):
            return
        self.last_band = np.array(nodes)
        stamp = self.get_clock().now().to_msg()
        path = Path()
        path.header.stamp, path.header.frame_id = stamp, FRAME_ID
        for r in nodes.tolist():
            ps = PoseStamped()
            ps.header = path.header
            ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = r
            ps.pose.orientation.w = 1.0
            path.poses.append(ps)
        self.pub_band.publish(path)
        band = MarkerArrayWriter(stamp, FRAME_ID)
        band.add('planner_band', 0, LINE_STRIP, ADD, scale=(0.05, 0.0, 0.0), colour=(0.1, 0.8, 0.2, 1.0),
                 points=nodes)
        self.pub_viz.publish(band.bytes())

    def _publish_diagnostics(self) -> None:
        u = self.last
        level = 'OK' if u is None or u.status in (PlanStatus.OK, PlanStatus.REPLANNED, PlanStatus.DONE,
                                                  PlanStatus.PLANNING) else 'WARN'
        values = dict(self.counts, obstacles=len(self.obstacles),
                      band_nodes=0 if u is None else len(u.band_nodes),
                      clearance='' if u is None else f'{u.clearance:.3f}')
        self.pub_diag.publish(diagnostic_array(self, level, self.last_status_text, values))


def main(args=None) -> int:
    """Console entry point: ``ros2 run boom_planner_node planner_node``."""
    return run_node(PlannerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
