"""Robot description of the 12-d.o.f. macro/micro manipulator, loaded from YAML.

Generalized coordinates in paper eq. 1 order:
:math:`q = [s_1, \\dots, s_6, \\beta_1, \\dots, \\beta_6]^T` (``JOINT_NAMES``).
``s1..s5`` are cylinder displacements [m] acting through triangle linkages
(:mod:`boom_core.robot.linkage`), ``s6`` the micro manipulator's linear axis [m],
``beta1`` the slewing angle [rad], ``beta2..beta5`` the tool orientation
axes and ``beta6`` the brush rotation [rad].

:func:`load_model` validates everything and raises :class:`ModelError` with a
message naming the field and the bad value.
"""
from __future__ import annotations

import math
import os
import pathlib
from dataclasses import dataclass
from typing import Any
from collections.abc import Mapping

import numpy as np
import yaml

from boom_core.config.checks import finite_number
from boom_core.config.paths import ConfigDirError, default_config_dir
from boom_core.robot.linkage import Linkages, length_range

JOINT_NAMES = ('s1', 's2', 's3', 's4', 's5', 's6',
               'beta1', 'beta2', 'beta3', 'beta4', 'beta5', 'beta6')
LINKAGE_NAMES = ('s1', 's2', 's3', 's4', 's5')
JOINT_TYPES = ('revolute', 'prismatic')
#: smallest admissible sin(gamma) over a stroke: keeps d theta/ds bounded
MIN_LINKAGE_SIN = 0.05


class ModelError(ValueError):
    """Invalid robot description; the message names the field and the value."""


@dataclass(frozen=True)
class ChainJoint:
    """One joint of the open chain (base to tool) and the link it moves.

    ``axis`` and ``origin`` are in the parent link frame [-, m]; the capsule
    ``(capsule_from, capsule_to, radius)`` is in the child link frame [m].
    """

    coordinate: str
    kind: str
    axis: np.ndarray
    origin: np.ndarray
    link: str
    capsule_from: np.ndarray
    capsule_to: np.ndarray
    radius: float
    mass: float


@dataclass(frozen=True)
class Sensor:
    """A proximity sensor: a point ``offset`` [m] in the frame of ``link``."""

    name: str
    link: str
    offset: np.ndarray


@dataclass(frozen=True)
class Payload:
    """A point mass carried by the tool: ``mass`` [kg] (>= 0) at ``com`` [m], (3,) in the frame of
    the TCP link (``tcp.link`` of the description: the brush frame; the TCP itself is at
    ``tcp.offset`` there)."""

    mass: float
    com: np.ndarray

    def __post_init__(self):
        if isinstance(self.mass, bool) or not isinstance(self.mass, (int, float, np.floating)) \
                or not math.isfinite(self.mass) or self.mass < 0.0:
            raise ModelError(f'payload.mass: expected a finite number >= 0 kg, got {self.mass!r}')
        com = np.array(self.com, dtype=float)
        if com.shape != (3,) or not np.isfinite(com).all():
            raise ModelError(f'payload.com: expected 3 finite numbers [m], got {self.com!r}')
        com.setflags(write=False)
        object.__setattr__(self, 'mass', float(self.mass))
        object.__setattr__(self, 'com', com)


def payload_from_dict(entry: Any, where: str = 'payload') -> Payload:
    """A :class:`Payload` from ``{mass: kg, com: [x, y, z] m}``; :class:`ModelError` naming ``where``."""
    mass = _number(entry, 'mass', where)
    if mass < 0.0:
        raise ModelError(f'{where}.mass: must be >= 0 kg, got {mass!r}')
    return Payload(mass, _vector3(entry, 'com', where))


