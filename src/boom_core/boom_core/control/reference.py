"""The controller's reference state and the integration of its command.

The command is integrated over the period from the *reference* (previous command) state,
:math:`\\dot q_{cmd} = \\dot q_{ref} + \\ddot q\\,dt`, :math:`q_{cmd} = q_{ref} + (\\dot q_{ref} + \\dot q_{cmd}) dt/2`,
with a drift correction of the reference towards the measurement (time constant ``drift_time``,
lead bounded by ``max_lead``). A lagging hydraulic drive then receives a smooth, consistent
(q, qd, qdd) reference instead of one that restarts at its own lagging position; with a perfect
drive reference and measurement coincide.
"""
from __future__ import annotations

import math

import numpy as np

from boom_core.control.params import ControllerParams
from boom_core.robot.model import BoomModel


class Reference:
    """The stacked reference :math:`x_{ref} = [q_{ref}; \\dot q_{ref}]` (24,) (None before the first
    valid measurement) and its integration within the model limits."""

    def __init__(self, model: BoomModel):
        self.model = model
        self._lo = np.concatenate((model.q_min, -model.qd_max))
        self._hi = np.concatenate((model.q_max, model.qd_max))
        self._neg_qd_max = -model.qd_max
        self.x: np.ndarray | None = None

    def configure(self, params: ControllerParams) -> None:
        """``drift_time`` and ``max_lead`` (the reference itself is kept)."""
        self.drift_time = params.drift_time
        #: drift correction lead of the stacked state: max_lead on q, none on qd
        self._lead = np.concatenate((np.full(12, params.max_lead), np.full(12, np.inf)))

    def reset(self) -> None:
        self.x = None

    def track(self, x: np.ndarray, dt: float) -> None:
        """Drift correction towards the measurement :math:`x = [q; \\dot q]`:
        :math:`x_{ref} \\leftarrow x_{ref} + \\min(1, dt/\\tau)(x - x_{ref})`, then
        :math:`|q_{ref} - q| \\le` ``max_lead`` and the reference clipped into the limits.
        The first valid measurement initialises the reference."""
        lo, hi = self._lo, self._hi
        if self.x is None:
            self.x = np.minimum(np.maximum(x, lo), hi)
            return
        ref = self.x
        ref = ref + min(1.0, dt / self.drift_time) * (x - ref)
        lead = self._lead
        ref = np.minimum(np.maximum(ref, x - lead), x + lead)
        self.x = np.minimum(np.maximum(ref, lo), hi)

    def snap(self, x: np.ndarray) -> None:
        """The reference becomes the measurement :math:`x = [q; \\dot q]` (clipped into the limits): a
        drive that does not follow its commands (path tolerance stop) must not find them up to
        ``max_lead`` ahead when it works again -- it would lurch there."""
        self.x = np.minimum(np.maximum(x, self._lo), self._hi)

    def placeholder(self) -> None:
        """Without any valid measurement: the home configuration at rest, to brake from (never a
        reference: :meth:`reset` after the brake, so the first valid measurement initialises it)."""
        m = self.model
        self.x = np.concatenate((np.clip(m.q_home, m.q_min, m.q_max), np.zeros(12)))

    def integrate(self, qdd: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                  dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """(q_cmd, qd_cmd, qdd, non_finite): ``qdd`` clipped into the box [lo, hi] and integrated over
        dt from the reference, which becomes the command.

        The box keeps :math:`|\\ddot q| \\le \\ddot q_{max}` and :math:`|\\dot q_{ref} + \\ddot q\\,dt| \\le
        \\dot q_{max}` (:func:`boom_core.control.limits.acceleration_bounds`), so the velocity clip
        below only removes round-off and the returned qdd is the one integrated into qd; the position
        clip holds an axis at its end stop when even full braking cannot keep it inside (then q_cmd
        is not the integral). A non-finite qdd (NaN/inf, or an absurd > 1e154 entry) is zeroed first
        (``non_finite`` True): nothing non-finite or outside the limits is ever returned."""
        m = self.model
        non_finite = not math.isfinite(qdd @ qdd)
        if non_finite:
            qdd = np.nan_to_num(qdd, nan=0.0, posinf=0.0, neginf=0.0)
        ref = self.x
        q_ref, qd_ref = ref[:12], ref[12:]
        qdd = np.minimum(np.maximum(qdd, lo), hi)
        qd_cmd = np.minimum(np.maximum(qd_ref + qdd * dt, self._neg_qd_max), m.qd_max)
        q_cmd = np.minimum(np.maximum(q_ref + (qd_ref + qd_cmd) * (0.5 * dt), m.q_min), m.q_max)
        self.x = np.concatenate((q_cmd, qd_cmd))     # a copy: the returned arrays are the caller's
        return q_cmd, qd_cmd, qdd, non_finite
