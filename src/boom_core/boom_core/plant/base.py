"""The plant interface: what the lockstep simulation and the drive node need of a simulated boom.

A :class:`Plant` is the physical system below the controller (paper Fig. 9, last blocks): the
electro-hydraulic drives and, for a dynamic model, the boom they move. It is stateful and
advances on its own fixed integration grid:

* :meth:`Plant.reset` puts it at rest at a configuration ``q0`` (12,) in eq. 1 order;
* :meth:`Plant.advance` holds one :class:`DriveCommand` (or none: the valves close and the
  load is held) for the whole integration steps that fit into a duration, and returns the time
  it advanced (a remainder below one step is left for the next call, so a caller advancing to
  a clock time keeps the plant's grid whatever its own rate);
* :meth:`Plant.measure` reports what the boom's sensors see (:class:`PlantMeasurement`):
  positions, velocities and, where the model has them, actuator forces and chamber pressures;
* faults for tests (:class:`Fault`): a stuck or slowed actuator, a position-sensor offset.
  A fault is data; a plant asks :meth:`Plant.speed_factors` and :meth:`Plant.sensor_offsets`
  in its integration and measurement.

Implementations register in :data:`boom_core.plant.registry.PLANT_KINDS`.
"""
from __future__ import annotations

import abc
import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from boom_core.robot.model import JOINT_NAMES


@dataclass(frozen=True)
class DriveCommand:
    """One set point per actuator, shape (12,) each, eq. 1 order: ``q`` [m | rad], ``qd`` [per s]
    velocity feedforward, ``qdd`` [per s^2] acceleration feedforward, ``effort`` [N | N m] actuator
    force feedforward (None: not given; a plant without force control ignores it)."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    effort: np.ndarray | None = None


@dataclass(frozen=True)
class PlantMeasurement:
    """What the plant's sensors report at time ``t`` [s]: ``q``, ``qd`` (12,) [m | rad, per s];
    ``effort`` (12,) actuator force [N] or torque [N m] and ``pressures`` (12, 2) chamber pressures
    [Pa] (chamber A, chamber B) where the model has them, else None."""

    t: float
    q: np.ndarray
    qd: np.ndarray
    effort: np.ndarray | None = None
    pressures: np.ndarray | None = None

    def is_finite(self) -> bool:
        """Every reported value finite (a diverged model is never published to the graph)."""
        return all(v is None or bool(np.all(np.isfinite(v))) for v in (self.q, self.qd, self.effort, self.pressures))


class CommandStatus(enum.Enum):
    """Outcome of :func:`check_command` (a command is never an exception)."""

    OK = 'ok'
    CLAMPED = 'clamped'          # finite, some q outside the limits: clamped
    NON_FINITE = 'non_finite'    # NaN/inf anywhere: refused, valves close
    WRONG_SHAPE = 'wrong_shape'  # not 3 x (12,) (+ optional effort (12,)): refused, valves close
    NONE = 'none'                # no command: valves close


def check_command(command: DriveCommand | None, q_min: np.ndarray, q_max: np.ndarray) -> CommandStatus:
    """Classify ``command`` against the end stops: NONE, WRONG_SHAPE, NON_FINITE (refused), CLAMPED or OK."""
    if command is None:
        return CommandStatus.NONE
    n = np.shape(q_min)
    arrays = [np.asarray(command.q), np.asarray(command.qd), np.asarray(command.qdd)]
    if command.effort is not None:
        arrays.append(np.asarray(command.effort))
    if any(a.shape != n for a in arrays):
        return CommandStatus.WRONG_SHAPE
    if not all(np.isfinite(a).all() for a in arrays):
        return CommandStatus.NON_FINITE
    if (arrays[0] < q_min).any() or (arrays[0] > q_max).any():
        return CommandStatus.CLAMPED
    return CommandStatus.OK


class PlantError(ValueError):
    """Invalid plant configuration, initial state or fault; the message names the value."""


def initial_positions(q0, q_min: np.ndarray, q_max: np.ndarray, names: Sequence[str] = JOINT_NAMES,
                      error: type[ValueError] = PlantError) -> np.ndarray:
    """``q0`` as a float array (n,) inside ``[q_min, q_max]``; ``error`` naming the coordinate otherwise."""
    q = np.array(q0, dtype=float)
    n = len(names)
    if q.shape != (n,):
        raise error(f'initial positions: expected {n} values, got shape {q.shape}')
    for i, name in enumerate(names):
        if not math.isfinite(q[i]) or not q_min[i] <= q[i] <= q_max[i]:
            raise error(f'initial positions.{name}: {float(q[i])!r} is not finite or outside '
                        f'[{q_min[i]!r}, {q_max[i]!r}]')
    return q


# ------------------------------------------------------------------ faults

def actuator_index(actuator: int | str, names: Sequence[str] = JOINT_NAMES) -> int:
    """Index of an actuator given by name (``'s3'``) or index; :class:`PlantError` otherwise."""
    if isinstance(actuator, str):
        if actuator not in names:
            raise PlantError(f'actuator {actuator!r}: not one of {list(names)}')
        return list(names).index(actuator)
    if isinstance(actuator, bool) or not isinstance(actuator, (int, np.integer)) \
            or not 0 <= int(actuator) < len(names):
        raise PlantError(f'actuator {actuator!r}: expected a name or an index in [0, {len(names)})')
    return int(actuator)


@dataclass(frozen=True)
class Fault:
    """A fault of one actuator (name or index, eq. 1 order), injected with :meth:`Plant.inject`."""

    actuator: int | str

    def speed_factor(self) -> float:
        """Factor on the speed the actuator can reach [-] (1: unaffected)."""
        return 1.0

    def sensor_offset(self) -> float:
        """Offset added to the actuator's measured position [m | rad] (0: unaffected)."""
        return 0.0


