"""The plant models by name: the one place a new model registers (``plant`` parameter of the drive
node and of the lockstep simulation)."""
from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

from boom_core.plant.base import Plant, PlantError
from boom_core.plant.dynamic import DynamicPlant
from boom_core.plant.kinematic import KinematicPlant
from boom_core.robot.model import BoomModel

#: name -> factory ``(model, q0, drives_file) -> Plant``
PLANT_KINDS: dict[str, Callable[..., Plant]] = {
    KinematicPlant.kind: KinematicPlant.from_config,
    DynamicPlant.kind: DynamicPlant.from_config,
}


def make_plant(kind: str, model: BoomModel, q0: Any, drives_file: str | os.PathLike | None = None) -> Plant:
    """The plant ``kind`` of ``model`` at rest at ``q0`` (drive values from ``drives_file``, default
    config/drives.yaml); :class:`PlantError` for an unknown kind or a bad initial state."""
    try:
        factory = PLANT_KINDS[kind]
    except KeyError:
        raise PlantError(f'plant: {kind!r} is not one of {sorted(PLANT_KINDS)}') from None
    return factory(model, q0, drives_file)
