"""Parameter schemas: one YAML file per node, the single place of each parameter's default, type,
unit, description, bounds and cross-parameter checks.

The format follows generate_parameter_library (ros2_controllers; not on PyPI, so this is our own
small loader of a subset of it, plus ``unit`` and ``cross_checks``)::

    boom_planner:                    # the node name: one entry per parameter below it
      safety_margin:
        type: double                 # bool | int | double | string | bool_array | int_array
                                     # | double_array | string_array
        default_value: 0.5
        unit: m                      # optional
        description: smallest admissible TCP clearance
        read_only: false             # optional (default false): true = set at start only
        validation:                  # optional, every entry checked
          bounds<>: [1.0e-4, 100.0]  # inclusive; scalars (arrays: element_bounds<>)
          gt_eq<>: [0.0]             # inclusive lower bound only (lt_eq<>: upper only)
          one_of<>: [[a, b]]         # strings: the allowed values
          fixed_size<>: [6]          # arrays: exactly this length
          size_one_of<>: [[0, 12]]   # arrays: one of these lengths
    cross_checks:                    # optional: rules over several parameters
      - rule: safety_margin < d0     # TERM OP TERM, TERM = [NUMBER *] NAME | NUMBER,
        unless: d0 <= 0.0            #   OP one of < <= > >= == != ; unless: skip when true
        description: the band only repels within d0

The files are package data of boom_core (``boom_core/config/schemas/<node>.yaml``, read with
importlib.resources), so the nodes, the lockstep simulation, the benchmarks and the tests read the
same file. :func:`load_schema` validates the schema itself (every default passes its own checks).
Values are plain Python: bool, int, float, str, lists of them; a double accepts an int.
"""
from __future__ import annotations

import array
import functools
import importlib.resources
import math
import operator
import pathlib
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import yaml

from boom_core.config.paths import default_config_dir


class SchemaError(ValueError):
    """A schema file is malformed; the message names the file and the parameter."""


class ParamError(ValueError):
    """A parameter value (or combination) is invalid; the message names the parameter and value."""


_SCALARS = {'bool': bool, 'int': int, 'double': float, 'string': str}
TYPES = tuple(_SCALARS) + tuple(f'{t}_array' for t in _SCALARS)
_VALIDATORS = ('bounds<>', 'element_bounds<>', 'gt_eq<>', 'lt_eq<>', 'one_of<>', 'fixed_size<>',
               'size_one_of<>')
_KEYS = {'type', 'default_value', 'unit', 'description', 'read_only', 'validation'}


@dataclass(frozen=True)
class ParamSpec:
    """One parameter of a schema. ``lo``/``hi``: inclusive bounds of a number or of every element of
    an array (None: unbounded); ``choices``: allowed strings; ``sizes``: allowed array lengths."""

    name: str
    type: str
    default: Any
    description: str
    unit: str = ''
    read_only: bool = False
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] = ()
    sizes: tuple[int, ...] = ()

    @property
    def is_array(self) -> bool:
        return self.type.endswith('_array')

    @property
    def element_type(self) -> str:
        """'bool', 'int', 'double' or 'string' (of the value or of each element)."""
        return self.type.removesuffix('_array')

    def coerce(self, value: Any) -> Any:
        """``value`` as this parameter's plain-Python value (int -> float for doubles, sequences ->
        lists), checked against type, finiteness, bounds, choices and sizes; ParamError otherwise."""
        if self.is_array:
            if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple, array.array)):
                raise ParamError(f'{self.name}: expected a list of {self.element_type} values, got {value!r}')
            items = [self._element(v, f'{self.name}[{i}]', value) for i, v in enumerate(value)]
            if self.sizes and len(items) not in self.sizes:
                want = ' or '.join(str(n) for n in self.sizes)
                raise ParamError(f'{self.name}: expected {want} values, got {len(items)}: {list(value)!r}')
            return items
        return self._element(value, self.name, value)

    def _element(self, v: Any, where: str, whole: Any) -> Any:
        kind = self.element_type
        if kind == 'bool':
            if not isinstance(v, bool):
                raise ParamError(f'{where}: expected a bool, got {whole!r}')
            return v
        if kind == 'string':
            if not isinstance(v, str):
                raise ParamError(f'{where}: expected a string, got {whole!r}')
            if self.choices and v not in self.choices:
                raise ParamError(f'{where}: {v!r} is not one of {list(self.choices)}')
            return v
        if isinstance(v, bool) or not isinstance(v, (int, float)) or (kind == 'int' and not isinstance(v, int)):
            raise ParamError(f'{where}: expected {"an integer" if kind == "int" else "a number"}, got {whole!r}')
        if not math.isfinite(v):
            raise ParamError(f'{where}: must be finite, got {whole!r}')
        unit = f' {self.unit}' if self.unit else ''
        if self.lo is not None and v < self.lo:
            raise ParamError(f'{where}: {v!r} is below the minimum {self.lo!r}{unit}')
        if self.hi is not None and v > self.hi:
            raise ParamError(f'{where}: {v!r} is above the maximum {self.hi!r}{unit}')
        return int(v) if kind == 'int' else float(v)

    def check(self, value: Any) -> str | None:
        """The reason ``value`` is refused, or None."""
        try:
            self.coerce(value)
        except ParamError as exc:
            return str(exc)
        return None

    def summary(self) -> str:
        """Description with unit, bounds and choices, as shown by ``ros2 param describe``."""
        text = self.description + (f' [{self.unit}]' if self.unit else '')
        if self.lo is not None or self.hi is not None:
            lo = '-inf' if self.lo is None else repr(self.lo)
            hi = 'inf' if self.hi is None else repr(self.hi)
            text += f' ({"each element " if self.is_array else ""}in [{lo}, {hi}])'
        if self.choices:
            text += ' (one of: ' + ', '.join(self.choices) + ')'
        if self.sizes:
            text += ' (' + ' or '.join(str(n) for n in self.sizes) + ' values)'
        return text