@dataclass(frozen=True)
class BoomModel:
    """Validated robot description. Arrays are read-only; (12,) in eq. 1 order."""

    name: str
    q_min: np.ndarray
    q_max: np.ndarray
    qd_max: np.ndarray
    qdd_max: np.ndarray
    q_home: np.ndarray
    linkages: Linkages
    chain: tuple[ChainJoint, ...]
    tcp_link: str
    tcp_offset: np.ndarray
    tcp_limits: Mapping[str, float]
    sensors: tuple[Sensor, ...]
    source: str = ''
    #: the payload of the description (config/boom.yaml ``payload``; default none)
    payload: Payload | None = None

    @property
    def sensor_names(self) -> tuple[str, ...]:
        """Sensor names in configuration order."""
        return tuple(s.name for s in self.sensors)

    @property
    def link_names(self) -> tuple[str, ...]:
        """Link names base to tool (one per chain joint)."""
        return tuple(j.link for j in self.chain)

    @property
    def link_radii(self) -> np.ndarray:
        """Collision capsule radii [m], shape (n_links,)."""
        return _frozen([j.radius for j in self.chain])

    def within_limits(self, q: np.ndarray, tol: float = 0.0) -> bool:
        """True when every coordinate lies in ``[q_min - tol, q_max + tol]``."""
        q = np.asarray(q, dtype=float)
        return bool(np.all(q >= self.q_min - tol) and np.all(q <= self.q_max + tol))


