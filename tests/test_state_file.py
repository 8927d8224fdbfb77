"""boom_core.plant.persist: a restarted drive resumes the simulated boom where it was."""
import os
import signal
import subprocess
import sys
import time

import numpy as np
from boom_core.plant.persist import StateFile, resume_state
from boom_core.robot.model import load_model

MODEL = load_model()
TOL = 0.05   # [m | rad] beyond the limits


def test_a_saved_state_is_resumed_while_recent_and_refused_when_old(tmp_path):
    f = tmp_path / 'sub' / 'drive.state'
    sf = StateFile(f)
    q = 0.5 * (MODEL.q_min + MODEL.q_max)
    sf.save(1000.0, q)
    got, why = resume_state(f, 1002.0, 10.0, MODEL.q_min, MODEL.q_max, TOL)
    np.testing.assert_array_equal(got, q)
    assert 'saved 2.000 s ago' in why
    got, why = resume_state(f, 1011.0, 10.0, MODEL.q_min, MODEL.q_max, TOL)
    assert got is None and 'younger than 10.0 s' in why
    sf.close()


def test_no_record_garbage_and_impossible_positions_are_refused(tmp_path):
    f = tmp_path / 'drive.state'
    StateFile(f)                                       # created, nothing saved yet
    assert resume_state(f, 0.0, 10.0, MODEL.q_min, MODEL.q_max, TOL)[0] is None
    (tmp_path / 'other').write_bytes(b'x' * 112)
    assert 'not a state record' in resume_state(tmp_path / 'other', 0.0, 10.0, MODEL.q_min, MODEL.q_max, TOL)[1]
    assert 'not readable' in resume_state(tmp_path / 'missing', 0.0, 10.0, MODEL.q_min, MODEL.q_max, TOL)[1]
    sf = StateFile(f)
    q = MODEL.q_max.copy()
    q[3] += 1.0
    sf.save(5.0, q)
    got, why = resume_state(f, 5.0, 10.0, MODEL.q_min, MODEL.q_max, TOL)
    assert got is None and 'position 3' in why
    q[3] = np.nan
    sf.save(5.0, q)
    assert 'non-finite' in resume_state(f, 5.0, 10.0, MODEL.q_min, MODEL.q_max, TOL)[1]


def test_the_state_survives_a_sigkill_of_the_writer(tmp_path):
    """The writer process saves in a loop and is killed with SIGKILL: the file holds its last state."""
    f = tmp_path / 'drive.state'
    code = (f'import time, numpy as np\nfrom boom_core.plant.persist import StateFile\n'
            f's = StateFile({str(f)!r})\ni = 0\n'
            f'while True:\n    i += 1\n    s.save(time.time(), np.full(12, 0.1) + 1e-9 * i)\n')
    p = subprocess.Popen([sys.executable, '-c', code])
    try:
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and resume_state(f, time.time(), 10.0, MODEL.q_min - 1,
                                                           MODEL.q_max + 1, TOL)[0] is None:
            time.sleep(0.05)
    finally:
        os.kill(p.pid, signal.SIGKILL)
        p.wait()
    got, why = resume_state(f, time.time(), 10.0, MODEL.q_min - 1, MODEL.q_max + 1, TOL)
    assert got is not None, why
    assert np.all(np.abs(got - 0.1) < 1e-2)
