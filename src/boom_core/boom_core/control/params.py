"""The controller's parameters: a typed, validated view of the ``boom_controller`` schema.

Defaults, units, bounds and the cross checks (stop_distance < slow_distance, repulsion_min_distance <
influence_distance) live in ``boom_core/config/schemas/boom_controller.yaml`` only; this module
holds none of them.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from boom_core.config.schema import ParamError, load_schema

SCHEMA_NODE = 'boom_controller'


class ControllerConfigError(ParamError):
    """Invalid controller parameters; the message names the field and the value."""


@dataclass(frozen=True, eq=False)
class ControllerParams:
    """The control law's parameters (meaning, units and bounds: the ``boom_controller`` schema).

    Arrays are read-only. Build with :meth:`from_dict` (validated, missing keys take the schema
    defaults); compare with :meth:`to_dict` (array fields make ``==`` identity).
    """

    kp: np.ndarray
    kd: np.ndarray
    kv: np.ndarray
    rest_gain_fraction: float
    rest_gain_speed: float
    weight_scale: np.ndarray
    limit_margin: float
    limit_gain: float
    nullspace_damping: np.ndarray
    repulsion_gain: float
    influence_distance: float
    repulsion_min_distance: float
    slow_distance: float
    stop_distance: float
    approach_speed_min: float
    protective_stop_distance: float
    protective_stop_time: float
    path_tolerance_position: float
    path_tolerance_orientation: float
    path_tolerance_joint: float
    path_tolerance_time: float
    collision_distance: float
    use_link_radius: bool
    require_sensors: bool
    scale_rate: float
    singular_threshold: float
    damping_max: float
    singular_scale_min: float
    brake_fraction: float
    drift_time: float
    max_lead: float
    max_iterations: int

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The schema parameters this view reads."""
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_dict(cls, mapping: Mapping[str, Any] | None = None) -> ControllerParams:
        """Validated parameters from a mapping (missing keys take the schema defaults).

        Raises :class:`ControllerConfigError` naming the key and value (unknown key, wrong type or
        length, non-finite, out of bounds, a violated cross check).
        """
        values = load_schema(SCHEMA_NODE).resolve(mapping, names=cls.names(), error=ControllerConfigError)
        for name, value in values.items():
            if isinstance(value, list):
                arr = np.array(value, dtype=float)
                arr.setflags(write=False)
                values[name] = arr
        return cls(**values)

    @classmethod
    def defaults(cls) -> ControllerParams:
        """The schema defaults."""
        return cls.from_dict({})

    def to_dict(self) -> dict:
        """Plain-Python values (lists for arrays), the inverse of :meth:`from_dict`."""
        return {f.name: (getattr(self, f.name).tolist() if isinstance(getattr(self, f.name), np.ndarray)
                         else getattr(self, f.name)) for f in fields(self)}


#: the largest TCP PD stiffness [1/s^2] measured stable without the inverse-dynamics feedforward
#: (lockstep `paper`, 500 kg, drives on their own load estimate: kp 4 / kd 4 stable, 9 / 6 and the
#: default 16 / 8 diverge; docs/dynamics.md)
KP_MAX_WITHOUT_FEEDFORWARD = 4.0


def feedforward_gain_warning(params: ControllerParams, inverse_dynamics: bool) -> str | None:
    """A warning when the TCP PD is stiffer than the drives can follow without the feedforward
    forces (``inverse_dynamics`` off and any kp above :data:`KP_MAX_WITHOUT_FEEDFORWARD`), else None."""
    if inverse_dynamics or float(np.max(params.kp)) <= KP_MAX_WITHOUT_FEEDFORWARD:
        return None
    return (f'inverse_dynamics is off and kp reaches {float(np.max(params.kp)):g} 1/s^2: without the feedforward '
            f'forces the loop was measured unstable above kp {KP_MAX_WITHOUT_FEEDFORWARD:g} '
            f'(set kp {KP_MAX_WITHOUT_FEEDFORWARD:g} and kd {2.0 * np.sqrt(KP_MAX_WITHOUT_FEEDFORWARD):g}, docs/dynamics.md)')