@dataclass(frozen=True)
class StuckActuator(Fault):
    """The actuator does not move whatever its valve does (a jammed cylinder or motor)."""

    def speed_factor(self) -> float:
        return 0.0


@dataclass(frozen=True)
class SlowedActuator(Fault):
    """The actuator reaches only ``factor`` (in (0, 1]) of its speed (a worn pump, a clogged valve)."""

    factor: float = 0.5

    def __post_init__(self):
        if not (isinstance(self.factor, (int, float)) and 0.0 < self.factor <= 1.0):
            raise PlantError(f'SlowedActuator.factor: expected a number in (0, 1], got {self.factor!r}')

    def speed_factor(self) -> float:
        return float(self.factor)


@dataclass(frozen=True)
class SensorOffset(Fault):
    """The actuator's position sensor reads ``offset`` [m | rad] too high (the motion is unaffected)."""

    offset: float = 0.01

    def __post_init__(self):
        if not (isinstance(self.offset, (int, float)) and math.isfinite(self.offset)):
            raise PlantError(f'SensorOffset.offset: expected a finite number, got {self.offset!r}')

    def sensor_offset(self) -> float:
        return float(self.offset)


# ------------------------------------------------------------------ interface

class Plant(abc.ABC):
    """The simulated physical system (module doc). Subclasses implement the four abstract methods and
    apply :meth:`speed_factors` in their integration and :meth:`sensor_offsets` in :meth:`measure`."""

    #: registry name (``kinematic``, ``dynamic``)
    kind: str = ''
    #: actuator names, eq. 1 order
    names: tuple[str, ...] = JOINT_NAMES

    def __init__(self):
        self._faults: list[Fault] = []
        self._speed = np.ones(len(self.names))
        self._offset = np.zeros(len(self.names))

    @property
    @abc.abstractmethod
    def dt(self) -> float:
        """Fixed integration step [s]."""

    @abc.abstractmethod
    def reset(self, q0: np.ndarray, t: float = 0.0) -> None:
        """At rest at ``q0`` (12,) at time ``t`` [s]; :class:`PlantError` when q0 is mis-shaped,
        non-finite or outside the end stops."""

    @abc.abstractmethod
    def advance(self, command: DriveCommand | None, duration: float) -> float:
        """Hold ``command`` (None: valves closed, load held) for ``floor(duration / dt)`` steps;
        returns the time advanced [s] (0 for ``duration`` below one step, <= 0 or NaN).
        A mis-shaped or non-finite command is never integrated: it closes the valves."""

    @abc.abstractmethod
    def measure(self) -> PlantMeasurement:
        """The current measurement (sensor offsets included)."""

    # -- faults ------------------------------------------------------------
    @property
    def faults(self) -> tuple[Fault, ...]:
        """The injected faults, in injection order."""
        return tuple(self._faults)

    def inject(self, fault: Fault) -> None:
        """Add ``fault`` (it acts from the next :meth:`advance` / :meth:`measure`)."""
        if not isinstance(fault, Fault):
            raise PlantError(f'inject: expected a Fault, got {fault!r}')
        i = actuator_index(fault.actuator, self.names)
        self._faults.append(fault)
        self._speed[i] *= fault.speed_factor()
        self._offset[i] += fault.sensor_offset()

    def clear_faults(self) -> None:
        """Remove every injected fault."""
        self._faults.clear()
        self._speed[:] = 1.0
        self._offset[:] = 0.0

    def speed_factors(self) -> np.ndarray | None:
        """Per-actuator speed factors (12,) of the injected faults, or None when all are 1."""
        return None if (self._speed == 1.0).all() else self._speed.copy()

    def set_payload(self, payload) -> None:
        """Carry ``payload`` (:class:`boom_core.robot.model.Payload`, the truth) from now on; a plant
        without masses ignores it (the default keeps it only)."""
        self._payload = payload

    def sensor_offsets(self) -> np.ndarray | None:
        """Per-actuator measured-position offsets (12,) of the injected faults, or None when all are 0."""
        return None if not self._offset.any() else self._offset.copy()


def extrapolate_command(command: DriveCommand, tau: float, q_min: np.ndarray, q_max: np.ndarray,
                        qd_max: np.ndarray) -> DriveCommand:
    r"""The trajectory point ``command`` (q, qd, qdd at its stamp) ``tau`` [s] later, at constant
    acceleration: :math:`q + \dot q\tau + \ddot q\tau^2/2`, :math:`\dot q + \ddot q\tau`, :math:`\ddot q`
    (shapes (12,)); q clipped to [q_min, q_max], qd to :math:`\pm` qd_max. ``tau`` <= 0 returns it unchanged.
    """
    if tau <= 0.0:
        return command
    qd = np.clip(command.qd + command.qdd * tau, -qd_max, qd_max)
    q = np.clip(command.q + command.qd * tau + command.qdd * (0.5 * tau * tau), q_min, q_max)
    return DriveCommand(q=q, qd=qd, qdd=command.qdd, effort=command.effort)
