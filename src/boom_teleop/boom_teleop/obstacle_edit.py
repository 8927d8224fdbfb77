"""Obstacle edit commands (scenario timelines and the live ``~/command`` topic) and markers.

A command is a mapping with ``op``:

* ``{op: add, id, type, ...}`` -- an obstacle entry of the scenario schema
  (boom_core.obstacle_groups.ENTRY_KEYS); replaces an obstacle with the same id;
* ``{op: move, id, position: [x, y, z], orientation: [x, y, z, w]}`` (orientation
  optional, kept when absent);
* ``{op: remove, id}``; ``{op: clear}``.

A timeline is a list of commands each with a time ``t`` [s] since its start.
"""
from __future__ import annotations

import bisect
import json
from dataclasses import dataclass

import yaml
from boom_core.obstacle_groups import primitives_from_entry
from boom_core.obstacles import ObstacleError, ObstacleSet, Pose

OPS = ('add', 'move', 'remove', 'clear')


def parse_command_text(text: str) -> list[dict]:
    """Commands of a ``~/command`` message: JSON or YAML, one mapping or a list of them."""
    try:
        doc = json.loads(text)
    except json.JSONDecodeError:
        try:
            doc = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ObstacleError(f'command: neither JSON nor YAML: {exc}') from None
    cmds = doc if isinstance(doc, list) else [doc]
    for i, c in enumerate(cmds):
        check_command(c, f'command[{i}]')
    return cmds


def check_command(cmd, label: str = 'command') -> None:
    """Raise ObstacleError naming the field unless ``cmd`` is a well-formed command."""
    if not isinstance(cmd, dict) or cmd.get('op') not in OPS:
        raise ObstacleError(f'{label}: expected a mapping with op in {list(OPS)}, got {cmd!r}')
    if cmd['op'] != 'clear' and (isinstance(cmd.get('id'), bool) or not isinstance(cmd.get('id'), int)):
        raise ObstacleError(f'{label}: id must be an integer, got {cmd.get("id")!r}')
    if cmd['op'] == 'move' and 'position' not in cmd:
        raise ObstacleError(f'{label}: move needs a position')


def apply_command(obstacles: ObstacleSet, cmd: dict) -> ObstacleSet:
    """A new set with ``cmd`` applied (the input set is not modified)."""
    check_command(cmd)
    out = obstacles.copy()
    op = cmd['op']
    if op == 'clear':
        return ObstacleSet()
    if op == 'add':
        entry = {k: v for k, v in cmd.items() if k not in ('op', 't')}
        for prim in primitives_from_entry(entry):
            out.put(prim)
    elif op == 'move':
        old = out.get(cmd['id'])
        orientation = cmd.get('orientation')
        pose = Pose(cmd['position'], old.pose.rotation) if orientation is None else \
            Pose.from_orientation(cmd['position'], orientation)
        out.move(cmd['id'], pose)
    else:
        out.remove(cmd['id'])
    return out


@dataclass(frozen=True)
class ObstacleTimeline:
    """Commands at times ``times`` [s] (non-decreasing)."""

    times: tuple[float, ...]
    commands: tuple[dict, ...]

    def due(self, t_prev: float, t: float) -> list[dict]:
        """Commands with ``t_prev < time <= t`` in order (``t_prev < 0`` includes time 0)."""
        lo = bisect.bisect_right(self.times, t_prev)
        hi = bisect.bisect_right(self.times, t)
        return list(self.commands[lo:hi])


def parse_timeline(entries) -> ObstacleTimeline:
    """Validate ``obstacle_timeline`` entries (commands with ``t`` >= 0, non-decreasing)."""
    if entries is None:
        return ObstacleTimeline((), ())
    if not isinstance(entries, list):
        raise ObstacleError(f'obstacle_timeline: expected a list, got {entries!r}')
    times = []
    for i, e in enumerate(entries):
        check_command(e, f'obstacle_timeline[{i}]')
        t = e.get('t')
        if isinstance(t, bool) or not isinstance(t, (int, float)) or t < 0:
            raise ObstacleError(f'obstacle_timeline[{i}].t: expected a time >= 0 s, got {t!r}')
        if times and t < times[-1]:
            raise ObstacleError(f'obstacle_timeline[{i}].t: {t} is before {times[-1]}')
        times.append(float(t))
    return ObstacleTimeline(tuple(times), tuple(entries))
