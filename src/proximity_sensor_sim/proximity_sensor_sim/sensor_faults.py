"""Sensor imperfections and the stale reading of the proximity sensor simulation (pure, no ROS).

The true readings come from :meth:`boom_core.world.proximity.ProximityWorld.sensor_distances`
(convention there: ``vector = -distance * n``, ``n`` the unit direction away from the
obstacle). On top of them the simulation can apply, in this order (all off by default):

1. **gaussian noise** on the distance of every sensor that sees an obstacle,
   :math:`d' = d + \\varepsilon,\\ \\varepsilon \\sim \\mathcal N(0, \\sigma^2)`, with the
   vector kept along the same line, :math:`v' = v\\,d'/d` (so :math:`v' = -d' n`). A noisy
   distance beyond the range becomes "no obstacle in range", a negative one "penetration";
2. **dropout**: each sensor independently, with probability ``p`` per update, reports
   *no obstacle within range* (flag 1, ``distance = range``, zero vector) -- what a
   ranging sensor that misses its echo returns. It is not omitted: /proximity always
   carries one point per sensor;
3. **frozen (stuck) sensors**: the listed sensors repeat, forever, the first reading they
   gave after being listed (distance, vector, flags).

A stale reading (no recent /joint_states) is :func:`stale_reading`: every sensor
``flags = NO_OBSTACLE_IN_RANGE | STALE_STATE``, ``distance = range``, zero vector.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from boom_core.world.proximity import ProximityFlag, SensorDistances

_NO_OBSTACLE = int(ProximityFlag.NO_OBSTACLE_IN_RANGE)
_PENETRATION = int(ProximityFlag.PENETRATION)
_STALE = int(ProximityFlag.STALE_STATE)


class FaultConfigError(ValueError):
    """A fault option is invalid; the message names the option and value."""


@dataclass(frozen=True)
class FaultConfig:
    """``noise_std`` [m] >= 0; ``dropout_probability`` in [0, 1]; ``frozen`` sensor indices (the
    node builds it from its parameters, whose defaults are in its schema)."""

    noise_std: float
    dropout_probability: float
    frozen: tuple[int, ...] = ()

    def __post_init__(self):
        if not (np.isfinite(self.noise_std) and self.noise_std >= 0.0):
            raise FaultConfigError(f'noise_std: must be finite and >= 0, got {self.noise_std!r} m')
        if not (0.0 <= self.dropout_probability <= 1.0):
            raise FaultConfigError(f'dropout_probability: must be in [0, 1], got {self.dropout_probability!r}')
        object.__setattr__(self, 'frozen', tuple(sorted({int(i) for i in self.frozen})))


def parse_sensor_list(text: str, sensor_names: Sequence[str]) -> tuple[int, ...]:
    """Sensor indices of a comma/space separated list of sensor names or indices.

    ``parse_sensor_list('arm1_a, 3', names) -> (0, 3)``; ``''`` -> ``()``.
    :raises FaultConfigError: an unknown name or an index outside 0..ns-1.
    """
    out = []
    for token in text.replace(',', ' ').split():
        if token in sensor_names:
            out.append(sensor_names.index(token))
            continue
        try:
            i = int(token)
        except ValueError:
            raise FaultConfigError(f'frozen_sensors: {token!r} is neither a sensor name '
                                   f'{list(sensor_names)} nor an index') from None
        if not 0 <= i < len(sensor_names):
            raise FaultConfigError(f'frozen_sensors: index {i} outside 0..{len(sensor_names) - 1}')
        out.append(i)
    return tuple(sorted(set(out)))


def stale_reading(ns: int, sensing_range: float) -> SensorDistances:
    """All ``ns`` sensors stale: flags 1|4, distance = ``sensing_range`` [m], zero vectors."""
    return SensorDistances(np.full(ns, float(sensing_range)), np.zeros((ns, 3)),
                           np.full(ns, -1, dtype=int), np.full(ns, _NO_OBSTACLE | _STALE, dtype=int))


def _out_of_range(dist, vector, ids, flags, mask, sensing_range) -> None:
    dist[mask] = sensing_range
    vector[mask] = 0.0
    ids[mask] = -1
    flags[mask] = _NO_OBSTACLE


def add_noise(sd: SensorDistances, std: float, sensing_range: float,
              rng: np.random.Generator) -> SensorDistances:
    """Gaussian distance noise (module doc, step 1); sensors without an obstacle unchanged.

    One normal draw per sensor and call (ns,) so that a seed fixes the sequence.
    """
    eps = rng.normal(0.0, std, sd.distance.shape) if std > 0.0 else np.zeros(sd.distance.shape)
    seen = (sd.flags & _NO_OBSTACLE) == 0
    dist, vector = sd.distance.astype(float), sd.vector.astype(float)
    ids, flags = sd.obstacle_id.copy(), sd.flags.copy()
    noisy = dist + eps
    scale = np.divide(noisy, dist, out=np.ones_like(dist), where=dist != 0.0)
    dist[seen] = noisy[seen]
    vector[seen] *= scale[seen, None]
    flags[seen] = np.where(dist[seen] < 0.0, _PENETRATION, 0) | (flags[seen] & _STALE)
    _out_of_range(dist, vector, ids, flags, seen & (dist > sensing_range), sensing_range)
    return SensorDistances(dist, vector, ids, flags)


def drop_out(sd: SensorDistances, probability: float, sensing_range: float,
             rng: np.random.Generator) -> SensorDistances:
    """Each sensor reports "no obstacle in range" with ``probability`` (module doc, step 2)."""
    lost = rng.random(sd.distance.shape) < probability
    dist, vector = sd.distance.astype(float), sd.vector.astype(float)
    ids, flags = sd.obstacle_id.copy(), sd.flags.copy()
    _out_of_range(dist, vector, ids, flags, lost, sensing_range)
    return SensorDistances(dist, vector, ids, flags)


class SensorFaults:
    """Applies a :class:`FaultConfig` to successive readings with a seeded generator.

    Keeps the held readings of frozen sensors; :meth:`configure` with a new list
    releases sensors no longer listed and holds newly listed ones at their next reading.
    """

    def __init__(self, config: FaultConfig, seed: int):
        self.rng = np.random.default_rng(seed)
        self.config = config
        self._held: dict[int, tuple[float, np.ndarray, int, int]] = {}

    def configure(self, config: FaultConfig) -> None:
        """Replace the options (the generator continues its sequence)."""
        self._held = {i: v for i, v in self._held.items() if i in config.frozen}
        self.config = config

    def apply(self, sd: SensorDistances, sensing_range: float) -> SensorDistances:
        """Noise, then dropout, then frozen sensors (module doc) on a true reading."""
        c = self.config
        if c.noise_std > 0.0:
            sd = add_noise(sd, c.noise_std, sensing_range, self.rng)
        if c.dropout_probability > 0.0:
            sd = drop_out(sd, c.dropout_probability, sensing_range, self.rng)
        frozen = [i for i in c.frozen if i < sd.distance.size]
        if not frozen:
            return sd
        dist, vector = sd.distance.astype(float), sd.vector.astype(float)
        ids, flags = sd.obstacle_id.copy(), sd.flags.copy()
        for i in frozen:
            held = self._held.setdefault(i, (dist[i], vector[i].copy(), ids[i], flags[i]))
            dist[i], vector[i], ids[i], flags[i] = held
        return SensorDistances(dist, vector, ids, flags)
