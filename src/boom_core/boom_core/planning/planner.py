r"""Planner orchestration (paper sec. 3-4): global path -> elastic band -> spline -> time law -> TCP trajectory.

Pure core (no ROS). One :class:`Planner` per task:

1. Global path (sec. 5): the shortest path in joint space, the straight line
   :math:`q(s) = q_0 + s(q_E - q_0)`, :math:`s\in[0,1]`, mapped through the forward kinematics
   (:func:`initial_band_from_joint_line`), or any given TCP polyline.
2. Every :meth:`Planner.update` relaxes the band (eq. 5-10, :func:`boom_core.planning.band.relax`) against
   the obstacles AS THEY ARE NOW, with a bounded number of iterations (continuous relaxation;
   moving obstacles get the larger influence distance :math:`d_0 + k_v|v|`, sec. 4).
3. When the band moved by more than ``replan_tolerance`` (largest node-to-polyline distance
   between the current band and the band of the last published trajectory,
   :func:`band_deviation`), a new trajectory is built that starts at
   :math:`t_s = t_{now} + ` ``lead_time`` (never before the active trajectory's t0) from the
   setpoint the active trajectory commands at :math:`t_s`: the band is cut there
   (:func:`remaining_band`, first node = setpoint position), the spline's start tangent is set
   along the setpoint velocity :math:`v_s` (clamped interpolating spline, or a first
   approximating-spline node along :math:`v_s`), and the time law starts at
   :math:`\dot\mu_0 = |v_s| / |r'(0)|` (eq. 17: :math:`\dot w(t_s) = r'(0)\dot\mu_0 = v_s`), so
   position and linear velocity are continuous. Orientation: the geodesic (eq. 19-27) from the
   setpoint orientation to the goal orientation, bent during its first ``orientation_blend_time``
   so that the angular velocity starts at the setpoint's (continuous too; the geodesic of the new
   plan generally turns about another axis at another rate).
4. No collision-free band (the goal lies within ``safety_margin`` of an obstacle, or the relaxed
   band still passes within it after converging or after ``patience_updates`` updates): BLOCKED,
   and a stop trajectory is published: along the band up to the last point before the first
   conflict with clearance >= margin (:func:`stop_point`), ending there at rest; its time law
   respects the acceleration limit (it raises if the stop cannot be made, then the path is
   extended node by node and the reason says so).

0. Before anything is planned (:meth:`Planner.set_task`) the goal pose is checked to be reachable
   within the joint limits (:mod:`boom_core.planning.reachability`: reach radius, then IK from
   several seeds); an unreachable goal is UNREACHABLE at every update and nothing is published.

In place: a goal at the start position is a pure rotation along the geodesic (its axis at exactly
pi by the rule of :meth:`boom_core.geometry.orientation.Geodesic.between`), the start pose itself a
hold (:func:`build_trajectory`). When the setpoint a stop would start from is itself within the
margin, the stop brakes as fast as the limits allow along the active trajectory's path
(:meth:`Planner._publish_fastest_stop`): a trajectory known to conflict is never kept.

Units SI; positions in "world". The update never raises: problems become a status and a reason.
"""
from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass

import numpy as np

from boom_core.planning.band import (
    BandParams,
    BandState,
    BandStatus,
    band_clearance,
    initial_band,
    relax,
    respace,
)
from boom_core.config.checks import finite_array
from boom_core.config.schema import load_schema
from boom_core.world.distances import pack_obstacles, point_distances
from boom_core.robot.kinematics import Kinematics
from boom_core.robot.model import BoomModel
from boom_core.world.allowed_contacts import AllowedContacts, default_allowed_contacts
from boom_core.world.obstacles import ObstacleSet, Pose
from boom_core.geometry.orientation import Geodesic
from boom_core.planning.reachability import Reachability, check_reachable
from boom_core.planning.spline import BezierSpline, SplineKind
from boom_core.geometry.tcp_state import TcpState
from boom_core.planning.tcp_trajectory import TcpTrajectory, blend_start_angular_velocity
from boom_core.planning.timing import TcpLimits, TimeLawError, plan_time_law


class PlannerError(ValueError):
    """Invalid planner parameters or task; the message names the field and value."""


