"""Allowed contacts: the (link, obstacle group) pairs that never count as a collision.

The model is MoveIt's allowed collision matrix, per link and obstacle *group* (the ``group`` of a
primitive, :mod:`boom_core.world.obstacles`): a link meant to touch an obstacle (the turret standing
on the ground; a brush meant to touch the facade, if a task wants that) is neither repelled from it
nor counted as penetrating it. One unit, used alike by

* the proximity sensors (:class:`boom_core.world.proximity.ProximityWorld`: a sensor on a link ignores
  the obstacles of the link's allowed groups),
* the controller's capsule protection (:mod:`boom_core.control.terms.capsules`),
* the planner's clearance (:meth:`AllowedContacts.obstacles_for_link`: the obstacles that count for
  one link, e.g. the TCP link for the band),
* the acceptance metrics (:func:`boom_core.simulation.metrics.boom_clearance_series`).

Default (:data:`DEFAULT_PAIRS`): the turret on the ground (group :data:`GROUND_GROUP`, the ground
half-space of a ``building`` entry or any primitive with ``group: ground``). A scenario adds pairs
under ``allowed_contacts: [{link: brush, group: facade}, ...]`` (:func:`allowed_contacts_from_config`).
"""
from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from boom_core.world.obstacles import ObstacleError, ObstacleSet, Primitive

#: the group of the ground half-space (building entries; any primitive may carry it)
GROUND_GROUP = 'ground'
#: the allowed contacts of every task: the turret stands on the ground
DEFAULT_PAIRS: tuple[tuple[str, str], ...] = (('turret', GROUND_GROUP),)


@dataclass(frozen=True)
class AllowedContacts:
    """A set of allowed (link name, obstacle group) pairs (:func:`default_allowed_contacts` for the
    default, :func:`allowed_contacts_from_config` for a scenario's)."""

    pairs: frozenset[tuple[str, str]] = frozenset(DEFAULT_PAIRS)

    def allows(self, link: str, group: str) -> bool:
        """True when ``link`` may touch obstacles of ``group``."""
        return (link, group) in self.pairs

    def groups_of(self, link: str) -> frozenset[str]:
        """The obstacle groups ``link`` may touch."""
        return frozenset(g for lk, g in self.pairs if lk == link)

    def mask(self, link_names: Sequence[str], groups: Sequence[str]) -> np.ndarray:
        """(n_links, K) bool: True where the pair (link i, obstacle with group ``groups[k]``) COUNTS
        (is not allowed). ``groups`` in the column order of the obstacles used (e.g.
        :attr:`boom_core.world.distances.PackedObstacles.groups`)."""
        out = np.ones((len(link_names), len(groups)), dtype=bool)
        for i, link in enumerate(link_names):
            allowed = self.groups_of(link)
            if allowed:
                out[i] = [g not in allowed for g in groups]
        return out

    def obstacles_for_link(self, obstacles: ObstacleSet | Iterable[Primitive], link: str) -> list[Primitive]:
        """The primitives that count for ``link`` (its allowed groups removed): what a clearance of
        that link (e.g. the planner's band for the TCP link) must be computed against."""
        allowed = self.groups_of(link)
        return [p for p in obstacles if p.group not in allowed]

    def with_pairs(self, pairs: Iterable[tuple[str, str]]) -> AllowedContacts:
        """These pairs plus ``pairs``."""
        return AllowedContacts(self.pairs | frozenset(pairs))


def default_allowed_contacts() -> AllowedContacts:
    """The allowed contacts of every task (:data:`DEFAULT_PAIRS`)."""
    return AllowedContacts()


def allowed_contacts_from_config(entries, link_names: Sequence[str], where: str = 'allowed_contacts') -> AllowedContacts:
    """The default pairs plus the scenario's ``[{link: name, group: name}, ...]``; an unknown link or a
    malformed entry raises :class:`ObstacleError` naming ``where[i]``."""
    if entries is None:
        return default_allowed_contacts()
    if not isinstance(entries, list):
        raise ObstacleError(f'{where}: expected a list of {{link, group}} mappings, got {entries!r}')
    pairs = []
    for i, e in enumerate(entries):
        if not isinstance(e, dict) or set(e) != {'link', 'group'}:
            raise ObstacleError(f'{where}[{i}]: expected {{link: <link name>, group: <obstacle group>}}, got {e!r}')
        link, group = e['link'], e['group']
        if link not in link_names:
            raise ObstacleError(f'{where}[{i}].link: unknown link {link!r}; links: {list(link_names)}')
        if not isinstance(group, str):
            raise ObstacleError(f'{where}[{i}].group: expected a string, got {group!r}')
        pairs.append((link, group))
    return default_allowed_contacts().with_pairs(pairs)
