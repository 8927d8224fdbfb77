"""Test session set-up shared by every test module.

* puts every ``src/<pkg>`` on ``sys.path`` (and on ``PYTHONPATH`` for node
  processes the tests start), so the tests always run the working tree;
* gives the whole test run its own ``ROS_DOMAIN_ID`` and LOCALHOST discovery,
  so parallel runs on one machine do not see each other's nodes.
"""
import os
import pathlib
import signal
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
SRC_DIRS = sorted(str(p) for p in (ROOT / 'src').iterdir() if (p / 'package.xml').exists())
for _d in reversed(SRC_DIRS):
    if _d not in sys.path:
        sys.path.insert(0, _d)
os.environ['PYTHONPATH'] = os.pathsep.join(SRC_DIRS + [os.environ.get('PYTHONPATH', '')]).rstrip(os.pathsep)
os.environ.setdefault('ROS_DOMAIN_ID', str(100 + os.getpid() % 100))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
os.environ['PYTHONUNBUFFERED'] = '1'
# a suite started from a non-interactive shell in the background inherits SIGINT ignored, and so would
# every child process (an ignored signal survives exec): stopping a child with SIGINT would then not
# work. A caught signal is reset to the default in a child at exec.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)
if 'AMENT_PREFIX_PATH' not in os.environ:
    os.environ['AMENT_PREFIX_PATH'] = sys.prefix


import pytest  # noqa: E402  (after the path set-up above)


@pytest.fixture(scope='session')
def model():
    """The robot description of config/boom.yaml (read-only, shared by every test)."""
    from boom_core.robot.model import load_model
    return load_model()


@pytest.fixture(scope='module')
def kin(model):
    """A Kinematics of the shared model (stateful: one per test module)."""
    from boom_core.robot.kinematics import Kinematics
    return Kinematics(model)


@pytest.fixture
def tiny_scenario(tmp_path, model):
    """A short slew (beta1 +0.15 rad, s2 -0.1 m) from home as a scenario file; no obstacles (they come
    from the topic). (path, q_start, q_goal)."""
    import numpy as np
    import yaml
    q0 = np.array(model.q_home)
    q1 = q0.copy()
    q1[6] += 0.15
    q1[1] -= 0.1
    path = tmp_path / 'tiny.yaml'
    path.write_text(yaml.safe_dump({'name': 'tiny', 'duration': 30.0, 'start': {'q': q0.tolist()},
                                    'goal': {'q': q1.tolist()}, 'obstacles': []}))
    return path, q0, q1


@pytest.fixture(autouse=True, scope='module')
def _no_process_outlives_its_module():
    """Processes a test module started and did not stop (e.g. a test failed first) are stopped
    when the module ends (module scope: module-wide node fixtures keep their processes)."""
    yield
    from harness import stop_leftovers
    stop_leftovers()


def pytest_sessionfinish(session, exitstatus):
    """Fast DDS segments the test processes left in /dev/shm (unmapped by any live process) go."""
    from boom_tools.process import remove_stale_shm
    remove_stale_shm()