_OPS = {'<': operator.lt, '<=': operator.le, '>': operator.gt, '>=': operator.ge,
        '==': operator.eq, '!=': operator.ne}
_NUMBER = r'[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?'
_TERM = rf'(?:(?P<{{g}}k>{_NUMBER})\s*\*\s*)?(?P<{{g}}n>[A-Za-z_]\w*)|(?P<{{g}}c>{_NUMBER})'
_COMPARISON = re.compile(rf'^\s*(?:{_TERM.format(g="a")})\s*(?P<op><=|>=|==|!=|<|>)\s*'
                         rf'(?:{_TERM.format(g="b")})\s*$')


@dataclass(frozen=True)
class _Term:
    factor: float
    name: str | None          # None: a constant (``factor``)

    def value(self, values: Mapping[str, Any]) -> float:
        return self.factor if self.name is None else self.factor * values[self.name]

    def text(self, values: Mapping[str, Any]) -> str:
        if self.name is None:
            return repr(self.factor)
        scale = '' if self.factor == 1.0 else f'{self.factor!r} * '
        return f'{scale}{self.name} = {scale}{values[self.name]!r}'


@dataclass(frozen=True)
class Comparison:
    """``lhs op rhs`` over parameter values (see the module docstring for the grammar)."""

    text: str
    lhs: _Term
    op: str
    rhs: _Term

    @classmethod
    def parse(cls, text: str) -> Comparison:
        m = _COMPARISON.match(str(text))
        if m is None:
            raise SchemaError(f'cross check {text!r}: expected "TERM OP TERM" with TERM = [NUMBER *] NAME | NUMBER')

        def term(g):
            if m.group(f'{g}c') is not None:
                return _Term(float(m.group(f'{g}c')), None)
            return _Term(float(m.group(f'{g}k') or 1.0), m.group(f'{g}n'))
        return cls(str(text).strip(), term('a'), m.group('op'), term('b'))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(t.name for t in (self.lhs, self.rhs) if t.name is not None)

    def holds(self, values: Mapping[str, Any]) -> bool:
        return _OPS[self.op](self.lhs.value(values), self.rhs.value(values))


@dataclass(frozen=True)
class CrossCheck:
    """A rule over several parameters: ``rule`` must hold unless ``unless`` holds."""

    rule: Comparison
    unless: Comparison | None
    description: str

    @property
    def names(self) -> tuple[str, ...]:
        extra = self.unless.names if self.unless is not None else ()
        return tuple(dict.fromkeys(self.rule.names + extra))

    def violation(self, values: Mapping[str, Any]) -> str | None:
        """The reason ``values`` break this rule (naming the parameters and values), or None."""
        if self.unless is not None and self.unless.holds(values):
            return None
        if self.rule.holds(values):
            return None
        r = self.rule
        why = f': {self.description}' if self.description else ''
        return f'{r.lhs.text(values)} must be {r.op} {r.rhs.text(values)}{why}'


