"""Live obstacle edits on ``~/command``: JSON or YAML text -> obstacle commands.

The command language is the scenario timeline's (:func:`boom_core.world.scenario.parse_event`):

* ``{op: add, id, type, ...}``: an obstacle entry of the scenario schema
  (boom_core.world.obstacle_groups.ENTRY_KEYS); replaces an obstacle with the same id;
* ``{op: move, id, position: [x, y, z], orientation: [x, y, z, w], duration: T}``
  (orientation optional, kept when absent; a live move with T > 0 is applied at once);
* ``{op: remove, id}``; ``{op: clear}``.

Errors are :class:`boom_core.world.obstacles.ObstacleError` naming the command and field.
"""
from __future__ import annotations

import json

import yaml
from boom_core.world.obstacles import ObstacleError, ObstacleSet
from boom_core.world.scenario import ScenarioError, TimelineEvent, apply_event, parse_event


def parse_command_text(text: str) -> list[TimelineEvent]:
    """Commands of a ``~/command`` message: JSON or YAML, one mapping or a list of them."""
    try:
        doc = json.loads(text)
    except json.JSONDecodeError:
        try:
            doc = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ObstacleError(f'command: neither JSON nor YAML: {exc}') from None
    cmds = doc if isinstance(doc, list) else [doc]
    try:
        return [parse_event(c, f'command[{i}]', require_time=False) for i, c in enumerate(cmds)]
    except ScenarioError as exc:
        raise ObstacleError(str(exc)) from None


def apply_command(obstacles: ObstacleSet, cmd: TimelineEvent | dict) -> ObstacleSet:
    """A new set with ``cmd`` applied at once (the input set is not modified)."""
    try:
        event = cmd if isinstance(cmd, TimelineEvent) else parse_event(cmd, 'command', require_time=False)
        out = obstacles.copy()
        apply_event(out, event)
    except ScenarioError as exc:
        raise ObstacleError(str(exc)) from None
    return out
