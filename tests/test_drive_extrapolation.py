"""The drive follows a command as a trajectory point: extrapolation, its horizon and the drive states."""
import math

import numpy as np
from boom_core.plant.base import DriveCommand, extrapolate_command
from boom_core.robot.model import load_model
from hydraulic_drive_sim.drive_node import DriveMode, drive_mode


def test_extrapolation_is_the_constant_acceleration_motion_and_stays_inside_the_limits():
    m = load_model()
    q = np.array(m.q_home)
    qd = 0.3 * m.qd_max * np.sign(np.arange(12) % 2 - 0.5)
    qdd = 0.2 * np.asarray(m.qdd_max)
    cmd = DriveCommand(q=q, qd=qd, qdd=qdd)
    # integrating qd(t) = qd + qdd t numerically gives the extrapolated position (independent check)
    tau, n = 0.04, 4000
    t = np.linspace(0.0, tau, n + 1)
    v = qd[None] + qdd[None] * t[:, None]
    q_num = q + np.trapezoid(v, t, axis=0)
    out = extrapolate_command(cmd, tau, m.q_min, m.q_max, m.qd_max)
    np.testing.assert_allclose(out.q, q_num, atol=1e-12)
    np.testing.assert_allclose(out.qd, qd + qdd * tau)
    assert extrapolate_command(cmd, 0.0, m.q_min, m.q_max, m.qd_max) is cmd
    far = extrapolate_command(cmd, 100.0, m.q_min, m.q_max, m.qd_max)
    assert np.all(far.q <= m.q_max) and np.all(far.q >= m.q_min) and np.all(np.abs(far.qd) <= m.qd_max)


def test_a_late_command_is_running_within_the_horizon_late_past_it_and_timeout_past_the_timeout():
    assert drive_mode(False, True, 0.01, 0.1, 0.05) is DriveMode.RUNNING
    assert drive_mode(False, True, 0.06, 0.1, 0.05) is DriveMode.LATE
    assert drive_mode(False, True, 0.2, 0.1, 0.05) is DriveMode.TIMEOUT
    assert drive_mode(False, False, 0.0, 0.1, 0.05) is DriveMode.HOLD
    assert drive_mode(True, True, 0.0, 0.1, 0.05) is DriveMode.STOPPED
    assert drive_mode(False, True, 5.0, 0.0, math.inf) is DriveMode.RUNNING   # timeout disabled
