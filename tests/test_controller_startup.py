"""Start-up of the controller: commands before the first measurement never become its reference."""
import numpy as np

from boom_core.control import Controller, ControlStatus
from boom_core.world.proximity import no_obstacles
from boom_core.robot.model import load_model


def test_first_valid_measurement_initialises_the_reference_after_stale_start():
    model = load_model()
    ctrl = Controller(model)
    sensors = no_obstacles(len(model.sensors))
    dt = 0.002
    for _k in range(50):                      # no joint states yet: STALE_INPUT, placeholder command
        out = ctrl.step(None, None, None, sensors, dt)
        assert out.status is ControlStatus.STALE_INPUT and out.placeholder
    q = np.array(model.q_home)
    q[6] += 0.5                              # the boom is far from home (slewed by 0.5 rad)
    out = ctrl.step(q, np.zeros(12), None, sensors, dt)
    assert out.status is ControlStatus.HOLD and not out.placeholder
    np.testing.assert_allclose(out.q_cmd, q, atol=1e-9)
    np.testing.assert_allclose(out.qd_cmd, 0.0, atol=1e-9)