@dataclass(frozen=True)
class NodeSchema:
    """The parameters of one node (in file order) and its cross checks."""

    node: str
    source: str
    params: Mapping[str, ParamSpec]
    cross_checks: tuple[CrossCheck, ...] = field(default=())

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.params)

    def default(self, name: str) -> Any:
        """The default of ``name`` (a fresh list for arrays)."""
        d = self._spec(name).default
        return list(d) if isinstance(d, list) else d

    def defaults(self, names: Iterable[str] | None = None) -> dict:
        return {n: self.default(n) for n in (self.names if names is None else names)}

    def _spec(self, name: str) -> ParamSpec:
        try:
            return self.params[name]
        except KeyError:
            raise ParamError(f'{self.node}: unknown parameter {name!r}; known: {sorted(self.params)}') from None

    def resolve(self, overrides: Mapping[str, Any] | None = None, names: Iterable[str] | None = None,
                error: type[Exception] = ParamError, where: str | None = None) -> dict:
        """``{name: value}`` of ``names`` (default: every parameter): the defaults overlaid by
        ``overrides``, each value checked and the cross checks among ``names`` applied.

        Raises ``error`` (a ParamError by default) naming the parameter (prefixed ``where``, default
        the node name) and value: unknown name, wrong type or length, non-finite, out of bounds, a
        violated cross check.
        """
        where = self.node if where is None else where
        wanted = self.names if names is None else tuple(names)
        overrides = dict(overrides or {})
        unknown = sorted(set(overrides) - set(wanted))
        if unknown:
            raise error(f'{where}: unknown parameter(s) {unknown}; known: {sorted(wanted)}')
        values = {}
        for name in wanted:
            spec = self._spec(name)
            try:
                values[name] = spec.coerce(overrides[name]) if name in overrides else self.default(name)
            except ParamError as exc:
                raise error(f'{where}.{exc}') from None
        reason = self.cross_check(values)
        if reason:
            raise error(f'{where}.{reason}')
        return values

    def cross_check(self, values: Mapping[str, Any]) -> str | None:
        """The first violated cross check among the parameters present in ``values``, or None."""
        for check in self.cross_checks:
            if all(n in values for n in check.names):
                reason = check.violation(values)
                if reason:
                    return reason
        return None

    def check_change(self, current: Mapping[str, Any], changes: Mapping[str, Any]) -> tuple[dict, str | None]:
        """Validate a change before anything is applied: ``(coerced changes, None)`` when every changed
        value passes its checks and the resulting set passes every cross check, else ``({}, reason)``
        naming the parameter. ``current`` (the node's values) is not modified."""
        coerced = {}
        for name, value in changes.items():
            if name not in self.params:
                return {}, f'{name}: not a parameter of {self.node}'
            try:
                coerced[name] = self.params[name].coerce(value)
            except ParamError as exc:
                return {}, str(exc)
        reason = self.cross_check({**current, **coerced})
        return ({}, reason) if reason else (coerced, None)


# ------------------------------------------------------------------ loading

def _schema_dir():
    return importlib.resources.files('boom_core.config') / 'schemas'


def schema_nodes() -> tuple[str, ...]:
    """Node names that have a schema file."""
    return tuple(sorted(p.name.removesuffix('.yaml') for p in _schema_dir().iterdir()
                        if p.name.endswith('.yaml')))


@functools.cache
def load_schema(node: str) -> NodeSchema:
    """The validated schema of ``node`` (``schemas/<node>.yaml``); SchemaError when malformed."""
    res = _schema_dir() / f'{node}.yaml'
    if not res.is_file():
        raise SchemaError(f'no parameter schema for node {node!r}; schemas: {list(schema_nodes())}')
    return parse_schema(yaml.safe_load(res.read_text(encoding='utf-8')), str(res))


