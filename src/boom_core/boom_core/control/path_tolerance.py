"""Path tolerances: the controller notices a trajectory it cannot follow and stops instead of chasing it
(joint_trajectory_controller's path tolerances are the model).

Each tracking step (a setpoint, not HOLD, not manual) is *beyond tolerance* when the TCP position
error exceeds ``path_tolerance_position`` [m], the orientation error ``path_tolerance_orientation``
[rad], or any coordinate's reference lead :math:`|q_{ref} - q|` ``path_tolerance_joint`` [m | rad]
(a tolerance of 0 is not checked). Beyond tolerance for longer than ``path_tolerance_time`` [s] (0:
never) without converging -- the largest error as a multiple of its tolerance has not halved within
that window, so a step setpoint that the PD approaches (critically damped: halved after
0.84 s from rest) does not count, a trajectory running away from a stuck axis does -- trips the
monitor: the controller stops in a controlled way (the trajectory clock stops, the TCP brakes to
rest and is held there, the nullspace avoidance stays active) and reports
PATH_TOLERANCE_VIOLATED. The stop is latched until a setpoint arrives that is within the position
and orientation tolerances of the measured TCP (e.g. a new plan starting where the boom stopped) or
the controller is reset. "Arrives": a setpoint other than the one the boom stopped at (the stopped
trajectory clock repeats that one; the braking boom can coast into its tolerance, and following the
same trajectory again would only trip again: lockstep `paper` with beta1 stuck, the stop cleared and
tripped every 2 s once the PD was stiff enough to brake within 0.1 m of it).
"""
from __future__ import annotations

from boom_core.control.params import ControllerParams


class PathTolerance:
    """The monitor of one controller (module docstring); keeps the time beyond tolerance and the latch."""

    def __init__(self):
        self.reset()

    def configure(self, params: ControllerParams) -> None:
        self.pos, self.rot = params.path_tolerance_position, params.path_tolerance_orientation
        self.joint, self.time = params.path_tolerance_joint, params.path_tolerance_time

    def reset(self) -> None:
        self.elapsed = 0.0
        self.start = 0.0
        self.tripped = False
        self.stopped_at: float | None = None       # the trajectory time of the setpoint at the trip

    def _excess(self, pos_error: float, rot_error: float, lead: float) -> tuple[float, str]:
        """The largest error as a multiple of its tolerance (> 1: beyond), and which one it is."""
        worst, what = 0.0, ''
        for err, tol, name in ((pos_error, self.pos, 'TCP position error'), (rot_error, self.rot, 'TCP orientation error'),
                               (lead, self.joint, 'reference lead')):
            if tol > 0.0 and err / tol > worst:
                worst, what = err / tol, f'{name} {err:.4f} > {tol}'
        return worst, what

    def update(self, pos_error: float, rot_error: float, lead: float, dt: float,
               setpoint_time: float | None = None) -> str | None:
        """One tracking step with its errors [m], [rad], the largest reference lead [m | rad] and the
        trajectory time of the setpoint [s] (None: unknown, every setpoint counts as a new one);
        returns the reason while the monitor is tripped (latched), else None."""
        if self.time <= 0.0:
            return None
        if self.tripped:
            new = setpoint_time is None or setpoint_time != self.stopped_at
            if new and (self.pos <= 0.0 or pos_error <= self.pos) and (self.rot <= 0.0 or rot_error <= self.rot):
                self.reset()        # a new setpoint within tolerance of where the boom is: follow it
                return None
            return self.reason
        excess, what = self._excess(pos_error, rot_error, lead)
        if excess <= 1.0:
            self.elapsed = 0.0
            return None
        if self.elapsed == 0.0:
            self.start = excess
        self.elapsed += dt
        if self.elapsed > self.time:
            if excess <= 0.5 * self.start:   # converging (e.g. towards a step setpoint): a new window
                self.elapsed, self.start = dt, excess
                return None
            self.tripped = True
            self.stopped_at = setpoint_time
            self.reason = (f'{what} for {self.elapsed:.2f} s > path_tolerance_time {self.time} s '
                           f'without halving ({self.start:.2f} -> {excess:.2f} x tolerance)')
            return self.reason
        return None
