"""The joint-limit box of one step: position (with braking distance), velocity and acceleration
limits as a box :math:`[\\ddot q_{lo}, \\ddot q_{hi}]` on the joint accelerations, which
:func:`boom_core.control.redundancy.solve_saturated` (SNS) enforces on eq. 3's solution.

:class:`LimitBox` is the controller's unit: the box at its reference state, with a cached interior
test that skips the braking terms far from every limit.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from boom_core.robot.model import BoomModel


def acceleration_bounds(q: np.ndarray, qd: np.ndarray, q_min: np.ndarray, q_max: np.ndarray,
                        qd_max: np.ndarray, qdd_max: np.ndarray, dt: float,
                        brake_fraction: float) -> tuple[np.ndarray, np.ndarray]:
    """Box :math:`[\\ddot q_{lo}, \\ddot q_{hi}]` keeping position, velocity and acceleration in limits.

    With :math:`\\dot q^+ = \\dot q + \\ddot q\\,dt` and :math:`q^+ = q + (\\dot q + \\dot q^+)dt/2`
    the next velocity must satisfy

    * :math:`|\\dot q^+| \\le \\dot q_{max}` (velocity limit);
    * :math:`q^+ \\le q_{max}`, i.e. :math:`\\dot q^+ \\le 2(q_{max}-q)/dt - \\dot q` (no overshoot in one period);
    * braking distance: :math:`\\dot q^+ \\le \\sqrt{2 a_b (q_{max} - q - \\max(\\dot q,0)dt)}` with
      :math:`a_b` = ``brake_fraction`` :math:`\\ddot q_{max}`, so that the axis can still stop before
      the limit (the margin :math:`1 - a_b/\\ddot q_{max}` absorbs the discretisation);

    and symmetrically at :math:`q_{min}`. The resulting interval is clipped into the
    acceleration box :math:`|\\ddot q| \\le \\ddot q_{max}` (physical, always kept); if it lies
    outside, the nearest admissible acceleration (full braking) is both bounds. Beyond a limit the
    braking term turns negative and drives the axis back. Shapes (n,) [m/s^2 or rad/s^2].
    Computed for both limits at once on the mirrored pair (x, xd, x_max) = (q, qd, q_max) and
    (-q, -qd, -q_min): row 0 gives the upper bound, row 1 minus the lower one.
    """
    return AccelerationBox.of(q_min, q_max, qd_max, qdd_max, brake_fraction).bounds(q, qd, dt)


@dataclass(frozen=True, eq=False)
class AccelerationBox:
    """The constants of :func:`acceleration_bounds` for one set of limits (built once per controller).

    ``room0`` (2, n) = [q_max; -q_min], ``a_b2`` = 2 ``brake_fraction`` qdd_max, ``qd_max``, ``qdd_max``
    and ``neg_qdd_max`` (n,) each; ``stop_room`` (n,) = :math:`\\dot q_{max}^2 / a_{b2}` (1 + 1e-9), the
    braking distance from full speed.
    """

    room0: np.ndarray
    a_b2: np.ndarray
    qd_max: np.ndarray
    qdd_max: np.ndarray
    neg_qdd_max: np.ndarray
    stop_room: np.ndarray

    @classmethod
    def of(cls, q_min, q_max, qd_max, qdd_max, brake_fraction: float) -> AccelerationBox:
        qdd_max, qd_max = np.asarray(qdd_max, dtype=float), np.asarray(qd_max, dtype=float)
        a_b2 = 2.0 * brake_fraction * qdd_max
        return cls(np.array((q_max, -np.asarray(q_min, dtype=float))), a_b2, qd_max, qdd_max, -qdd_max,
                   qd_max * qd_max / a_b2 * (1.0 + 1e-9))

    def bounds(self, q: np.ndarray, qd: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) (n,) each, see :func:`acceleration_bounds`.

        Far from both limits, room :math:`\\ge \\dot q_{max}^2/a_{b2} + (\\dot q_{max} + |\\dot q|)\\,dt` on
        every axis, the braking and overshoot terms are both at least :math:`\\dot q_{max}` (the
        brake room is then :math:`\\ge \\dot q_{max}^2/a_{b2}`, and :math:`2\\,room/dt - \\dot x \\ge \\dot q_{max}`),
        so the velocity bounds are :math:`\\pm\\dot q_{max}` exactly and the square roots are skipped.
        """
        room = self.room0 - _MIRROR * q                            # distance to the limit ahead, (2, n)
        xd = _MIRROR * qd
        if not np.count_nonzero(room < (np.abs(qd) + self.qd_max) * dt + self.stop_room):
            acc = np.minimum(np.maximum((self.qd_max - xd) * (1.0 / dt), self.neg_qdd_max), self.qdd_max)
            return -acc[1], acc[0]
        brake_room = room - np.maximum(xd * dt, 0.0)
        v_brake = np.copysign(np.sqrt(self.a_b2 * np.abs(brake_room)), brake_room)
        v = np.minimum(np.minimum(self.qd_max, v_brake), (2.0 / dt) * room - xd)     # [vmax; -vmin]
        if np.count_nonzero(v[0] + v[1] < 0.0):                  # vmin > vmax: meet in the middle
            bad = v[0] + v[1] < 0.0
            mid = 0.5 * (v[0] - v[1])
            v = np.array((np.where(bad, mid, v[0]), np.where(bad, -mid, v[1])))
        acc = np.minimum(np.maximum((v - xd) * (1.0 / dt), self.neg_qdd_max), self.qdd_max)
        return -acc[1], acc[0]