def parse_schema(doc: Any, source: str = '<schema>') -> NodeSchema:
    """A :class:`NodeSchema` from the parsed YAML ``doc`` (see the module docstring)."""
    if not isinstance(doc, dict):
        raise SchemaError(f'{source}: expected a mapping')
    nodes = [k for k in doc if k != 'cross_checks']
    if len(nodes) != 1 or not isinstance(doc[nodes[0]], dict):
        raise SchemaError(f'{source}: expected one node entry (and optional cross_checks), got {list(doc)}')
    node = nodes[0]
    params = {name: _parse_param(name, entry, f'{source}: {node}.{name}') for name, entry in doc[node].items()}
    checks = []
    for i, entry in enumerate(doc.get('cross_checks') or ()):
        where = f'{source}: cross_checks[{i}]'
        if not isinstance(entry, dict) or 'rule' not in entry or set(entry) - {'rule', 'unless', 'description'}:
            raise SchemaError(f'{where}: expected {{rule, unless (optional), description}}, got {entry!r}')
        try:
            check = CrossCheck(Comparison.parse(entry['rule']),
                               Comparison.parse(entry['unless']) if entry.get('unless') else None,
                               str(entry.get('description', '')))
        except SchemaError as exc:
            raise SchemaError(f'{where}: {exc}') from None
        for name in check.names:
            spec = params.get(name)
            if spec is None or spec.type not in ('int', 'double'):
                raise SchemaError(f'{where}: {name!r} is not a numeric parameter of {node}')
        reason = check.violation({n: params[n].default for n in check.names})
        if reason:
            raise SchemaError(f'{where}: the defaults break the rule: {reason}')
        checks.append(check)
    return NodeSchema(node, source, params, tuple(checks))


def _pair(value: Any, where: str, key: str) -> tuple:
    if not isinstance(value, list) or len(value) != 2:
        raise SchemaError(f'{where}: {key} expects [lower, upper], got {value!r}')
    return tuple(None if v is None else float(v) for v in value)


def _parse_param(name: str, entry: Any, where: str) -> ParamSpec:
    if not isinstance(entry, dict):
        raise SchemaError(f'{where}: expected a mapping of {sorted(_KEYS)}')
    unknown = sorted(set(entry) - _KEYS)
    if unknown or 'type' not in entry or 'default_value' not in entry or 'description' not in entry:
        raise SchemaError(f'{where}: needs type, default_value and description; unknown keys {unknown}')
    kind = entry['type']
    if kind not in TYPES:
        raise SchemaError(f'{where}: type {kind!r} is not one of {list(TYPES)}')
    lo = hi = None
    choices, sizes = (), ()
    for key, arg in (entry.get('validation') or {}).items():
        if key not in _VALIDATORS:
            raise SchemaError(f'{where}: validation {key!r} is not one of {list(_VALIDATORS)}')
        array_only = key in ('element_bounds<>', 'fixed_size<>', 'size_one_of<>')
        if array_only != kind.endswith('_array') and key not in ('gt_eq<>', 'lt_eq<>', 'one_of<>'):
            raise SchemaError(f'{where}: {key} does not apply to type {kind}')
        if key in ('bounds<>', 'element_bounds<>'):
            lo, hi = _pair(arg, where, key)
        elif key == 'gt_eq<>':
            lo = float(arg[0])
        elif key == 'lt_eq<>':
            hi = float(arg[0])
        elif key == 'one_of<>':
            choices = tuple(str(c) for c in arg[0])
        elif key == 'fixed_size<>':
            sizes = (int(arg[0]),)
        else:
            sizes = tuple(int(n) for n in arg[0])
    spec = ParamSpec(name, kind, None, str(entry['description']), str(entry.get('unit', '')),
                     bool(entry.get('read_only', False)), lo, hi, choices, sizes)
    try:
        default = spec.coerce(entry['default_value'])
    except ParamError as exc:
        raise SchemaError(f'{where}: default_value: {exc}') from None
    return ParamSpec(name, kind, default, spec.description, spec.unit, spec.read_only, lo, hi, choices, sizes)


# ------------------------------------------------------------------ params files

def read_params_file(path: str | pathlib.Path, node: str) -> dict:
    """The ``ros__parameters`` of ``node`` in a ROS params file (``{}`` when the file has none)."""
    path = pathlib.Path(path)
    with open(path, encoding='utf-8') as fh:
        doc = yaml.safe_load(fh) or {}
    section = doc.get(node) if isinstance(doc, dict) else None
    if section is None:
        return {}
    if not isinstance(section, dict) or not isinstance(section.get('ros__parameters', {}), dict):
        raise ParamError(f'{path}: {node}: expected a ros__parameters mapping')
    return dict(section.get('ros__parameters') or {})


def node_values(node: str, params_file: str | pathlib.Path | None = None, config_dir=None,
                error: type[Exception] = ParamError) -> dict:
    """Every parameter of ``node`` as the node would run with ``params_file`` (a name in the config
    directory or a path; None: the schema defaults alone), validated like the node validates them."""
    overrides = {}
    if params_file is not None:
        path = pathlib.Path(params_file)
        if not path.is_absolute() and not path.exists():
            path = pathlib.Path(config_dir or default_config_dir()) / path
        overrides = read_params_file(path, node)
    return load_schema(node).resolve(overrides, error=error)
