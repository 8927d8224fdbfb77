"""The outcome of one control step and the rule that picks it: the most safety-relevant wins."""
from __future__ import annotations

import enum
from collections.abc import Iterable


class ControlStatus(enum.Enum):
    """Outcome of one control step, in increasing order of severity (see :func:`most_severe`)."""

    OK = 'OK'
    HOLD = 'HOLD'                                    # no setpoint: hold the TCP pose
    TRAJECTORY_DONE = 'TRAJECTORY_DONE'              # set by callers past the trajectory's end
    DECELERATE_NEAR_SINGULARITY = 'DECELERATE_NEAR_SINGULARITY'
    JOINT_LIMIT = 'JOINT_LIMIT'
    DECELERATE_NEAR_OBSTACLE = 'DECELERATE_NEAR_OBSTACLE'
    PATH_TOLERANCE_VIOLATED = 'PATH_TOLERANCE_VIOLATED'  # the trajectory cannot be followed: stopped
    PROTECTIVE_STOP = 'PROTECTIVE_STOP'              # a link in the stop zone, approaching: stopped
    HALT_FOR_COLLISION = 'HALT_FOR_COLLISION'
    STALE_INPUT = 'STALE_INPUT'
    INVALID_INPUT = 'INVALID_INPUT'


_SEVERITY = {status: rank for rank, status in enumerate(ControlStatus)}


def most_severe(statuses: Iterable[ControlStatus]) -> ControlStatus:
    """The most severe of ``statuses`` (declaration order of :class:`ControlStatus`); OK when empty.

    The step reports its task's status (OK or HOLD) together with the status of every term that is
    active (a scale term that slows the task, the limit box when it saturates), and this rule picks
    one: protective stop > path tolerance stop > obstacle slow-down > joint limit > singularity
    slow-down > HOLD > OK.
    """
    worst, rank = ControlStatus.OK, 0
    for status in statuses:
        r = _SEVERITY[status]
        if r > rank:
            worst, rank = status, r
    return worst
