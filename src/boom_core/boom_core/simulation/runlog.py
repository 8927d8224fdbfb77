"""What a run of the scenario leaves behind, whichever way it ran.

The lockstep simulation (:mod:`boom_core.simulation.lockstep`) fills a :class:`RunLog`
directly; ``boom report`` fills one from an MCAP recording of the real node
graph. :mod:`boom_core.simulation.metrics` computes the acceptance figures from it, so
both paths are judged by the same code.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from boom_core.world.obstacles import ObstacleSet
from boom_core.geometry.orientation import exp_so3, log_so3


@dataclass
class RunLog:
    """Time series of one run (times in seconds on one clock, arrays in SI units).

    ``t_state``, ``q``, ``qd``: the measured joint states (n,), (n, 12), (n, 12);
    ``trajectories``: ``(t_received, TcpTrajectory)`` in arrival order;
    ``bands``: ``(t, nodes (m, 3))``; ``obstacles``: ``(t, ObstacleSet)`` whenever it changed;
    ``statuses``: ``(t, source, text)`` status changes (controller, planner, drive);
    ``setpoints``: ``(t, p (3,), R (3, 3))`` the TCP setpoint the controller used at t
    (with its time scaling near obstacles the trajectory clock lags the wall clock);
    ``drive``: ``(t, effort (12,) [N | N m], pressures (12, 2) [Pa])`` of a plant that measures them.
    """

    scenario: str = ''
    t_state: list = field(default_factory=list)
    q: list = field(default_factory=list)
    qd: list = field(default_factory=list)
    trajectories: list = field(default_factory=list)
    bands: list = field(default_factory=list)
    obstacles: list = field(default_factory=list)
    statuses: list = field(default_factory=list)
    setpoints: list = field(default_factory=list)
    drive: list = field(default_factory=list)
    #: setpoints further apart than this [s] are not interpolated (a pause in the stream)
    max_setpoint_gap: float = 0.2
    _sp_times: np.ndarray | None = field(default=None, repr=False)

    def add_state(self, t: float, q: np.ndarray, qd: np.ndarray) -> None:
        """Append one joint state sample."""
        self.t_state.append(float(t))
        self.q.append(np.array(q, dtype=float))
        self.qd.append(np.array(qd, dtype=float))

    def end_at(self, t: float) -> None:
        """The run ends at ``t`` [s]: joint-state and drive samples after it are dropped (e.g. a
        recording's shutdown, after the controller's last command)."""
        keep = [i for i, ts in enumerate(self.t_state) if ts <= t]
        self.t_state = [self.t_state[i] for i in keep]
        self.q = [self.q[i] for i in keep]
        self.qd = [self.qd[i] for i in keep]
        self.drive = [d for d in self.drive if d[0] <= t]

    def add_drive(self, t: float, effort: np.ndarray, pressures: np.ndarray | None) -> None:
        """Append one sample of the actuator forces and chamber pressures."""
        self.drive.append((float(t), np.array(effort, dtype=float),
                           None if pressures is None else np.array(pressures, dtype=float)))

    def add_status(self, t: float, source: str, text: str) -> None:
        """Append a status when it differs from that source's previous one."""
        for _, src, prev in reversed(self.statuses):
            if src == source:
                if prev == text:
                    return
                break
        self.statuses.append((float(t), source, str(text)))

    def add_obstacles(self, t: float, world: ObstacleSet) -> None:
        """Append an obstacle snapshot (the set is copied)."""
        self.obstacles.append((float(t), world.copy()))

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(t (n,), q (n, 12), qd (n, 12))`` as arrays, sorted by time."""
        t = np.asarray(self.t_state, dtype=float)
        order = np.argsort(t, kind='stable')
        return t[order], np.asarray(self.q, dtype=float).reshape(-1, 12)[order], \
            np.asarray(self.qd, dtype=float).reshape(-1, 12)[order]

    def obstacles_at(self, t: float) -> ObstacleSet:
        """The last obstacle snapshot at or before ``t`` (empty set before the first)."""
        best = ObstacleSet()
        for ts, world in self.obstacles:
            if ts <= t:
                best = world
            else:
                break
        return best

    def add_setpoint(self, t: float, p: np.ndarray, rot: np.ndarray) -> None:
        """Append the setpoint the controller used at ``t``."""
        self.setpoints.append((float(t), np.array(p, dtype=float), np.array(rot, dtype=float)))

    def setpoint_at(self, t: float):
        """``(p, R)`` of the controller's setpoint at ``t``, or None before the first.

        With logged setpoints: interpolated between the two around t (position
        linearly, rotation along the geodesic :math:`R_i\\exp(\\alpha\\log(R_i^T R_{i+1}))`),
        held after the last; without: the last received trajectory sampled at t.
        """
        if not self.setpoints:
            traj = self.trajectory_at(t)
            if traj is None:
                return None
            state = traj.state_at(t)
            return state.p, state.R
        if self._sp_times is None or len(self._sp_times) != len(self.setpoints):
            self._sp_times = np.array([s[0] for s in self.setpoints])
        times = self._sp_times
        i = int(np.searchsorted(times, t, side='right')) - 1
        if i < 0:
            return None
        _, p0, r0 = self.setpoints[i]
        if i + 1 >= len(times) or times[i + 1] - times[i] > self.max_setpoint_gap:
            return p0, r0
        _, p1, r1 = self.setpoints[i + 1]
        alpha = (t - times[i]) / (times[i + 1] - times[i])
        return p0 + alpha * (p1 - p0), r0 @ exp_so3(alpha * log_so3(r0.T @ r1))

    def trajectory_at(self, t: float):
        """The trajectory the controller follows at ``t``: the last one received by then."""
        best = None
        for ts, traj in self.trajectories:
            if ts <= t:
                best = traj
            else:
                break
        return best