#: row signs of the mirrored (upper limit, lower limit) pair in :func:`acceleration_bounds`
_MIRROR = np.array([[1.0], [-1.0]])



class LimitBox:
    """The box at the reference state :math:`x_{ref} = [q_{ref}; \\dot q_{ref}]` (24,) for a period dt.

    ``bounds(ref, dt)`` = (lo, hi, interior): :meth:`AccelerationBox.bounds` at the reference, and
    whether the reference is interior (:meth:`interior_test`); for an interior reference the box is
    the velocity bound alone, :math:`\\ddot q_{hi} = \\min((\\dot q_{max} - \\dot q)/dt, \\ddot q_{max})`
    and :math:`\\ddot q_{lo} = -\\min((\\dot q_{max} + \\dot q)/dt, \\ddot q_{max})` (the other clip is
    inactive). Built once per parameter set (``brake_fraction``, ``max_lead``).
    """

    def __init__(self, model: BoomModel, brake_fraction: float, max_lead: float):
        self.model = model
        self.box = AccelerationBox.of(model.q_min, model.q_max, model.qd_max, model.qdd_max, brake_fraction)
        self.max_lead = max_lead
        self._interior: tuple[float, np.ndarray, np.ndarray] | None = None    # (dt_c, centre, half)

    def interior_test(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(centre, half width) (24,) each: a reference with :math:`|x_{ref} - centre| \\le` half width
        everywhere is far from every position limit and has :math:`|\\dot q_{ref}| \\le \\dot q_{max}`.

        "Far": room to each limit :math:`\\ge 2\\dot q_{max} dt_c + \\dot q_{max}^2/a_{b2}` with a cached
        :math:`dt_c \\ge dt` (the condition of :meth:`AccelerationBox.bounds` under which its bounds
        are the velocity bounds alone, for any :math:`|\\dot q| \\le \\dot q_{max}`) and :math:`\\ge`
        ``max_lead`` (then the measured q, within ``max_lead`` of the clipped reference, is inside
        its limits too)."""
        if self._interior is None or dt > self._interior[0]:
            # computed for a period 25 % above this one: a larger period's margin holds for every
            # shorter one, so the node's measured, jittering periods reuse it
            m, dt_c = self.model, 1.25 * dt
            margin = np.maximum(2.0 * m.qd_max * dt_c + self.box.stop_room, self.max_lead) * (1.0 + 1e-9)
            centre = np.concatenate((0.5 * (m.q_max + m.q_min), np.zeros(12)))
            half = np.concatenate((0.5 * (m.q_max - m.q_min) - margin, m.qd_max))
            self._interior = (dt_c, centre, half)
        return self._interior[1], self._interior[2]

    def bounds(self, ref: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, bool]:
        """(lo, hi, interior) at the reference ``ref`` (24,) for the period ``dt`` [s] (class doc)."""
        centre, half = self.interior_test(dt)
        qd = ref[12:]
        if np.count_nonzero(np.abs(ref - centre) > half):
            return *self.box.bounds(ref[:12], qd, dt), False
        box, inv_dt = self.box, 1.0 / dt
        return (-np.minimum((box.qd_max + qd) * inv_dt, box.qdd_max),
                np.minimum((box.qd_max - qd) * inv_dt, box.qdd_max), True)

    def inside_limits(self, q: np.ndarray) -> bool:
        """True when every coordinate of q is within [q_min, q_max]."""
        return not (np.count_nonzero(q < self.model.q_min) or np.count_nonzero(q > self.model.q_max))
