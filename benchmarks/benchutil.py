"""Shared timing helpers for the benchmark scripts (medians and p99, never means)."""
from __future__ import annotations

import os
import pathlib
import sys
import time
from collections.abc import Callable

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
for _d in sorted((ROOT / 'src').iterdir()):
    if (_d / 'package.xml').exists() and str(_d) not in sys.path:
        sys.path.insert(0, str(_d))


def time_calls(fn: Callable[[], object], repeats: int = 2000, warmup: int = 50) -> np.ndarray:
    """Wall time of each of ``repeats`` calls of ``fn`` [s], after ``warmup`` calls."""
    for _ in range(warmup):
        fn()
    out = np.empty(repeats)
    clock = time.perf_counter
    for i in range(repeats):
        t0 = clock()
        fn()
        out[i] = clock() - t0
    return out


def stats_us(samples: np.ndarray) -> dict:
    """Median, p99 and minimum of a sample of durations, in microseconds."""
    us = np.asarray(samples) * 1e6
    return {'p50': float(np.median(us)), 'p99': float(np.percentile(us, 99)), 'min': float(us.min())}


def report(name: str, samples: np.ndarray, unit_note: str = '') -> dict:
    """Print one line ``name: p50 .. us, p99 .. us`` and return the stats."""
    s = stats_us(samples)
    print(f'{name:<48s} p50 {s["p50"]:9.1f} us   p99 {s["p99"]:9.1f} us   {unit_note}', flush=True)
    return s


def machine_line() -> str:
    """One line describing where the figures were measured."""
    return f'python {sys.version.split()[0]}, {os.cpu_count()} cores, numpy {np.__version__}'
