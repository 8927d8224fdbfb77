"""Scenarios: start and goal of a task, the obstacles and their timeline of changes.

A scenario YAML file (``config/scenarios/<name>.yaml``) has the keys

``name``, ``description``
``duration`` [s]: how long the demo runs the task (>= the planned motion plus settling)
``start: {q: [12 floats]}``: start configuration (eq. 1 order); the start pose is its FK
``goal: {q: [12 floats]}`` or ``goal: {position: [3], orientation: [x, y, z, w]}``
``safety_margin`` [m]: the smallest admissible whole-boom clearance
``obstacles``: list of obstacle entries (schema of :mod:`boom_core.world.obstacle_groups`)
``obstacle_timeline`` (optional): commands applied in time order, each one of
  ``{t, op: move, id, position: [3], duration: T}``: the obstacle moves on a straight
  line from where it is to ``position`` at constant speed in ``T`` seconds (T = 0 or
  absent: it jumps); its velocity is set while it moves (moving obstacle, paper sec. 4);
  ``{t, op: add, id, type, ...}``: a new obstacle entry (obstacle schema) appears;
  ``{t, op: remove, id}``: the primitive with that id disappears;
  ``{t, op: clear}``: every obstacle disappears.
``payload`` (optional): ``{mass: kg, com: [3] m in the TCP link frame}``, the load carried in this
  task (default: ``payload`` of config/boom.yaml)
``allowed_contacts`` (optional): ``[{link: <link name>, group: <obstacle group>}, ...]``, pairs that
  never count as a collision, added to the default (the turret on the ``ground`` group;
  :mod:`boom_core.world.allowed_contacts`)
``expect`` (optional), what a run of the task must show (judged by tests/test_sim.py and
  ``boom demo``; unknown keys are refused):

  * ``reach_goal: true|false`` (default true; false: the goal cannot be reached and the task
    must end at rest in a safe stop);
  * ``planner_status: NAME`` (optional): the planner's last status (a
    ``boom_core.planning.planner.PlanStatus`` name, :data:`PLANNER_STATUSES`), e.g. ``UNREACHABLE``
    (the goal pose is outside what the joint limits reach: nothing is planned, the boom never
    moves) or ``BLOCKED`` (no collision-free band: the boom stops before the conflict);
  * ``hold: true|false`` (default false): the goal is the start pose and the TCP holds it within
    the tracking tolerance for the whole run while the boom's self-motion avoids the obstacles.

:func:`load_scenario` validates the file and raises :class:`ScenarioError`
naming the field. :func:`obstacles_at` gives the obstacle set at any time.
"""
from __future__ import annotations

import math
import os
import pathlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import yaml

from boom_core.config.checks import finite_array, finite_number
from boom_core.config.paths import default_config_dir
from boom_core.robot.model import BoomModel, ModelError, Payload, payload_from_dict
from boom_core.world.allowed_contacts import AllowedContacts, allowed_contacts_from_config, default_allowed_contacts
from boom_core.world.obstacle_groups import obstacles_from_config, primitives_from_entry
from boom_core.world.obstacles import ObstacleError, ObstacleSet, Pose


TIMELINE_OPS = ('add', 'move', 'remove', 'clear')
#: the planner statuses an ``expect: planner_status`` may name (the PlanStatus names; the world layer
#: cannot import the planner, tests/test_scenario.py checks that the two agree)
PLANNER_STATUSES = ('PLANNING', 'OK', 'REPLANNED', 'BLOCKED', 'DONE', 'UNREACHABLE')
#: the keys of ``expect``
EXPECT_KEYS = ('reach_goal', 'planner_status', 'hold')


class ScenarioError(ValueError):
    """Invalid scenario file; the message names the field and value."""


