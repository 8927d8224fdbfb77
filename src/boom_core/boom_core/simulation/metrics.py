"""Acceptance figures of a run (lockstep simulation or recorded graph), from a RunLog.

Definitions (all in "world", SI units; angles reported in degrees):

* boom clearance :math:`c(t) = \\min_{l,k} sd_k(\\text{capsule}_l(q(t)))` (signed,
  :func:`boom_core.world.distances.capsule_clearance`), sampled at ``clearance_rate``;
  a collision is a sample with :math:`c < ` the scenario's safety margin, for every link including
  the tool; allowed contacts (:mod:`boom_core.world.allowed_contacts`, e.g. the turret on the
  ground) do not count;
* TCP tracking error :math:`e(t) = \\|p(q(t)) - p_{sp}(t)\\|` against the setpoint of
  the trajectory the controller followed at t; orientation error
  :math:`\\angle(R_{sp}^T R)`; both over the motion window (from the first trajectory's
  start to the goal time; for a hold task, at its goal before it starts, to the end of the run);
* goal error at the end: position and angle between the final TCP pose and the goal;
  *reached* when within ``goal_tol_m`` / ``goal_tol_deg`` and the TCP is at rest;
* duration: from the first trajectory's start to the first time after which the
  TCP stays at the goal within tolerance (0 for a hold); the time-optimal reference is the time
  law (:func:`boom_core.planning.timing.plan_time_law`, within 1 % of TOPP-RA) on the
  executed setpoint path (resampled at equal arc length) from rest to rest under
  the same limits: what the motion would take with one plan and no slow-down.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from boom_core.world.allowed_contacts import AllowedContacts, default_allowed_contacts
from boom_core.world.distances import capsule_clearance, pack_obstacles
from boom_core.robot.kinematics import Kinematics
from boom_core.robot.model import BoomModel
from boom_core.geometry.orientation import log_so3
from boom_core.simulation.runlog import RunLog
from boom_core.planning.spline import BezierSpline
from boom_core.planning.timing import TcpLimits, plan_time_law


@dataclass(frozen=True)
class RunSummary:
    """The figures of one run; :meth:`as_dict` for JSON."""

    scenario: str
    goal_reached: bool
    final_position_error_m: float
    final_orientation_error_deg: float
    final_tcp_speed_mps: float
    min_boom_clearance_m: float
    min_clearance_time_s: float
    min_clearance_link: str
    min_clearance_obstacle: int
    safety_margin_m: float
    collision_samples: int
    tracking_rms_m: float
    tracking_max_m: float
    orientation_tracking_rms_deg: float
    orientation_tracking_max_deg: float
    motion_start_s: float
    goal_time_s: float
    duration_s: float
    optimal_duration_s: float
    duration_ratio: float
    trajectories_received: int
    statuses: dict

    def as_dict(self) -> dict:
        """Plain-Python dict (JSON-serializable)."""
        d = asdict(self)
        return {k: (float(v) if isinstance(v, (np.floating,)) else v) for k, v in d.items()}


def tcp_poses(model: BoomModel, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """TCP positions (n, 3), rotations (n, 3, 3) and speeds :math:`\\|J_{lin}\\dot q\\|` (n,) [m/s]
    of joint states q, qd (n, 12)."""
    kin = Kinematics(model)
    pos = np.empty((len(q), 3))
    rot = np.empty((len(q), 3, 3))
    speed = np.empty(len(q))
    for i, (qi, qdi) in enumerate(zip(q, qd)):
        kin.update(qi)
        pos[i], rot[i] = kin.tcp_position(), kin.tcp_rotation()
        speed[i] = np.linalg.norm(kin.jacobian_tcp()[:3] @ qdi)
    return pos, rot, speed


def rotation_angle(r_a: np.ndarray, r_b: np.ndarray) -> float:
    """Angle [rad] of the relative rotation :math:`R_a^T R_b`."""
    return float(np.linalg.norm(log_so3(r_a.T @ r_b)))


def boom_clearance_series(model: BoomModel, log: RunLog, rate: float,
                          allowed: AllowedContacts | None = None) -> tuple[np.ndarray, np.ndarray, list]:
    """Whole-boom clearance sampled at ``rate`` [Hz]: (times, clearance, (link, obstacle) per sample);
    the pairs of ``allowed`` (None: the default allowed contacts) do not count."""
    allowed = allowed or default_allowed_contacts()
    t, q, _ = log.arrays()
    if not len(t):
        return np.zeros(0), np.zeros(0), []
    kin = Kinematics(model)
    sample_t = np.arange(t[0], t[-1] + 1e-9, 1.0 / rate)
    idx = np.minimum(np.searchsorted(t, sample_t), len(t) - 1)
    out, where = np.empty(len(idx)), []
    for j, i in enumerate(idx):
        kin.update(q[i])
        seg, radii = kin.link_capsules()
        packed = pack_obstacles(log.obstacles_at(t[i]))
        c = capsule_clearance(seg, radii, packed, counts=allowed.mask(model.link_names, packed.groups))
        out[j] = c.minimum
        where.append((model.link_names[c.link] if c.link >= 0 else '', c.obstacle_id))
    return t[idx], out, where


def optimal_duration(model: BoomModel, positions: np.ndarray, angle: float, spacing: float = 0.25) -> float:
    """Time-optimal rest-to-rest duration [s] along a sampled path under the model's TCP limits.

    The path (k, 3) is resampled at equal arc length (nodes ``spacing`` apart, so
    that the uniform spline parameter of eq. 14 matches the geometry) and
    interpolated by the C2 spline; the time law of :mod:`boom_core.planning.timing` (within
    1 % of TOPP-RA) gives the duration with the geodesic ``angle`` [rad]. A path without length
    (an in-place rotation) is timed by the angular limits alone.
    """
    pts = np.asarray(positions, dtype=float)
    step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    pts = pts[np.concatenate(([True], step > 1e-9))]
    if len(pts) < 2:
        if angle <= 0.0:
            return 0.0
        pts = np.vstack([pts, pts])          # in place: the time law of the rotation alone
    arc = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))))
    n = max(1, int(np.ceil(arc[-1] / spacing)))
    u = np.linspace(0.0, arc[-1], n + 1)
    nodes = np.stack([np.interp(u, arc, pts[:, j]) for j in range(3)], axis=1)
    lim = model.tcp_limits
    limits = TcpLimits.from_norm_limits(lim['vel'], lim['acc'], lim['ang_vel'], lim['ang_acc'])
    return float(plan_time_law(BezierSpline.from_nodes(nodes), limits, angle=min(angle, np.pi)).duration)


def summarize(model: BoomModel, log: RunLog, goal_position: np.ndarray, goal_rotation: np.ndarray,
              safety_margin: float, clearance_rate: float = 10.0, goal_tol_m: float = 1e-3,
              goal_tol_deg: float = 0.1, rest_speed: float = 1e-3,
              allowed_contacts: AllowedContacts | None = None) -> RunSummary:
    """Compute the :class:`RunSummary` of ``log`` against the goal pose; ``allowed_contacts`` (None:
    the default, the turret on the ground) do not count in the clearance."""
    t, q, qd = log.arrays()
    pos, rot, speeds = tcp_poses(model, q, qd)
    pos_err = np.linalg.norm(pos - goal_position, axis=1)
    ang_err = np.degrees([rotation_angle(goal_rotation, r) for r in rot])
    at_goal = (pos_err <= goal_tol_m) & (ang_err <= goal_tol_deg)
    # first time after which the TCP stays at the goal
    not_at_goal = np.flatnonzero(~at_goal)
    goal_index = (not_at_goal[-1] + 1) if len(not_at_goal) else 0
    reached = bool(len(t) and at_goal[-1] and speeds[-1] <= rest_speed)
    motion_start = log.trajectories[0][1].t0 if log.trajectories else (t[0] if len(t) else 0.0)
    goal_time = float(t[goal_index]) if reached and goal_index < len(t) else float('nan')

    # tracking against the followed setpoint, during the motion window
    e_pos, e_ang, sp_pos = [], [], []
    # a hold task is at its goal before it starts: its window is the whole run
    hold = reached and goal_time <= motion_start
    end = goal_time if reached and not hold else (t[-1] if len(t) else 0.0)
    for i in range(len(t)):
        if t[i] < motion_start or t[i] > end:
            continue
        sp = log.setpoint_at(t[i])
        if sp is None:
            continue
        p_sp, r_sp = sp
        sp_pos.append(p_sp)
        e_pos.append(np.linalg.norm(pos[i] - p_sp))
        e_ang.append(np.degrees(rotation_angle(r_sp, rot[i])))
    e_pos, e_ang = np.asarray(e_pos), np.asarray(e_ang)

    ct, clr, where = boom_clearance_series(model, log, clearance_rate, allowed_contacts)
    k = int(np.argmin(clr)) if len(clr) else -1
    if len(sp_pos) >= 2 and len(t):
        angle = rotation_angle(rot[0], goal_rotation)
        t_opt = optimal_duration(model, np.asarray(sp_pos), angle)
    else:
        t_opt = float('nan')
    duration = max(goal_time - motion_start, 0.0) if reached else float('nan')
    counts: dict = {}
    for _, src, text in log.statuses:
        counts.setdefault(src, {}).setdefault(text, 0)
        counts[src][text] += 1
    return RunSummary(
        scenario=log.scenario, goal_reached=reached,
        final_position_error_m=float(pos_err[-1]) if len(t) else float('nan'),
        final_orientation_error_deg=float(ang_err[-1]) if len(t) else float('nan'),
        final_tcp_speed_mps=float(speeds[-1]) if len(t) else float('nan'),
        min_boom_clearance_m=float(clr[k]) if k >= 0 else float('inf'),
        min_clearance_time_s=float(ct[k]) if k >= 0 else float('nan'),
        min_clearance_link=where[k][0] if k >= 0 else '', min_clearance_obstacle=int(where[k][1]) if k >= 0 else -1,
        safety_margin_m=float(safety_margin), collision_samples=int(np.sum(clr < safety_margin)),
        tracking_rms_m=float(np.sqrt(np.mean(e_pos ** 2))) if len(e_pos) else float('nan'),
        tracking_max_m=float(e_pos.max()) if len(e_pos) else float('nan'),
        orientation_tracking_rms_deg=float(np.sqrt(np.mean(e_ang ** 2))) if len(e_ang) else float('nan'),
        orientation_tracking_max_deg=float(e_ang.max()) if len(e_ang) else float('nan'),
        motion_start_s=float(motion_start), goal_time_s=goal_time, duration_s=float(duration),
        optimal_duration_s=float(t_opt), duration_ratio=float(duration / t_opt) if t_opt and reached else float('nan'),
        trajectories_received=len(log.trajectories), statuses=counts)
