"""The simulated boom's state kept in a file, so that a restarted drive process resumes where the boom was.

A physical boom stays where it is when its drive computer restarts; the simulated one lives in the
drive process and would restart at the scenario's start. :class:`StateFile` keeps the latest
simulated state in a memory-mapped file (``float64`` record: magic, wall time [s since the epoch],
q (12) [m | rad]): each save is a store into the page cache, which survives a SIGKILL of the
process (not a power loss of the machine). :func:`resume_state` reads it back and accepts it only
when it is recent (younger than ``max_age`` s: a file of an earlier run is not the boom's state)
and plausible (right size, finite, inside the limits within ``tolerance``).
"""
from __future__ import annotations

import math
import os
import pathlib

import numpy as np

#: first value of a record (tells a state file from any other file of the right size)
MAGIC = 0x5354415445  # 'STATE'
N_JOINTS = 12
RECORD = 2 + N_JOINTS  # magic, wall time, q


class StateFile:
    """Writer of the state record at ``path`` (created, parent directories too)."""

    def __init__(self, path: str | os.PathLike):
        self.path = pathlib.Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._map = np.memmap(self.path, dtype=np.float64, mode='w+', shape=(RECORD,))
        self._map[0] = 0.0                   # no valid record until the first save

    def save(self, wall_time: float, q: np.ndarray) -> None:
        """Store the state ``q`` (12,) at ``wall_time`` [s since the epoch] (a kill in the middle of a
        save leaves values of two consecutive steps: one step apart at most)."""
        self._map[2:] = q
        self._map[1] = wall_time
        self._map[0] = MAGIC

    def close(self) -> None:
        self._map.flush()
        del self._map


def resume_state(path: str | os.PathLike, now: float, max_age: float, q_min: np.ndarray,
                 q_max: np.ndarray, tolerance: float) -> tuple[np.ndarray | None, str]:
    """``(q, why)``: the saved state when the file at ``path`` holds a valid record saved at most
    ``max_age`` s before ``now`` (wall time [s]) with every position inside [q_min - tolerance,
    q_max + tolerance]; else ``(None, the reason)``."""
    p = pathlib.Path(path)
    try:
        raw = np.fromfile(p, dtype=np.float64)
    except (OSError, ValueError) as exc:
        return None, f'{p}: not readable ({exc})'
    if raw.shape != (RECORD,) or raw[0] != MAGIC:
        return None, f'{p}: not a state record ({raw.size * 8} bytes)'
    t, q = float(raw[1]), raw[2:].copy()
    age = now - t
    if not math.isfinite(age) or not np.all(np.isfinite(q)):
        return None, f'{p}: non-finite values'
    if age > max_age or age < -1.0:
        return None, f'{p}: saved {age:.1f} s ago (only a state younger than {max_age} s is the boom\'s)'
    out = (q < q_min - tolerance) | (q > q_max + tolerance)
    if out.any():
        return None, f'{p}: position {int(np.argmax(out))} = {float(q[np.argmax(out)])} is outside the limits'
    return np.clip(q, q_min, q_max), f'{p}: saved {age:.3f} s ago'
