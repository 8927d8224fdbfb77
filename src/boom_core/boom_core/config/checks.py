"""The one check of numbers and arrays read from files, parameters and control inputs.

Two forms of the same test: :func:`finite_number` / :func:`finite_array` raise an error naming the
value (construction time: files, parameters, tasks); :func:`finite_or_none` returns None instead
(the control loop, where bad input becomes a status, never an exception).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np


def finite_number(value: Any, name: str, *, error: type[Exception] = ValueError, lo: float | None = None,
                  hi: float | None = None, positive: bool = False, unit: str = '') -> float:
    """``value`` as a float when it is a finite real number (not a bool) with ``lo <= value <= hi``
    (each bound optional, inclusive) and, with ``positive``, ``value > 0``; else ``error`` whose
    message names ``name``, the value and the violated condition."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise error(f'{name}: expected a number, got {value!r}')
    v = float(value)
    if not math.isfinite(v):
        raise error(f'{name}: must be finite, got {value!r}')
    if positive and v <= 0.0:
        raise error(f'{name}: must be > 0, got {value!r}')
    if lo is not None and v < lo:
        raise error(f'{name}: {value!r} is below the minimum {lo!r} {unit}'.rstrip())
    if hi is not None and v > hi:
        raise error(f'{name}: {value!r} is above the maximum {hi!r} {unit}'.rstrip())
    return v


def finite_array(value: Any, name: str, shape: tuple[int, ...], *,
                 error: type[Exception] = ValueError) -> np.ndarray:
    """``value`` as a read-only float array (a copy) of ``shape`` with every entry finite; else
    ``error`` naming ``name``, the expected shape and what was wrong."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise error(f'{name}: expected a finite array of shape {shape}, got {value!r}') from None
    if arr.shape != shape:
        raise error(f'{name}: expected a finite array of shape {shape}, got shape {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise error(f'{name}: expected a finite array of shape {shape}, got non-finite values')
    arr.setflags(write=False)
    return arr


def finite_or_none(value: Any, shape: tuple[int, ...]) -> np.ndarray | None:
    """``value`` as a float array when it has ``shape`` and is finite, else None (never raises).

    Finite test: :math:`x \\cdot x` is finite (one BLAS call; an entry above 1e154 counts as
    non-finite, far beyond any physical input). No copy when ``value`` is a float array already.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return None
    if arr.shape != shape or not math.isfinite(np.vdot(arr, arr)):
        return None
    return arr
