"""``proximity_sensor_sim``: simulated proximity sensors on the boom as a node.

Thin wrapper: kinematics (:class:`boom_core.robot.kinematics.Kinematics`), distances
(:class:`boom_core.world.proximity.ProximityWorld`), imperfections
(:mod:`proximity_sensor_sim.sensor_faults`), wire format (:mod:`boom_ros.proximity_msgs`).

* takes the newest ``/joint_states`` at each update (:class:`boom_ros.node_utils.LatestInput`: no
  callback per message, only the newest is decoded; malformed messages are refused, counted, logged
  throttled; physically impossible ones, :mod:`boom_ros.plausibility`, are dropped and counted) and
  subscribes ``/obstacles`` (MarkerArray, reliable + transient-local depth 1 like
  the obstacle publisher, so a late joiner gets the current world; markers are applied
  in order with RViz semantics by :func:`boom_ros.obstacle_msgs.apply_marker_array`,
  the publisher's arrays start with DELETEALL; an invalid marker is rejected with a
  warning naming its ns and id and the rest of the array is applied);
* publishes ``/proximity`` (PointCloud2, one point per sensor) at ``rate``, computed
  from the latest joint state (``header.stamp`` = its stamp), and at once when ``/obstacles``
  changes an obstacle (an obstacle that appears reaches the controller without waiting for the next
  period; /proximity/links is computed after /proximity is out). The executor thread's /obstacles
  callback queues the serialized array undecoded (:class:`boom_ros.obstacle_msgs.ObstacleQueue`, at
  most ``OBSTACLE_QUEUE``) and wakes the loop, whose extra update decodes from the last complete set
  (DELETEALL first; read directly, rclpy for any other layout; a malformed array is refused and
  counted) and publishes if an obstacle changed (an array that changes nothing, e.g. the same set
  republished, costs no update; the same complete set again, stamps aside, is not even applied:
  :func:`boom_ros.obstacle_msgs.complete_set_key`). The extra updates are budgeted
  (:class:`boom_ros.node_utils.WakeBudget`, ``WAKE_BURST`` at once, then ``WAKE_RATE`` per second):
  a burst of changes costs at most ``WAKE_BURST + WAKE_RATE * T`` extra updates in T s at the loop's
  priority, its last change goes out within ``1 / WAKE_RATE`` s or at the next period. Before the
  first valid
  joint state nothing is published. When the last one was *received* more than
  ``joint_state_timeout`` s ago, every point is published stale: last known sensor
  point, zero vector, ``distance = sensing_range``, ``flags = 1 | 4`` -- distances of an
  old configuration are never published;
* the updates run in a loop thread at ``rate`` (:class:`boom_ros.node_utils.FixedRateLoop`, SCHED_FIFO
  ``rt_priority`` where the OS allows it: the distances are an input of the control loop), the
  /obstacles changes too (in the normal-priority executor thread a change took 6 ms of wall time for
  2 ms of CPU on the loaded 2 cores; taking every array at real-time priority instead starved fault
  12's sender and the planner: only the budgeted updates run there);
* publishes ``/proximity/links`` with every ``/proximity``: the same PointCloud2 format, one point per
  link capsule (``id`` = the link index of the robot description): the closest point on the
  capsule axis to the obstacles that count for that link, its signed distance (capsule clearance =
  distance - link radius) and vector (:meth:`boom_core.world.proximity.ProximityWorld.link_distances`);
  stale like ``/proximity``; the controller's capsule protection and protective stop read it;
* allowed contacts (:mod:`boom_core.world.allowed_contacts`: the turret on the ground, plus the
  ``allowed_contacts`` parameter, "link:group, ...", plus those of the ``scenario_file`` parameter's
  scenario): a sensor or capsule ignores the obstacle groups
  its link may touch;
* ``/visualization`` (MarkerArray: sensor points, distance arrows) at ``visualization_rate``;
* ``/diagnostics`` at ``diagnostics_rate``: obstacle count, min distance, stale flag,
  rejected markers / joint states.
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np
from boom_core.robot.kinematics import Kinematics
from boom_core.robot.model import ModelError, load_model
from boom_core.world.allowed_contacts import allowed_contacts_from_config
from boom_core.world.scenario import ScenarioError, load_scenario
from boom_core.world.distances import pack_obstacles, same_obstacles
from boom_core.world.obstacles import ObstacleError, ObstacleSet
from boom_core.world.proximity import ProximityFlag, ProximityWorld
from boom_ros.joint_msgs import JointMsgError, joint_state_from_bytes, sec_to_stamp
from boom_ros.node_utils import (
    LATCHED_QOS,
    ConfigError,
    FixedRateLoop,
    LatestInput,
    WakeBudget,
    declare_parameters,
    diagnostic_array,
    input_node,
    run_node,
)
from boom_ros.plausibility import JointPlausibility
from boom_ros.obstacle_msgs import ObstacleMsgError, ObstacleQueue, apply_marker_array, complete_set_key
from boom_ros.proximity_msgs import ProximityMsgError, proximity_bytes
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from sensor_msgs.msg import JointState, PointCloud2
from visualization_msgs.msg import MarkerArray

from proximity_sensor_sim.markers import proximity_markers
from proximity_sensor_sim.sensor_faults import (
    FaultConfig,
    FaultConfigError,
    SensorFaults,
    parse_sensor_list,
    stale_reading,
)

NODE_NAME = 'proximity_sensor_sim'


def parse_allowed_contacts(text: str, link_names):
    """The default allowed contacts plus ``"link:group, link:group"`` (the ``allowed_contacts``
    parameter); :class:`ObstacleError` naming a bad entry or an unknown link."""
    entries = []
    for item in (t.strip() for t in text.split(',')):
        if not item:
            continue
        link, sep, group = item.partition(':')
        if not sep or not link.strip():
            raise ObstacleError(f'allowed_contacts: expected "link:group", got {item!r}')
        entries.append({'link': link.strip(), 'group': group.strip()})
    return allowed_contacts_from_config(entries, link_names)
LOG_THROTTLE = 1.0  # [s] between repeated warnings of one kind
#: the budget of the extra updates for /obstacles changes (module docstring): ``WAKE_BURST`` at once,
#: then ``WAKE_RATE`` [1/s]; at ~2.4 ms of CPU each, a burst costs the loop's priority <= 5 % of a core
#: beyond the periodic updates (a gap of 5 ms allowed 200 extra updates/s: at real-time priority they
#: starved fault 12's sender and the planner)
WAKE_BURST = 5
WAKE_RATE = 20.0
#: /obstacles arrays kept between two updates (the oldest dropped beyond; counted unless a later
#: complete set supersedes it): 64 ms of a 1000/s burst
OBSTACLE_QUEUE = 64

class ProximitySensorSim(Node):
    """See the module docstring."""

    def __init__(self):
        super().__init__(NODE_NAME)
        self.p = declare_parameters(self, NODE_NAME, check=self._check_params, on_change=self._on_params)
        try:
            self.model = load_model(self.p['robot_file'] or None)
        except (OSError, ModelError) as exc:
            raise ConfigError(f'robot_file {self.p["robot_file"]!r}: {exc}') from exc
        self.kin = Kinematics(self.model)
        self.ns = len(self.model.sensor_names)
        try:
            self.faults = SensorFaults(self._fault_config(self.p), self.p['seed'])
        except FaultConfigError as exc:
            raise ConfigError(str(exc)) from exc
        try:
            allowed = parse_allowed_contacts(self.p['allowed_contacts'], self.model.link_names)
            if self.p['scenario_file']:
                allowed = allowed.with_pairs(load_scenario(self.p['scenario_file'], self.model).allowed_contacts.pairs)
        except (ObstacleError, ScenarioError) as exc:
            raise ConfigError(str(exc)) from exc
        self.n_links = len(self.model.link_names)
        self.world = ProximityWorld(allowed=allowed, sensor_links=[s.link for s in self.model.sensors],
                                    link_names=self.model.link_names)
        self.link_points = None        # (n_links,3) closest capsule axis points of the latest configuration
        self.link_truth = None
        self.obstacles = ObstacleSet()
        self.obstacle_rev = 0
        self._packed = pack_obstacles(self.obstacles)   # of the obstacles the distances are computed for
        self.obstacles_unchanged = 0   # /obstacles arrays that changed no obstacle (no update)
        self._obstacle_queue = ObstacleQueue(OBSTACLE_QUEUE)
        self._applied_key = (None, ())   # complete_set_key of the last applied array (None: incremental), its rejections
        self.rejected_last: list[str] = []
        self.rejected_total = 0
        self.js_errors = 0
        self.js_implausible = 0
        self.plausible = JointPlausibility.of(self.model)
        self.js_seq = 0
        self.js_sample = None
        self.js_received = -math.inf   # time.monotonic() of the last valid joint state
        self.points = None             # (ns,3) of the latest configuration
        self.cache_key = None
        self.link_key = None           # the cache_key link_truth was computed for
        self.truth = None              # SensorDistances of (js_seq, obstacle_rev, range)
        self.last = None               # (points, SensorDistances, stamp msg) last published
        self.published = 0
        self._warned: dict[str, float] = {}

        self.pub = self.create_publisher(PointCloud2, '/proximity', 10)
        self.pub_links = self.create_publisher(PointCloud2, '/proximity/links', 10)
        self.viz_pub = self.create_publisher(MarkerArray, '/visualization', 10)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.inputs = input_node(self)
        self.js_in = LatestInput(self.inputs, JointState, '/joint_states', 10)
        self.create_subscription(MarkerArray, '/obstacles', self._on_obstacles, LATCHED_QOS, raw=True)
        self.loop = FixedRateLoop(1.0 / self.p['rate'], self._update, 'proximity_loop', self.p['rt_priority'],
                                  warn=self.get_logger().warning,
                                  wake_budget=WakeBudget(WAKE_BURST, WAKE_RATE), on_wake=self._on_wake)
        self.loops = (self.loop,)              # started by run_node once the node is spun
        if self.p['visualization_rate'] > 0.0:
            self.create_timer(1.0 / self.p['visualization_rate'], self._publish_markers)
        self.create_timer(1.0 / self.p['diagnostics_rate'], self._publish_diagnostics)

    # -- parameters -------------------------------------------------------
    def _fault_config(self, values: dict) -> FaultConfig:
        frozen = parse_sensor_list(values['frozen_sensors'], self.model.sensor_names)
        return FaultConfig(values['noise_std'], values['dropout_probability'], frozen)

    def _check_params(self, values: dict, changed: dict) -> str | None:
        """The rule the schema cannot express: ``frozen_sensors`` names sensors of this robot (checked
        before a change is applied; at start the fault configuration checks it)."""
        try:
            self._fault_config(values)
        except FaultConfigError as exc:
            return str(exc)
        return None

    def _on_params(self, changed: dict) -> None:
        if {'noise_std', 'dropout_probability', 'frozen_sensors'} & changed.keys():
            self.faults.configure(self._fault_config(self.p))

    def _warn(self, kind: str, text: str) -> None:
        now = time.monotonic()
        if now - self._warned.get(kind, -math.inf) >= LOG_THROTTLE:
            self._warned[kind] = now
            self.get_logger().warning(text)

    # -- inputs -----------------------------------------------------------
    def _on_joint_state(self, data: bytes) -> None:
        try:
            sample = joint_state_from_bytes(data, require_velocity=False)
        except JointMsgError as exc:
            self.js_errors += 1
            self._warn('joint_state', f'/joint_states refused: {exc}')
            return
        if sample.stamp < 0.0:
            self.js_errors += 1
            self._warn('joint_state', f'/joint_states refused: negative header.stamp {sample.stamp!r} s')
            return
        now = time.monotonic()
        why = self.plausible.check(now, sample.q, sample.qd)
        if why is not None:
            self.js_implausible += 1
            self._warn('joint_implausible', f'/joint_states dropped (physically impossible): {why}')
            return
        self.js_sample, self.js_received = sample, now
        self.js_seq += 1

    def _on_obstacles(self, data: bytes) -> None:
        """Executor thread: queue the serialized array (undecoded) and wake the loop for an update."""
        self._obstacle_queue.push(data)
        self.loop.wake()

    def _take_obstacles(self) -> bool:
        """Apply the queued arrays in arrival order; whether an obstacle changed."""
        rev = self.obstacle_rev
        for msg in self._obstacle_queue.take():
            if isinstance(msg, ObstacleMsgError):
                self.rejected_last = [str(msg)]
                self.rejected_total += 1
                self._warn('obstacles', f'/obstacles refused: {msg}')
            else:
                self._apply_obstacles(msg)
        return self.obstacle_rev != rev

    def _apply_obstacles(self, msg) -> None:
        key = complete_set_key(msg)
        if key is not None and key == self._applied_key[0]:   # the complete set applied last, republished:
            self.obstacles_unchanged += 1                     # its result and its rejections again
            self.rejected_last = list(self._applied_key[1])
            self.rejected_total += len(self.rejected_last)
            return
        obstacles, errors = apply_marker_array(self.obstacles, msg)
        for e in errors:
            self.get_logger().warning(f'/obstacles marker rejected: {e}')
        self.rejected_last = [str(e) for e in errors]
        self.rejected_total += len(errors)
        self._applied_key = (key, tuple(self.rejected_last))
        self.obstacles = obstacles
        packed = pack_obstacles(obstacles)
        if same_obstacles(packed, self._packed):    # republished as it was: no distance changes
            self.obstacles_unchanged += 1
            return
        self._packed = packed
        self.obstacle_rev += 1

    def _on_wake(self) -> None:
        """The loop's extra call for queued /obstacles arrays: publish now if an obstacle changed."""
        if self._take_obstacles():
            self._update()

    # -- outputs ----------------------------------------------------------
    def _stale(self) -> bool:
        timeout = self.p['joint_state_timeout']
        return timeout > 0.0 and time.monotonic() - self.js_received > timeout

    def _true_reading(self):
        """Sensor points and true distances of the latest configuration (cached)."""
        key = (self.js_seq, self.obstacle_rev, self.p['sensing_range'])
        if key != self.cache_key:
            if self.js_seq != (self.cache_key or (None,))[0]:
                self.kin.update(self.js_sample.q)
                self.points = self.kin.sensor_points()
            self.world.sync(self.obstacles, self._packed)     # packed once, by _apply_obstacles
            self.truth = self.world.sensor_distances(self.points, self.p['sensing_range'])
            self.cache_key = key
        return self.points, self.truth

    def _true_links(self):
        """The link capsules' closest points of the configuration and world of :meth:`_true_reading`
        (cached; computed after /proximity is out: the repulsion's input first)."""
        if self.link_key != self.cache_key:
            self.link_truth = self.world.link_distances(*self.kin.link_capsules(), self.p['sensing_range'])
            self.link_points = self.link_truth.points
            self.link_key = self.cache_key
        return self.link_points, self.link_truth

    def _update(self) -> None:
        """Loop thread: the newest joint state and obstacles -> /proximity, then /proximity/links."""
        self._take_obstacles()
        raw = self.js_in.take()
        if raw is not None:
            self._on_joint_state(raw)
        if self.js_sample is None:
            return
        rng = self.p['sensing_range']
        if self._stale():
            points, sd = self.points, stale_reading(self.ns, rng)
            if points is None:
                return
            link_points, link_sd = self.link_points, stale_reading(self.n_links, rng)
        else:
            points, truth = self._true_reading()
            sd = self.faults.apply(truth, rng)
            link_points = link_sd = None           # after /proximity is published
        stamp = self.js_sample.stamp
        try:
            data = proximity_bytes(stamp, points, sd)          # serialized: a raw publish
        except ProximityMsgError as exc:  # never publish non-finite values
            self._warn('encode', f'/proximity not published: {exc}')
            points, sd = np.nan_to_num(points), stale_reading(self.ns, rng)
            data = proximity_bytes(stamp, points, sd)
        self.pub.publish(data)
        self.published += 1
        if link_sd is None:
            link_points, link_sd = self._true_links()
        if link_points is not None:
            try:
                self.pub_links.publish(proximity_bytes(stamp, link_points, link_sd))
            except ProximityMsgError as exc:
                self._warn('encode_links', f'/proximity/links not published: {exc}')
        self.last = (points, sd, stamp)

    def _publish_markers(self) -> None:
        if self.last is not None:
            points, sd, stamp = self.last
            self.viz_pub.publish(proximity_markers(points, sd, sec_to_stamp(stamp), self.p['sensing_range']))

    def _publish_diagnostics(self) -> None:
        stale = self._stale()
        seen = None
        if self.last is not None:
            flags = self.last[1].flags
            ok = (flags & int(ProximityFlag.NO_OBSTACLE_IN_RANGE | ProximityFlag.STALE_STATE)) == 0
            seen = float(self.last[1].distance[ok].min()) if ok.any() else None
        age = time.monotonic() - self.js_received
        if self.js_sample is None:
            level, text = 'WARN', 'waiting for /joint_states (nothing published)'
        elif stale:
            level, text = 'WARN', f'stale /joint_states ({age:.3f} s old): all sensors flagged stale'
        elif self.rejected_last:
            level, text = 'WARN', f'{len(self.rejected_last)} obstacle marker(s) rejected'
        else:
            level, text = 'OK', 'publishing'
        values = {
            'obstacle_count': len(self.obstacles),
            'min_distance': f'{seen:.4f}' if seen is not None else 'none in range',
            'stale': stale,
            'joint_state_age': f'{age:.4f}' if math.isfinite(age) else 'never',
            'rejected_markers': len(self.rejected_last),
            'rejected_markers_total': self.rejected_total,
            'obstacle_arrays_unchanged': self.obstacles_unchanged,
            'obstacle_arrays_dropped': self._obstacle_queue.dropped,
            'obstacle_wakes': self.loop.woken,
            'rejected_markers_last': '; '.join(self.rejected_last),
            'rejected_joint_states': self.js_errors,
            'implausible_joint_states': self.js_implausible,
            'published': self.published,
            'sensing_range': self.p['sensing_range'],
        }
        self.diag_pub.publish(diagnostic_array(self, level, text, values))


def main(args=None) -> int:
    return run_node(ProximitySensorSim, args)


if __name__ == '__main__':
    sys.exit(main())