class PlanStatus(enum.Enum):
    """Planner state after an update."""

    PLANNING = 'planning'      # no trajectory yet, or the band is being relaxed out of a conflict
    OK = 'ok'                  # the active trajectory goes to the goal and is collision free
    REPLANNED = 'replanned'    # a new goal trajectory was published in this update
    BLOCKED = 'blocked'        # no collision-free band; the active trajectory stops safely
    DONE = 'done'              # the goal trajectory has ended
    UNREACHABLE = 'unreachable'  # the goal pose cannot be reached within the joint limits: nothing is planned


class TrajectoryKind(enum.Enum):
    """What the active trajectory does: go to the goal, or stop safely before a conflict."""

    GOAL = 'goal'
    STOP = 'stop'


#: TCP limits of the planner that default to the robot's ``tcp_limits`` (schema value 0)
TCP_LIMIT_NAMES = ('vel', 'acc', 'ang_vel', 'ang_acc')
#: A path shorter than this [m] without rotation is a hold (:func:`build_trajectory`): the time law
#: of a path without any active limit has no finite duration
HOLD_LENGTH = 1e-9


@dataclass(frozen=True)
class PlannerParams:
    """Planner parameters (SI units; meaning, defaults, bounds and cross checks: the ``boom_planner``
    schema); band fields as in :class:`boom_core.planning.band.BandParams`.

    TCP limits ``vel`` [m/s], ``acc`` [m/s^2], ``ang_vel`` [rad/s], ``ang_acc`` [rad/s^2] are norms;
    the schema value 0 stands for the robot's ``tcp_limits`` (resolved by :meth:`from_dict`). Build
    with :meth:`from_dict`; direct construction is validated the same way (limits must be > 0).
    """

    c_int: float
    c_ext: float
    d0: float
    k_v: float
    alpha: float
    max_step: float
    min_spacing: float
    max_spacing: float
    tolerance: float
    iterations_per_update: int
    patience_updates: int
    spline_kind: str
    vel: float
    acc: float
    ang_vel: float
    ang_acc: float
    sample_dt: float
    replan_tolerance: float
    safety_margin: float
    lead_time: float
    conflict_horizon: float
    orientation_blend_time: float

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The schema parameters this view reads."""
        return tuple(f.name for f in dataclasses.fields(cls))

    def __post_init__(self):
        values = {n: getattr(self, n) for n in self.names()}
        load_schema('boom_planner').resolve(values, names=self.names(), error=PlannerError, where='planner')
        for name in TCP_LIMIT_NAMES:
            if values[name] <= 0.0:
                raise PlannerError(f'planner.{name}: the TCP limit must be > 0, got {values[name]!r} (0 stands for '
                                   f'the robot\'s tcp_limits: build with PlannerParams.from_dict(values, model))')

    @classmethod
    def from_dict(cls, values: dict, model: BoomModel | None = None) -> PlannerParams:
        """Parameters from a mapping: missing keys take the schema defaults, unknown keys are refused,
        a TCP limit of 0 becomes ``model.tcp_limits`` (PlannerError without a model)."""
        merged = load_schema('boom_planner').resolve(values, names=cls.names(), error=PlannerError, where='planner')
        for name in TCP_LIMIT_NAMES:
            if merged[name] == 0.0:
                if model is None:
                    raise PlannerError(f'planner.{name}: 0 stands for the robot\'s tcp_limits.{name}: give a model')
                merged[name] = float(model.tcp_limits[name])
        return cls(**merged)

    def band_params(self) -> BandParams:
        """The :class:`BandParams` of these parameters (clearance margin = safety_margin)."""
        return BandParams(**{n: getattr(self, n) for n in BandParams.names()}, clearance_margin=self.safety_margin)

    def tcp_limits(self) -> TcpLimits:
        """Norm limits as :class:`TcpLimits` (acceleration box acc / sqrt(3) implies the norm)."""
        return TcpLimits.from_norm_limits(self.vel, self.acc, self.ang_vel, self.ang_acc)


@dataclass(frozen=True)
class PlanUpdate:
    """Result of :meth:`Planner.update`.

    ``band_nodes`` (m,3) [m] current band; ``trajectory`` the NEW trajectory to publish (None when
    the active one stays); ``clearance`` [m] min signed distance of the band nodes to the
    obstacles (inf without obstacles); ``trajectory_clearance`` [m] the same over the samples of
    the new trajectory (nan when none); ``reason`` human-readable explanation.
    """

    status: PlanStatus
    band_nodes: np.ndarray
    trajectory: TcpTrajectory | None
    clearance: float
    reason: str
    trajectory_clearance: float = float('nan')


# ---------------------------------------------------------------- pure helpers

def initial_band_from_joint_line(model: BoomModel, q_start: np.ndarray, q_goal: np.ndarray,
                                 n_nodes: int) -> np.ndarray:
    r"""TCP positions (n_nodes, 3) [m] of the joint-space straight line (sec. 5's global path).

    :math:`r_i = f_{tcp}(q_0 + s_i (q_E - q_0))`, :math:`s_i = i/(n-1)`; q (12,) within the limits.
    """
    q0 = _joints('q_start', q_start, model)
    qe = _joints('q_goal', q_goal, model)
    if isinstance(n_nodes, bool) or not isinstance(n_nodes, (int, np.integer)) or n_nodes < 2:
        raise PlannerError(f'n_nodes: expected an integer >= 2, got {n_nodes!r}')
    kin = Kinematics(model)
    out = np.empty((int(n_nodes), 3))
    for i, s in enumerate(np.linspace(0.0, 1.0, int(n_nodes))):
        kin.update(q0 + s * (qe - q0))
        out[i] = kin.tcp_position()
    return out


def _joints(name: str, q, model: BoomModel) -> np.ndarray:
    arr = finite_array(q, name, (12,), error=PlannerError)
    bad = np.flatnonzero((arr < model.q_min - 1e-12) | (arr > model.q_max + 1e-12))
    if bad.size:
        i = int(bad[0])
        raise PlannerError(f'{name}[{i}] = {arr[i]!r} outside the limits [{model.q_min[i]}, {model.q_max[i]}]')
    return arr


def project_on_polyline(nodes: np.ndarray, point: np.ndarray) -> tuple[int, float, float]:
    """Nearest point of the polyline nodes (m,3) to point (3,): (segment k, fraction in [0,1], distance [m])."""
    a, b = nodes[:-1], nodes[1:]
    ab = b - a
    den = np.maximum(np.einsum('ij,ij->i', ab, ab), 1e-300)
    s = np.clip(np.einsum('ij,ij->i', point - a, ab) / den, 0.0, 1.0)
    d = np.linalg.norm(a + s[:, None] * ab - point, axis=1)
    k = int(np.argmin(d))
    return k, float(s[k]), float(d[k])


def _points_to_polyline(points: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """Distance of each point (n,3) to the polyline nodes (m,3), (n,) [m]."""
    a, ab = nodes[:-1], np.diff(nodes, axis=0)
    rel = points[:, None, :] - a[None]
    s = np.clip(np.einsum('nki,ki->nk', rel, ab) / np.maximum(np.einsum('ki,ki->k', ab, ab), 1e-300), 0.0, 1.0)
    return np.linalg.norm(rel - s[..., None] * ab[None], axis=2).min(axis=1)


def band_deviation(a: np.ndarray, b: np.ndarray) -> float:
    """Symmetric largest node-to-polyline distance between bands a (m,3) and b (k,3) [m]."""
    return float(max(_points_to_polyline(a, b).max(), _points_to_polyline(b, a).max()))


def remaining_band(nodes: np.ndarray, point: np.ndarray) -> np.ndarray:
    """The band from its nearest point to ``point`` on: [point, nodes after that point...] (m',3)."""
    k, _, _ = project_on_polyline(nodes, point)
    return np.vstack([point, nodes[k + 1:]])


def stop_point(a: np.ndarray, b: np.ndarray, obstacles, margin: float, iterations: int = 40) -> np.ndarray:
    """Last point of segment a -> b with clearance >= margin, by bisection (clearance(a) >= margin).

    The signed distance is continuous, so the bisection brackets the first crossing from a
    when the clearance along the segment is unimodal (true for the convex primitives).
    """
    lo, hi = 0.0, 1.0
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if band_clearance((a + mid * (b - a))[None], obstacles)[0] >= margin:
            lo = mid
        else:
            hi = mid
    return a + lo * (b - a)


def trajectory_clearance(trajectory: TcpTrajectory, obstacles, t_from: float = -math.inf,
                         t_to: float = math.inf) -> tuple[float, float]:
    """(min signed distance [m] of the samples with t_from <= t <= t_to, time [s] of that sample);
    (inf, nan) without obstacles or samples in the window."""
    t = trajectory.t0 + trajectory.times
    sel = (t >= t_from) & (t <= t_to)
    packed = pack_obstacles(obstacles)
    if packed.count == 0 or not sel.any():
        return float('inf'), float('nan')
    dist = point_distances(trajectory.positions[sel], packed)[0].min(axis=1)
    k = int(np.argmin(dist))
    return float(dist[k]), float(t[sel][k])


def build_trajectory(t0: float, nodes: np.ndarray, velocity: np.ndarray, rot_start: np.ndarray,
                     rot_goal: np.ndarray, params: PlannerParams, omega: np.ndarray | None = None) -> TcpTrajectory:
    r"""Spline over nodes (m,3) starting with velocity (3,) [m/s] at t0, geodesic rot_start -> rot_goal.

    The spline's start tangent is parallel to the velocity (see module docstring) and the time law
    starts at :math:`\dot\mu_0 = |v|/|r'(0)|`; ends at rest at nodes[-1]. ``omega`` (3,) [rad/s]: the
    angular velocity to start with (the replaced trajectory's); the orientation then joins the
    geodesic (:func:`join_angular_velocity`). Raises TimeLawError / ValueError when impossible.

    In place: nodes of zero length (start position = goal position) give a pure rotation along the
    geodesic (the spline is the constant point, so only the angular limits act on the time law);
    a translation shorter than that is the same time law with its linear rows all but inactive, so
    the trajectory tends to the pure rotation as the translation tends to 0. A path shorter than
    :data:`HOLD_LENGTH` without rotation (geodesic angle 0) is a hold: one sample at rest at
    nodes[-1] with rot_goal (ValueError when the start velocity is not 0).
    """
    nodes = np.array(nodes, dtype=float)
    v = np.asarray(velocity, dtype=float)
    speed = float(np.linalg.norm(v))
    geo = Geodesic.between(rot_start, rot_goal)
    if geo.angle == 0.0 and _length(nodes) < HOLD_LENGTH:
        if speed > 1e-9:
            raise ValueError(f'a hold cannot start at {speed:.3g} m/s')
        traj = TcpTrajectory.hold(t0, nodes[-1], rot_goal)
        return traj if omega is None else join_angular_velocity(traj, omega, params)
    kind = SplineKind(params.spline_kind)
    tangent = None
    if speed > 1e-12:
        direction = v / speed
        if kind is SplineKind.INTERPOLATING:
            # same parametric speed as the natural spline (uniform knots: ~ (m-1) x local spacing)
            tangent = direction * float(BezierSpline.from_nodes(nodes, kind).speed(0.0))
        else:  # approximating: r'(0) = (m-1)(r_2 - r_1); put r_2 along v
            first = max(float(np.linalg.norm(nodes[1] - nodes[0])), 1e-6)
            nodes = np.vstack([nodes[:1], nodes[:1] + direction * min(first, params.min_spacing), nodes[1:]])
    spline = BezierSpline.from_nodes(nodes, kind, start_tangent=tangent)
    mu_dot0 = speed / max(float(spline.speed(0.0)), 1e-300) if speed > 1e-12 else 0.0
    law = plan_time_law(spline, params.tcp_limits(), angle=geo.angle, t0=t0, mu_dot0=mu_dot0)
    traj = TcpTrajectory.from_plan(spline, law, geo, params.sample_dt)
    return traj if omega is None else join_angular_velocity(traj, omega, params)


def join_angular_velocity(traj: TcpTrajectory, omega: np.ndarray, params: PlannerParams) -> TcpTrajectory:
    r"""``traj`` starting with the angular velocity ``omega`` (3,) [rad/s] of the trajectory it replaces:
    :func:`boom_core.planning.tcp_trajectory.blend_start_angular_velocity` over
    T = max(``orientation_blend_time``, :math:`6|\Delta\omega|/` ``ang_acc``), so that the blend's own
    angular acceleration stays within ``ang_acc`` (a shorter trajectory is extended at rest to T)."""
    jump = float(np.linalg.norm(np.asarray(omega, dtype=float) - traj.angular_velocities[0]))
    blend = max(params.orientation_blend_time, 6.0 * jump / params.ang_acc)
    return blend_start_angular_velocity(traj, omega, blend, params.sample_dt)


# ---------------------------------------------------------------- the planner

class Planner:
    """Stateful planner of one task; see the module docstring. ``update`` never raises."""

    def __init__(self, model: BoomModel, params: PlannerParams, allowed: AllowedContacts | None = None):
        """``allowed``: the task's allowed contacts (None: the default); the band and every clearance
        of the TCP path ignore the obstacle groups the TCP link may touch
        (:meth:`boom_core.world.allowed_contacts.AllowedContacts.obstacles_for_link`)."""
        self.model = model
        self.params = params
        self.allowed = allowed or default_allowed_contacts()
        self._band_params = params.band_params()
        self._task = None

    # -- task
    def set_task(self, start_pose: Pose, goal_pose: Pose, initial_nodes: np.ndarray, seeds=()) -> Reachability:
        """Start a task from start_pose (at rest) to goal_pose along the polyline initial_nodes (P,3);
        its ends are replaced by the start and goal positions. Raises PlannerError.

        The goal may equal the start position (a pure rotation, :func:`build_trajectory`) or the whole
        start pose (a hold). Before anything is planned, the goal pose is checked to be reachable
        within the joint limits (:func:`boom_core.planning.reachability.check_reachable`: the reach
        radius, then IK from ``seeds`` (configurations (12,), e.g. the start and the goal
        configuration when known), the home configuration, the middle of the limits and random
        seeds); an unreachable goal makes every update UNREACHABLE with the check's reason and
        nothing is ever published. Returns the check's outcome."""
        p = np.asarray(initial_nodes, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 1 or not np.all(np.isfinite(p)):
            raise PlannerError(f'initial_nodes: expected a finite (P >= 1, 3) array, got shape {p.shape}')
        pts = np.vstack([start_pose.position, p[1:-1], goal_pose.position]) if p.shape[0] > 2 else \
            np.vstack([start_pose.position, goal_pose.position])
        try:
            reach = check_reachable(self.model, goal_pose.position, goal_pose.rotation, seeds)
        except ValueError as exc:
            raise PlannerError(f'goal_pose: {exc}') from None
        self._reach = reach
        self._task = (start_pose, goal_pose)
        self._band = initial_band(pts, self._band_params)
        self._trajectory = None          # active (last published) trajectory
        self._kind: TrajectoryKind | None = None   # of the active trajectory
        self._published_band = None
        self._updates = 0
        self._conflict_updates = 0
        self._done = False
        self._stop_reason = ''
        self._stop_fastest = False       # the active stop brakes as fast as the limits allow
        return reach

    def _counted(self, obstacles):
        """The obstacles that count for the TCP path: ``obstacles`` without the groups the TCP link
        may touch (unchanged when it may touch none)."""
        if not self.allowed.groups_of(self.model.tcp_link):
            return obstacles
        return self.allowed.obstacles_for_link(obstacles, self.model.tcp_link)

    @property
    def band_nodes(self) -> np.ndarray:
        """Current band nodes (m,3) [m] (empty (0,3) without a task)."""
        return np.zeros((0, 3)) if self._task is None else self._band.nodes

    @property
    def trajectory(self) -> TcpTrajectory | None:
        """The active (last published) trajectory."""
        return None if self._task is None else self._trajectory

    # -- update
    def update(self, t_now: float, obstacles: ObstacleSet, current_setpoint_state: TcpState | None = None) -> PlanUpdate:
        """Relax the band and publish a new trajectory when needed (module docstring).

        current_setpoint_state: the setpoint a new trajectory must start from (its ``t`` becomes
        the trajectory's t0); None = the active trajectory's setpoint at t_now + lead_time (the
        start pose at rest before the first trajectory).
        """
        if self._task is None:
            return PlanUpdate(PlanStatus.PLANNING, self.band_nodes, None, float('inf'), 'no task set')
        try:
            packed = pack_obstacles(self._counted(obstacles))
        except (ValueError, TypeError) as exc:
            return self._result(PlanStatus.PLANNING, float('nan'), f'bad obstacle set: {exc}')
        if not self._reach.reachable:
            return self._result(PlanStatus.UNREACHABLE, band_clearance(self._band.nodes, packed)[0],
                                f'goal unreachable: {self._reach.reason}')
        active = self._trajectory
        if self._done or (active is not None and self._kind is TrajectoryKind.GOAL
                          and t_now >= active.t0 + active.duration):
            self._done = True
            return self._result(PlanStatus.DONE, band_clearance(self._band.nodes, packed)[0], 'goal reached')
        state, report = relax(self._band, packed, self._band_params, self.params.iterations_per_update)
        self._updates += 1
        if report.status is BandStatus.INVALID:
            return self._result(self._hold_status(), report.clearance, 'band relaxation produced non-finite '
                                'values; band kept')
        self._band = state
        margin = self.params.safety_margin
        goal = np.asarray(self._task[1].position, dtype=float)
        goal_clear, goal_id = band_clearance(goal[None], packed)
        conflict = None
        if goal_clear < margin:
            conflict = (f'goal inside obstacle id {goal_id}: clearance {goal_clear:.3f} m < margin {margin} m')
        elif not report.collision_free:
            conflict = (f'band passes through obstacle id {report.nearest_obstacle_id}: clearance '
                        f'{report.clearance:.3f} m < margin {margin} m')
        self._conflict_updates = self._conflict_updates + 1 if conflict else 0
        settled = report.status is BandStatus.CONVERGED or self._updates >= self.params.patience_updates
        # never before the active trajectory's own start: a plan time that went backwards (the
        # controller's clock reported after an extrapolation) would continue the active trajectory's
        # hold of its first pose at rest, not the motion the controller is in at that time
        t_start = float(t_now) + self.params.lead_time
        if active is not None:
            t_start = max(t_start, active.t0)
        setpoint = current_setpoint_state or self._setpoint(t_start)
        deviated = self._published_band is None or band_deviation(
            self._published_band, self._band.nodes) > self.params.replan_tolerance
        if conflict:
            blocked = goal_clear < margin or report.status is BandStatus.CONVERGED \
                or self._conflict_updates >= self.params.patience_updates
            if not blocked:
                danger = active is not None and self._kind is TrajectoryKind.GOAL and trajectory_clearance(
                    active, packed, t_start, t_start + self.params.conflict_horizon)[0] < margin
                if not danger:
                    return self._result(self._hold_status(), report.clearance, f'relaxing: {conflict}')
                conflict = f'{conflict} (conflict within {self.params.conflict_horizon} s, stopping)'
            if active is None and not settled and goal_clear >= margin:
                return self._result(PlanStatus.PLANNING, report.clearance, f'relaxing: {conflict}')
            if active is not None and self._kind is TrajectoryKind.STOP and (self._stop_fastest or trajectory_clearance(
                    active, packed, t_start, active.t0 + active.duration)[0] >= margin):
                # the stop in progress stays safe (or is already the fastest stop): keep it
                # (re-planning it at every band change would keep moving the stop point and never
                # come to rest)
                return self._result(PlanStatus.BLOCKED, report.clearance, self._stop_reason)
            return self._publish_stop(setpoint, packed, report.clearance, conflict)
        if active is None and not settled:
            return self._result(PlanStatus.PLANNING, report.clearance, 'relaxing the initial band')
        if active is not None and self._kind is TrajectoryKind.GOAL and not deviated:
            return self._result(PlanStatus.OK, report.clearance, 'trajectory active')
        return self._publish_goal(setpoint, packed, report.clearance)

    # -- internals
    def _hold_status(self) -> PlanStatus:
        return {None: PlanStatus.PLANNING, TrajectoryKind.GOAL: PlanStatus.OK,
                TrajectoryKind.STOP: PlanStatus.BLOCKED}[self._kind]

    def _result(self, status, clearance, reason, trajectory=None, traj_clear=float('nan')) -> PlanUpdate:
        return PlanUpdate(status, self._band.nodes, trajectory, float(clearance), reason, float(traj_clear))

    def _setpoint(self, t: float) -> TcpState:
        if self._trajectory is not None:
            return self._trajectory.state_at(t)
        start = self._task[0]
        z = np.zeros(3)
        return TcpState(t, np.asarray(start.position, dtype=float), np.asarray(start.rotation, dtype=float),
                        z, z, z, z)

    def _cut(self, setpoint: TcpState) -> np.ndarray:
        nodes = remaining_band(self._band.nodes, np.asarray(setpoint.p, dtype=float))
        nodes = respace(nodes, self.params.min_spacing, self.params.max_spacing) if nodes.shape[0] > 2 else nodes
        self._band = BandState(nodes)
        return nodes

    def _adopt(self, traj, kind, nodes, status, clearance, reason, packed) -> PlanUpdate:
        self._trajectory, self._kind, self._published_band = traj, kind, np.array(nodes)
        if kind is TrajectoryKind.STOP:
            self._stop_reason = reason
        return self._result(status, clearance, reason, traj, trajectory_clearance(traj, packed)[0])

    def _publish_goal(self, setpoint: TcpState, packed, clearance: float) -> PlanUpdate:
        nodes = self._cut(setpoint)
        try:
            traj = build_trajectory(setpoint.t, nodes, setpoint.v, setpoint.R, self._task[1].rotation, self.params,
                                    setpoint.omega)
        except (TimeLawError, ValueError):
            # a stable text: the status topic publishes on change
            return self._keep_or_stop(setpoint, packed, clearance, 'the new band cannot be timed from the '
                                      'current speed')
        clear, t_clear = trajectory_clearance(traj, packed)
        if clear < self.params.safety_margin:
            return self._keep_or_stop(setpoint, packed, clearance, f'trajectory samples within the margin '
                                      f'({clear:.3f} m at t = {t_clear:.2f} s); relaxing further')
        status = PlanStatus.OK if self._trajectory is None else PlanStatus.REPLANNED
        return self._adopt(traj, TrajectoryKind.GOAL, nodes, status, clearance, 'trajectory to the goal', packed)

    def _keep_or_stop(self, setpoint: TcpState, packed, clearance: float, why: str) -> PlanUpdate:
        """No new goal trajectory (``why``): the active one stays, unless it is a goal trajectory that
        comes within the margin within ``conflict_horizon``; then the boom stops along it before
        the conflict (:meth:`_publish_stop` on its path), never following it into the conflict."""
        active = self._trajectory
        if active is not None and self._kind is TrajectoryKind.GOAL:
            clear, t_clear = trajectory_clearance(active, packed, setpoint.t,
                                                  setpoint.t + self.params.conflict_horizon)
            if clear < self.params.safety_margin:
                spacing = 0.5 * (self.params.min_spacing + self.params.max_spacing)
                path = _resample(active.from_state_at(setpoint.t).positions, spacing)
                return self._publish_stop(setpoint, packed, clearance, f'the active trajectory comes within the '
                                          f'margin ({clear:.3f} m at t = {t_clear:.2f} s) and {why}', path)
        if active is None:
            return self._result(self._hold_status(), clearance, why)
        kept = ('active stop trajectory kept' if self._kind is TrajectoryKind.STOP else
                f'active trajectory kept (clear for the next {self.params.conflict_horizon:g} s)')
        return self._result(self._hold_status(), clearance, f'{kept}: {why}')

    def _publish_stop(self, setpoint: TcpState, packed, clearance: float, conflict: str,
                      path: np.ndarray | None = None) -> PlanUpdate:
        """Stop along the band cut at the setpoint (or along ``path`` (m,3), starting at the setpoint)."""
        nodes = self._cut(setpoint) if path is None else path
        margin = self.params.safety_margin
        dist = point_distances(nodes, packed)[0].min(axis=1) if packed.count else np.full(len(nodes), np.inf)
        bad = np.flatnonzero(dist < margin)
        j = int(bad[0]) if bad.size else nodes.shape[0]
        if j == 0:
            # the setpoint itself is within the margin: no stop before the conflict exists any more;
            # stop as fast as the limits allow (never keep the trajectory into the conflict)
            return self._publish_fastest_stop(setpoint, nodes, packed, clearance, conflict)
        safe = nodes[:j] if j == nodes.shape[0] else np.vstack([nodes[:j], stop_point(nodes[j - 1], nodes[j],
                                                                                       packed, margin)])
        # candidates: the safe prefix, shortened while its samples dip below the margin, then
        # (when the stop is too short for the deceleration limit) extended node by node
        candidates = [(safe[:k], '') for k in range(safe.shape[0], 0, -1)]
        candidates += [(np.vstack([safe, nodes[j:j + e]]), (f'cannot stop before the margin: stop extended '
                        f'by {e} node(s)')) for e in range(1, nodes.shape[0] - j + 1)]
        return self._adopt_stop(setpoint, nodes, candidates, packed, clearance, conflict, fastest=False)

    def _publish_fastest_stop(self, setpoint: TcpState, nodes: np.ndarray, packed, clearance: float,
                              conflict: str) -> PlanUpdate:
        r"""Stop as fast as the limits allow along the path the TCP is on (the active trajectory's
        samples from the setpoint on: smooth, along the setpoint velocity, and clear of everything but
        the new conflict): its prefix of the braking distance at the per-axis acceleration box
        (:math:`\sqrt 3|v|^2/(2a)`), then longer ones until the time law admits one (a curve or the
        angular motion need more); the band's nodes last."""
        speed = float(np.linalg.norm(setpoint.v))
        brake = math.sqrt(3.0) * speed * speed / (2.0 * self.params.acc)
        note = 'the setpoint is within the margin: stopping as fast as the limits allow'
        candidates = [(nodes[:1], note)]
        active = self._trajectory
        if active is not None and speed > 1e-9 and setpoint.t < active.t0 + active.duration:
            along = active.from_state_at(setpoint.t).positions
            spacing = 0.5 * (self.params.min_spacing + self.params.max_spacing)
            candidates += [(_resample(_prefix(along, f * brake), spacing), note)
                           for f in (1.02, 1.1, 1.25, 1.5, 2.0, 3.0)]
            candidates.append((_resample(along, spacing), note))
        candidates += [(nodes[:k], note) for k in range(2, nodes.shape[0] + 1)]
        return self._adopt_stop(setpoint, nodes, candidates, packed, clearance, conflict, fastest=True)

    def _adopt_stop(self, setpoint: TcpState, nodes: np.ndarray, candidates, packed, clearance: float,
                    conflict: str, fastest: bool) -> PlanUpdate:
        """The first candidate path that can be timed (and, unless ``fastest``, keeps its samples at the
        margin, except the extended ones with a note) becomes the stop trajectory."""
        margin = self.params.safety_margin
        geo = Geodesic.between(setpoint.R, self._task[1].rotation)
        full_len = max(_length(nodes), 1e-12)
        for path, note in candidates:
            if path.shape[0] < 2 or _length(path) < 1e-6:
                if np.linalg.norm(setpoint.v) < 1e-9:
                    self._stop_fastest = fastest
                    traj = join_angular_velocity(TcpTrajectory.hold(setpoint.t, setpoint.p, setpoint.R),
                                                 setpoint.omega, self.params)
                    return self._adopt(traj, TrajectoryKind.STOP, nodes, PlanStatus.BLOCKED, clearance,
                                       f'{conflict}; holding at rest', packed)
                continue
            try:
                traj = build_trajectory(setpoint.t, path, setpoint.v, setpoint.R,
                                        geo.rotation(min(_length(path) / full_len, 1.0)), self.params,
                                        setpoint.omega)
            except (TimeLawError, ValueError):
                continue
            if not fastest and not note and trajectory_clearance(traj, packed)[0] < margin \
                    and path.shape[0] > 2:
                continue
            self._stop_fastest = fastest
            return self._adopt(traj, TrajectoryKind.STOP, nodes, PlanStatus.BLOCKED, clearance,
                               f'{conflict}; stopping{": " + note if note else ""}', packed)
        return self._result(PlanStatus.BLOCKED, clearance, f'{conflict}; no stop trajectory found')


def _resample(points: np.ndarray, spacing: float) -> np.ndarray:
    """The polyline points (k,3) at equal arc length, about ``spacing`` [m] apart, ends kept (the
    spline's uniform parameter needs similar node spacings)."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    arc = np.concatenate(([0.0], np.cumsum(seg)))
    if arc[-1] <= 0.0:
        return points[:1]
    s = np.linspace(0.0, arc[-1], max(1, int(np.ceil(arc[-1] / spacing))) + 1)
    return np.column_stack([np.interp(s, arc, points[:, i]) for i in range(3)])


def _prefix(nodes: np.ndarray, length: float) -> np.ndarray:
    """The polyline nodes (m,3) up to arc length ``length`` [m] (the whole polyline if shorter)."""
    seg = np.linalg.norm(np.diff(nodes, axis=0), axis=1)
    arc = np.concatenate(([0.0], np.cumsum(seg)))
    if length >= arc[-1]:
        return nodes
    k = int(np.searchsorted(arc, length, side='right'))       # arc[k-1] <= length < arc[k]
    frac = (length - arc[k - 1]) / max(seg[k - 1], 1e-300)
    return np.vstack([nodes[:k], nodes[k - 1] + frac * (nodes[k] - nodes[k - 1])])


def _length(nodes: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(nodes, axis=0), axis=1)))
