"""Where one controller step spends its time, statement by statement, inside the benchmark loop.

Run: .venv/bin/python benchmarks/profile_controller_step.py [top]

The functions ``Controller._run``, ``Controller._solve``, ``Controller._command`` and
``Kinematics.update`` are recompiled with a ``perf_counter_ns`` stamp after every top-level
statement (a compound statement, e.g. an ``if`` block, counts as one) and run on the inputs of
bench_controller.py; each interval is charged to the statement that ends it (a nested call's
first interval to its "(call)" line). The stamps add ~0.1 us each, so the total is above the
plain benchmark's; read the figures as shares. Prints the mean per step of the ``top`` (default
30) most expensive statements.
"""
from __future__ import annotations

import ast
import collections
import inspect
import sys
import textwrap
import time

import boom_core.control.controller as controller_mod
import boom_core.robot.kinematics as kinematics_mod
from bench_controller import DT, controller_inputs
from boom_core.robot.model import load_model

_STAMPS: list = []


def _instrument(owner, name: str, module) -> list[str]:
    """Replace ``owner.name`` by a copy that stamps the clock after each statement; its source lines."""
    src = textwrap.dedent(inspect.getsource(getattr(owner, name)))
    tree = ast.parse(src)
    fn = tree.body[0]

    def stamp(line: int) -> ast.stmt:
        return ast.parse(f'__stamps.append((({name!r}, {line}), __clock()))').body[0]

    body = [stamp(0)]
    for st in fn.body:
        if isinstance(st, ast.Return):
            body += [stamp(st.lineno), st]
        else:
            body += [st, stamp(st.lineno)]
    fn.body = body
    ast.fix_missing_locations(tree)
    scope = dict(vars(module), __stamps=_STAMPS, __clock=time.perf_counter_ns)
    exec(compile(tree, f'<instrumented {name}>', 'exec'), scope)
    setattr(owner, name, scope[fn.name])
    return src.splitlines()


def main(top: int = 30, steps: int = 3000) -> None:
    sources = {name: _instrument(owner, name, mod) for owner, name, mod in (
        (controller_mod.Controller, '_run', controller_mod), (controller_mod.Controller, '_solve', controller_mod),
        (controller_mod.Controller, '_command', controller_mod), (kinematics_mod.Kinematics, 'update', kinematics_mod))}
    model = load_model()
    inputs = controller_inputs(model)
    ctrl = controller_mod.Controller(model)
    spent: dict = collections.defaultdict(int)
    total = 0
    for i in range(steps):
        q, qd, sp, sensors = inputs[i % len(inputs)]
        _STAMPS.clear()
        t0 = time.perf_counter_ns()
        ctrl.step(q, qd, sp, sensors, DT)
        total += time.perf_counter_ns() - t0
        for (_, a), (key, b) in zip(_STAMPS, _STAMPS[1:]):
            spent[key] += b - a
    print(f'instrumented step: {total / steps / 1e3:.1f} us per step (mean of {steps})')
    for (name, line), ns in sorted(spent.items(), key=lambda kv: -kv[1])[:top]:
        text = sources[name][line - 1].strip() if line else '(call)'
        print(f'{ns / steps / 1e3:6.2f} us  {name:9s} {text[:88]}')


if __name__ == '__main__':
    main(*(int(a) for a in sys.argv[1:2]))