def capsule_inertia(mass: float, p0: np.ndarray, p1: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Centre of mass (3,) [m] and inertia (3, 3) [kg m^2] about it of a solid cylinder of ``mass`` [kg]
    along the segment p0-p1 with ``radius`` [m] (the link inertia of a capsule, axes of the link frame).

    With length :math:`l` and unit axis :math:`u`: :math:`I = I_\\perp E + (I_\\parallel - I_\\perp) u u^T`,
    :math:`I_\\parallel = m r^2 / 2`, :math:`I_\\perp = m (3 r^2 + l^2) / 12`; a point mass of
    radius r (:math:`I = m r^2/2 \\, E`) when p0 = p1.
    """
    p0, p1 = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
    axis = p1 - p0
    length = float(np.linalg.norm(axis))
    along = mass * radius ** 2 / 2.0
    across = mass * (3.0 * radius ** 2 + length ** 2) / 12.0
    if length > 1e-9:
        u = axis / length
        inertia = across * np.eye(3) + (along - across) * np.outer(u, u)
    else:
        inertia = along * np.eye(3)
    return 0.5 * (p0 + p1), inertia


def _frozen(values: Any) -> np.ndarray:
    arr = np.array(values, dtype=float)
    arr.setflags(write=False)
    return arr


# ---------------------------------------------------------------- validation

def _field(mapping: Any, key: str, where: str) -> Any:
    if not isinstance(mapping, Mapping):
        raise ModelError(f'{where}: expected a mapping, got {mapping!r}')
    if key not in mapping:
        raise ModelError(f'{where}.{key}: missing')
    return mapping[key]


def _number(mapping: Any, key: str, where: str, positive: bool = False) -> float:
    return finite_number(_field(mapping, key, where), f'{where}.{key}', error=ModelError, positive=positive)


def _vector3(mapping: Any, key: str, where: str) -> np.ndarray:
    value = _field(mapping, key, where)
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ModelError(f'{where}.{key}: expected 3 numbers, got {value!r}')
    return _frozen([_number({'v': v}, 'v', f'{where}.{key}') for v in value])


def _coordinates(cfg: Mapping) -> dict[str, np.ndarray]:
    coords = _field(cfg, 'coordinates', 'boom')
    if not isinstance(coords, Mapping):
        raise ModelError(f'boom.coordinates: expected a mapping, got {coords!r}')
    unknown = sorted(set(coords) - set(JOINT_NAMES))
    if unknown:
        raise ModelError(f'boom.coordinates: unknown coordinate(s) {unknown}; valid: {list(JOINT_NAMES)}')
    out = {k: [] for k in ('min', 'max', 'vel', 'acc', 'home')}
    for name in JOINT_NAMES:
        where = f'coordinates.{name}'
        entry = _field(coords, name, 'coordinates')
        lo, hi = _number(entry, 'min', where), _number(entry, 'max', where)
        if lo >= hi:
            raise ModelError(f'{where}: min {lo!r} must be < max {hi!r}')
        home = _number(entry, 'home', where)
        if not lo <= home <= hi:
            raise ModelError(f'{where}.home: {home!r} outside [{lo!r}, {hi!r}]')
        out['min'].append(lo)
        out['max'].append(hi)
        out['vel'].append(_number(entry, 'vel', where, positive=True))
        out['acc'].append(_number(entry, 'acc', where, positive=True))
        out['home'].append(home)
    return {k: _frozen(v) for k, v in out.items()}


def _linkages(cfg: Mapping, q_min: np.ndarray, q_max: np.ndarray) -> Linkages:
    section = _field(cfg, 'linkages', 'boom')
    rows = []
    for name in LINKAGE_NAMES:
        where = f'linkages.{name}'
        entry = _field(section, name, 'linkages')
        a = _number(entry, 'pivot_a', where, positive=True)
        b = _number(entry, 'pivot_b', where, positive=True)
        c = _number(entry, 'offset', where)
        lr = _number(entry, 'retracted_length', where, positive=True)
        rows.append((a, b, c, lr))
    arr = np.array(rows)
    lk = Linkages(*(_frozen(arr[:, j]) for j in range(4)))
    lo, hi = length_range(lk)
    for i, name in enumerate(LINKAGE_NAMES):
        for end, s in (('min', q_min[i]), ('max', q_max[i])):
            length = lk.retracted_length[i] + s
            a, b = lk.pivot_a[i], lk.pivot_b[i]
            cos_g = (a * a + b * b - length * length) / (2 * a * b)
            if not (lo[i] < length < hi[i]) or math.sqrt(max(0.0, 1 - cos_g * cos_g)) < MIN_LINKAGE_SIN:
                raise ModelError(
                    f'coordinates.{name}.{end}: stroke {s!r} m gives cylinder length {length:.4f} m, '
                    f'outside what linkages.{name} can reach with sin(gamma) >= {MIN_LINKAGE_SIN} '
                    f'(open range ({lo[i]:.4f}, {hi[i]:.4f}) m)')
    return lk


def _chain(cfg: Mapping) -> tuple[ChainJoint, ...]:
    section = _field(cfg, 'chain', 'boom')
    if not isinstance(section, list) or not section:
        raise ModelError(f'boom.chain: expected a non-empty list, got {section!r}')
    joints = []
    for i, entry in enumerate(section):
        where = f'chain[{i}]'
        coord = _field(entry, 'joint', where)
        if coord not in JOINT_NAMES:
            raise ModelError(f'{where}.joint: unknown coordinate {coord!r}; valid: {list(JOINT_NAMES)}')
        kind = _field(entry, 'type', where)
        if kind not in JOINT_TYPES:
            raise ModelError(f'{where}.type: {kind!r} is not one of {list(JOINT_TYPES)}')
        axis = _vector3(entry, 'axis', where)
        norm = float(np.linalg.norm(axis))
        if norm < 1e-9:
            raise ModelError(f'{where}.axis: must be non-zero, got {list(axis)}')
        link = _field(entry, 'link', where)
        if not isinstance(link, str) or not link:
            raise ModelError(f'{where}.link: expected a name, got {link!r}')
        joints.append(ChainJoint(
            coordinate=coord, kind=kind, axis=_frozen(axis / norm),
            origin=_vector3(entry, 'origin', where), link=link,
            capsule_from=_vector3(entry, 'from', where), capsule_to=_vector3(entry, 'to', where),
            radius=_number(entry, 'radius', where, positive=True),
            mass=_number(entry, 'mass', where, positive=True)))
    coords = [j.coordinate for j in joints]
    if sorted(coords) != sorted(JOINT_NAMES):
        missing = sorted(set(JOINT_NAMES) - set(coords))
        dup = sorted({c for c in coords if coords.count(c) > 1})
        raise ModelError(f'boom.chain: every coordinate exactly once; missing {missing}, repeated {dup}')
    links = [j.link for j in joints]
    if len(set(links)) != len(links):
        raise ModelError(f'boom.chain: link names must be unique, got {links}')
    for j in joints:
        if j.coordinate in LINKAGE_NAMES and j.kind != 'revolute':
            raise ModelError(f'chain joint {j.coordinate}: a linkage-driven joint must be revolute')
    return tuple(joints)


def model_from_dict(cfg: Mapping, source: str = '<dict>') -> BoomModel:
    """Build and validate a :class:`BoomModel` from a parsed YAML mapping."""
    if not isinstance(cfg, Mapping):
        raise ModelError(f'{source}: expected a mapping at top level, got {type(cfg).__name__}')
    lim = _coordinates(cfg)
    linkages = _linkages(cfg, lim['min'], lim['max'])
    chain = _chain(cfg)
    links = {j.link for j in chain}
    tcp = _field(cfg, 'tcp', 'boom')
    tcp_link = _field(tcp, 'link', 'tcp')
    if tcp_link not in links:
        raise ModelError(f'tcp.link: unknown link {tcp_link!r}; valid: {sorted(links)}')
    tl = _field(cfg, 'tcp_limits', 'boom')
    tcp_limits = {k: _number(tl, k, 'tcp_limits', positive=True) for k in ('vel', 'acc', 'ang_vel', 'ang_acc')}
    sensors_cfg = _field(cfg, 'sensors', 'boom')
    if not isinstance(sensors_cfg, list):
        raise ModelError(f'boom.sensors: expected a list, got {sensors_cfg!r}')
    sensors = []
    for i, entry in enumerate(sensors_cfg):
        where = f'sensors[{i}]'
        name = _field(entry, 'name', where)
        link = _field(entry, 'link', where)
        if link not in links:
            raise ModelError(f'{where}.link: sensor {name!r} on unknown link {link!r}; valid: {sorted(links)}')
        sensors.append(Sensor(name=str(name), link=link, offset=_vector3(entry, 'offset', where)))
    names = [s.name for s in sensors]
    if len(set(names)) != len(names):
        raise ModelError(f'boom.sensors: sensor names must be unique, got {names}')
    if cfg.get('payload') is not None:
        payload = payload_from_dict(cfg['payload'])
    else:
        payload = Payload(0.0, np.asarray(_vector3(tcp, 'offset', 'tcp')))
    return BoomModel(
        name=str(cfg.get('name', 'boom')), q_min=lim['min'], q_max=lim['max'], qd_max=lim['vel'],
        qdd_max=lim['acc'], q_home=lim['home'], linkages=linkages, chain=chain, tcp_link=tcp_link,
        tcp_offset=_vector3(tcp, 'offset', 'tcp'), tcp_limits=tcp_limits, sensors=tuple(sensors),
        source=source, payload=payload)


def read_config_yaml(path: str | os.PathLike, what: str, error: type[ValueError] = ModelError):
    """Parsed YAML of a configuration file; ``error`` naming ``what`` and the path otherwise."""
    try:
        with open(path, encoding='utf-8') as fh:
            return yaml.safe_load(fh)
    except OSError as exc:
        raise error(f'cannot read {what} {path}: {exc}') from exc
    except yaml.YAMLError as exc:
        raise error(f'{path}: invalid YAML: {exc}') from exc


def load_model(path: str | os.PathLike | None = None) -> BoomModel:
    """Load and validate the robot description (default: ``config/boom.yaml``)."""
    if path is None:
        try:
            path = default_config_dir() / 'boom.yaml'
        except ConfigDirError as exc:
            raise ModelError(str(exc)) from None
    path = pathlib.Path(path)
    return model_from_dict(read_config_yaml(path, 'robot description'), source=str(path))