@dataclass(frozen=True)
class TimelineEvent:
    """One change of the obstacle set at time ``t`` [s]: add, move, remove or clear."""

    t: float
    action: str
    obstacle_id: int
    position: np.ndarray | None = None
    duration: float = 0.0
    entry: dict | None = None
    orientation: np.ndarray | None = None


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (see the module docstring for the file format)."""

    name: str
    description: str
    duration: float
    q_start: np.ndarray
    q_goal: np.ndarray | None
    goal_position: np.ndarray | None
    goal_orientation: np.ndarray | None
    safety_margin: float
    obstacles: ObstacleSet
    timeline: tuple[TimelineEvent, ...] = ()
    reach_goal: bool = True
    source: str = ''
    raw: dict = field(default_factory=dict, repr=False)
    #: the payload of this task (None: the robot description's)
    payload: Payload | None = None
    #: ``expect.planner_status``: the planner's expected last status (None: not judged)
    planner_status: str | None = None
    #: ``expect.hold``: the TCP holds the start pose (the goal) for the whole run
    hold: bool = False
    #: the (link, obstacle group) pairs that never count as a collision (default: turret on the ground)
    allowed_contacts: AllowedContacts = field(default_factory=default_allowed_contacts)


def _floats(value: Any, n: int, where: str) -> np.ndarray:
    return finite_array(value, where, (n,), error=ScenarioError)


def _number(doc: dict, key: str, where: str, default: float | None = None, positive: bool = False) -> float:
    if key not in doc:
        if default is None:
            raise ScenarioError(f'{where}.{key}: missing')
        return default
    return finite_number(doc[key], f'{where}.{key}', error=ScenarioError, positive=positive)


def _configuration(doc: dict, key: str, model: BoomModel) -> np.ndarray:
    q = _floats(doc['q'], 12, f'{key}.q')
    bad = np.flatnonzero((q < model.q_min) | (q > model.q_max))
    if bad.size:
        i = int(bad[0])
        raise ScenarioError(f'{key}.q[{i}] = {q[i]!r} outside the limits [{model.q_min[i]}, {model.q_max[i]}]')
    return q


def parse_event(e: Any, where: str = 'command', require_time: bool = True) -> TimelineEvent:
    """One obstacle command ``{t, op, id, ...}`` (``t`` optional when not ``require_time``).

    ``op``: ``add`` (the rest of the mapping is an obstacle entry), ``move``
    (``position`` [3], optional ``orientation`` [x, y, z, w] and ``duration`` [s]),
    ``remove`` (``id``) or ``clear`` (every obstacle). Raises :class:`ScenarioError`.
    """
    if not isinstance(e, dict) or e.get('op') not in TIMELINE_OPS:
        raise ScenarioError(f'{where}: expected a mapping with op in {list(TIMELINE_OPS)}, got {e!r}')
    t = _number(e, 't', where, default=None if require_time else 0.0)
    if t < 0:
        raise ScenarioError(f'{where}.t: expected a time >= 0 s, got {t!r}')
    op = e['op']
    if op == 'clear':
        return TimelineEvent(t, 'clear', -1)
    oid = e.get('id')
    if isinstance(oid, bool) or not isinstance(oid, int):
        raise ScenarioError(f'{where}.id: expected an obstacle id, got {oid!r}')
    if op == 'add':
        entry = {k: v for k, v in e.items() if k not in ('op', 't')}
        try:
            primitives_from_entry(entry)
        except ObstacleError as exc:
            raise ScenarioError(f'{where}: {exc}') from None
        return TimelineEvent(t, 'add', oid, entry=entry)
    if op == 'remove':
        return TimelineEvent(t, 'remove', oid)
    duration = _number(e, 'duration', where, default=0.0)
    if duration < 0:
        raise ScenarioError(f'{where}.duration: must be >= 0, got {duration!r}')
    orientation = None
    if e.get('orientation') is not None:
        orientation = _floats(e['orientation'], 4, f'{where}.orientation')
        if abs(np.linalg.norm(orientation) - 1.0) > 1e-3:
            raise ScenarioError(f'{where}.orientation: not a unit quaternion')
    return TimelineEvent(t, 'move', oid, position=_floats(e.get('position'), 3, f'{where}.position'),
                         duration=duration, orientation=orientation)


def parse_timeline(doc: Any) -> tuple[TimelineEvent, ...]:
    """Validate an ``obstacle_timeline`` list; events sorted by time (stable)."""
    if doc is None:
        return ()
    if not isinstance(doc, list):
        raise ScenarioError(f'obstacle_timeline: expected a list, got {doc!r}')
    events = [parse_event(e, f'obstacle_timeline[{i}]') for i, e in enumerate(doc)]
    return tuple(sorted(events, key=lambda ev: ev.t))


def scenario_from_dict(doc: Any, model: BoomModel, source: str = '<dict>') -> Scenario:
    """Build and validate a :class:`Scenario`; obstacle ids in the timeline must exist."""
    if not isinstance(doc, dict):
        raise ScenarioError(f'{source}: expected a mapping at top level')
    for key in ('name', 'start', 'goal', 'obstacles'):
        if key not in doc:
            raise ScenarioError(f'{source}: {key}: missing')
    if not isinstance(doc['start'], dict) or 'q' not in doc['start']:
        raise ScenarioError('start: expected {q: [12 numbers]}')
    q_start = _configuration(doc['start'], 'start', model)
    goal = doc['goal']
    q_goal = goal_p = goal_r = None
    if isinstance(goal, dict) and 'q' in goal:
        q_goal = _configuration(goal, 'goal', model)
    elif isinstance(goal, dict) and 'position' in goal and 'orientation' in goal:
        goal_p = _floats(goal['position'], 3, 'goal.position')
        quat = _floats(goal['orientation'], 4, 'goal.orientation')
        if abs(np.linalg.norm(quat) - 1.0) > 1e-3:
            raise ScenarioError(f'goal.orientation: not a unit quaternion, norm {np.linalg.norm(quat):.6f}')
        goal_r = quat / np.linalg.norm(quat)
    else:
        raise ScenarioError(f'goal: expected {{q: [...]}} or {{position, orientation}}, got {goal!r}')
    try:
        obstacles = obstacles_from_config(doc['obstacles'])
    except ObstacleError as exc:
        raise ScenarioError(str(exc)) from None
    timeline = parse_timeline(doc.get('obstacle_timeline'))
    known = set(obstacles.ids) | {ev.obstacle_id for ev in timeline if ev.action == 'add'}
    for ev in timeline:
        if ev.action in ('move', 'remove') and ev.obstacle_id not in known:
            raise ScenarioError(f'obstacle_timeline: {ev.action} of unknown obstacle id {ev.obstacle_id}')
    try:
        allowed = allowed_contacts_from_config(doc.get('allowed_contacts'), model.link_names)
    except ObstacleError as exc:
        raise ScenarioError(str(exc)) from None
    expect = _expect(doc.get('expect'))
    payload = None
    if doc.get('payload') is not None:
        try:
            payload = payload_from_dict(doc['payload'], 'payload')
        except ModelError as exc:
            raise ScenarioError(str(exc)) from None
    return Scenario(
        name=str(doc['name']), description=str(doc.get('description', '')),
        duration=_number(doc, 'duration', 'scenario', positive=True),
        q_start=q_start, q_goal=q_goal, goal_position=goal_p, goal_orientation=goal_r,
        safety_margin=_number(doc, 'safety_margin', 'scenario', default=0.1),
        obstacles=obstacles, timeline=timeline, reach_goal=expect.get('reach_goal', True),
        source=source, raw=dict(doc), payload=payload, planner_status=expect.get('planner_status'),
        hold=expect.get('hold', False), allowed_contacts=allowed)


def _expect(doc: Any) -> dict:
    """The validated ``expect`` mapping (module docstring)."""
    if doc is None:
        return {}
    if not isinstance(doc, dict):
        raise ScenarioError(f'expect: expected a mapping, got {doc!r}')
    unknown = sorted(set(doc) - set(EXPECT_KEYS))
    if unknown:
        raise ScenarioError(f'expect.{unknown[0]}: unknown key (known: {list(EXPECT_KEYS)})')
    for key in ('reach_goal', 'hold'):
        if key in doc and not isinstance(doc[key], bool):
            raise ScenarioError(f'expect.{key}: expected true or false, got {doc[key]!r}')
    status = doc.get('planner_status')
    if status is not None and status not in PLANNER_STATUSES:
        raise ScenarioError(f'expect.planner_status: expected one of {list(PLANNER_STATUSES)}, got {status!r}')
    return dict(doc)


def scenario_path(name_or_path: str | os.PathLike) -> pathlib.Path:
    """``config/scenarios/<name>.yaml`` for a bare name, else the path itself."""
    p = pathlib.Path(name_or_path)
    if p.suffix in ('.yaml', '.yml') or p.exists():
        return p
    return default_config_dir() / 'scenarios' / f'{name_or_path}.yaml'


def load_scenario(name_or_path: str | os.PathLike, model: BoomModel) -> Scenario:
    """Load and validate a scenario by name (``config/scenarios``) or path."""
    path = scenario_path(name_or_path)
    try:
        with open(path, encoding='utf-8') as fh:
            doc = yaml.safe_load(fh)
    except OSError as exc:
        raise ScenarioError(f'cannot read scenario {path}: {exc}') from None
    return scenario_from_dict(doc, model, source=str(path))


def list_scenarios() -> list[str]:
    """Names of the scenarios shipped in ``config/scenarios``."""
    return sorted(p.stem for p in (default_config_dir() / 'scenarios').glob('*.yaml'))


def apply_event(world: ObstacleSet, ev: TimelineEvent, t: float = math.inf) -> None:
    """Apply one event to ``world`` (in place) as seen at time ``t`` >= ``ev.t``.

    A ``move`` with duration T interpolates the position linearly over
    ``[ev.t, ev.t + T]`` and sets the obstacle's velocity to
    ``(target - origin) / T`` [m/s] during the motion, zero afterwards.
    Raises :class:`ScenarioError` for an unknown id.
    """
    if ev.action == 'clear':
        for oid in world.ids:
            world.remove(oid)
        return
    if ev.action == 'add':
        for prim in primitives_from_entry(ev.entry):
            world.put(prim)
        return
    if ev.obstacle_id not in world:
        raise ScenarioError(f'{ev.action}: obstacle id {ev.obstacle_id} is not in the obstacle set '
                            f'(ids: {sorted(world.ids)})')
    if ev.action == 'remove':
        world.remove(ev.obstacle_id)
        return
    prim = world.get(ev.obstacle_id)
    origin = np.asarray(prim.pose.position, dtype=float)
    target = np.asarray(ev.position, dtype=float)
    rotation = prim.pose.rotation if ev.orientation is None else Pose.from_orientation(target, ev.orientation).rotation
    if ev.duration <= 0.0 or t >= ev.t + ev.duration:
        position, velocity = target, np.zeros(3)
    else:
        frac = (t - ev.t) / ev.duration
        position = origin + frac * (target - origin)
        velocity = (target - origin) / ev.duration
    world.move(ev.obstacle_id, Pose(position, rotation), velocity)


def world_at(initial: ObstacleSet, timeline, t: float) -> ObstacleSet:
    """The obstacle set at time ``t`` [s]: ``initial`` with every event up to ``t`` applied.

    Events naming an obstacle that is absent at their time are skipped (a live
    edit may have removed it).
    """
    world = initial.copy()
    for ev in timeline:
        if ev.t > t:
            break
        try:
            apply_event(world, ev, t)
        except ScenarioError:
            continue
    return world


def obstacles_at(scenario: Scenario, t: float) -> ObstacleSet:
    """The obstacle set of ``scenario`` at time ``t`` [s] (see :func:`apply_event`)."""
    return world_at(scenario.obstacles, scenario.timeline, t)


def load_obstacle_file(path: str | os.PathLike) -> tuple[ObstacleSet, tuple[TimelineEvent, ...]]:
    """``obstacles`` and ``obstacle_timeline`` of a YAML file (a scenario or an obstacle-only file)."""
    try:
        with open(path, encoding='utf-8') as fh:
            doc = yaml.safe_load(fh) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ScenarioError(f'cannot read {path}: {exc}') from None
    if not isinstance(doc, dict):
        raise ScenarioError(f'{path}: expected a mapping at top level')
    try:
        obstacles = obstacles_from_config(doc.get('obstacles') or [])
    except ObstacleError as exc:
        raise ScenarioError(f'{path}: {exc}') from None
    return obstacles, parse_timeline(doc.get('obstacle_timeline'))


def change_times(scenario: Scenario) -> list[float]:
    """Times at which the obstacle set changes (event starts and ends of moves)."""
    times = set()
    for ev in scenario.timeline:
        times.add(ev.t)
        if ev.action == 'move' and ev.duration > 0:
            times.add(ev.t + ev.duration)
    return sorted(times)
