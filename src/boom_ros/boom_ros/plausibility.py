"""Physical plausibility of joint values: what the boom can be, and how fast it can get there.

A finite, well-formed message can still be impossible: a foreign node's /joint_states with 1e6 m
strokes, or a /drive/command that jumps a metre in a period. :class:`JointPlausibility` refuses,
for each consumer (nodes, ``boom report``, ``boom replay``), a sample whose

* positions lie outside the limits by more than ``position_tolerance``:
  :math:`q_i < q_{min,i} - \\epsilon` or :math:`q_i > q_{max,i} + \\epsilon`;
* velocities (when given) exceed ``rate_factor`` times the velocity limit:
  :math:`|\\dot q_i| > f\\,\\dot q_{max,i} + \\epsilon` (the drive's valves saturate at ~1.2x the limit);
* positions moved more since the last *accepted* sample than any actuator can in that time:
  :math:`|q_i - q_{last,i}| > f\\,\\dot q_{max,i}\\,\\Delta t + \\epsilon`, :math:`\\Delta t` = the
  consumer's time between the two [s] (its clock, not the message stamps, which a foreign node may set).

Units: m for s1..s6, rad for beta1..beta6, per s for velocities. The bound grows with the time since
the last accepted sample, so a real relocation (a restarted drive) is accepted after a while rather
than refused forever. A refusal returns the reason, naming the joint and the value.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from boom_core.robot.model import JOINT_NAMES

#: default position tolerance beyond the limits [m | rad] (sensor offsets, calibration)
POSITION_TOLERANCE = 0.05
#: default factor on the velocity limit for the largest plausible speed [-]
RATE_FACTOR = 2.0


@dataclass
class JointPlausibility:
    """Gate of one consumer of joint values; ``check`` accepts (None) or refuses (the reason).

    ``q_min``, ``q_max``, ``qd_max`` (12,) the model limits; ``position_tolerance`` [m | rad];
    ``rate_factor`` [-]; ``refused`` counts refusals.
    """

    q_min: np.ndarray
    q_max: np.ndarray
    qd_max: np.ndarray
    position_tolerance: float = POSITION_TOLERANCE
    rate_factor: float = RATE_FACTOR
    names: tuple[str, ...] = JOINT_NAMES
    refused: int = 0
    _last: tuple[float, np.ndarray] | None = field(default=None, repr=False)

    @classmethod
    def of(cls, model, **kwargs) -> JointPlausibility:
        """The gate of a :class:`boom_core.robot.model.BoomModel`'s limits."""
        return cls(np.asarray(model.q_min, float), np.asarray(model.q_max, float),
                   np.asarray(model.qd_max, float), **kwargs)

    def reset(self, t: float | None = None, q=None) -> None:
        """Forget the last accepted sample (or set it: ``q`` at time ``t``)."""
        self._last = None if q is None else (float(t), np.array(q, dtype=float))

    def reason(self, t: float, q: np.ndarray, qd: np.ndarray | None = None) -> str | None:
        """Why (q, qd) at the consumer's time ``t`` [s] is impossible, or None (nothing is updated)."""
        tol = self.position_tolerance
        out = (q < self.q_min - tol) | (q > self.q_max + tol)
        if out.any():
            i = int(np.argmax(out))
            return (f'position[{self.names[i]}] = {float(q[i])!r} is outside the limits '
                    f'[{float(self.q_min[i])}, {float(self.q_max[i])}] by more than {tol}')
        vmax = self.rate_factor * self.qd_max
        if qd is not None:
            fast = np.abs(qd) > vmax + tol
            if fast.any():
                i = int(np.argmax(fast))
                return (f'velocity[{self.names[i]}] = {float(qd[i])!r} exceeds {self.rate_factor} x the '
                        f'limit {float(self.qd_max[i])}')
        if self._last is not None:
            t_last, q_last = self._last
            dt = abs(float(t) - t_last) if math.isfinite(t) else math.inf
            jump = np.abs(q - q_last) > vmax * dt + tol
            if jump.any():
                i = int(np.argmax(jump))
                return (f'position[{self.names[i]}] moved {float(q[i] - q_last[i]):+.4g} in {dt:.4g} s since '
                        f'the last accepted value (at most {float(vmax[i] * dt + tol):.4g} is possible)')
        return None

    def check(self, t: float, q: np.ndarray, qd: np.ndarray | None = None) -> str | None:
        """:meth:`reason`; an accepted sample becomes the last one, a refused one is counted."""
        why = self.reason(t, q, qd)
        if why is None:
            self._last = (float(t), np.array(q, dtype=float))
        else:
            self.refused += 1
        return why
