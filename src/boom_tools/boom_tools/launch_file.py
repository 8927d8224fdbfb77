"""Strict reader of ROS 2 launch files in the YAML frontend format (what ``boom launch`` runs).

``launch`` and ``launch_ros`` are not installable here, so this module reads the
frontend's YAML form itself, with the tags, attributes, value types and
substitutions of the Jazzy frontend (``launch_yaml``, ``launch.actions.ExecuteProcess.parse``,
``launch_ros.actions.Node.parse``, ``DeclareLaunchArgument.parse``) that
``boom launch`` implements, and refuses everything else with a
:class:`LaunchFileError` naming the entity and the attribute:

* ``launch:`` a list of entities, each a mapping with one key, the tag;
* ``arg``: ``name`` (required), ``default``, ``description``, ``choice`` (list of ``value``);
* ``node``: ``pkg``, ``exec`` (required), ``name``, ``namespace``, ``exec_name``, ``args``,
  ``ros_args``, ``param`` (list of ``from`` [``allow_substs``] or ``name`` + ``value``),
  ``remap`` (list of ``from`` + ``to``), ``env`` (list of ``name`` + ``value``),
  ``respawn``, ``respawn_delay``, ``respawn_max_retries``, ``on_exit`` (``shutdown``),
  ``output``, ``sigterm_timeout``, ``sigkill_timeout``;
* ``if`` / ``unless`` on either (true / false / 1 / 0 after substitution);
* substitutions ``$(var NAME)``, ``$(env NAME [DEFAULT])``, ``$(find-pkg-share PKG)``,
  ``$(find-pkg-prefix PKG)``, ``$(dirname)``, nestable.

Types follow ``launch_yaml`` (no coercion, only checks): string attributes must be
YAML strings (``respawn: 'true'``), float attributes floats or strings, int
attributes ints or strings; a param ``value`` any scalar or list.
``respawn: 'true'`` together with ``on_exit: shutdown`` is refused: ``ros2 launch``
would shut the graph down at the node's first exit, ``boom launch`` would
respawn it, and the file must mean the same to both.

:func:`read_launch_file` parses and checks structure and types;
:meth:`LaunchDescription.evaluate` applies the launch arguments and substitutions and
returns one :class:`NodeSpec` per node whose condition holds.
:func:`missing_executables` checks every node against the ament index.
"""
from __future__ import annotations

import os
import pathlib
import re
import shlex
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import yaml

_NODE_ATTRS = {'pkg': str, 'exec': str, 'name': str, 'namespace': str, 'exec_name': str, 'args': str,
               'ros_args': str, 'respawn': str, 'respawn_delay': float, 'respawn_max_retries': int,
               'on_exit': str, 'output': str, 'sigterm_timeout': float, 'sigkill_timeout': float,
               'if': str, 'unless': str, 'param': list, 'remap': list, 'env': list}
_ARG_ATTRS = {'name': str, 'default': str, 'description': str, 'choice': list, 'if': str, 'unless': str}
#: frontend tags that exist in launch / launch_ros but that boom launch does not implement
_NOT_IMPLEMENTED_TAGS = ('let', 'group', 'include', 'executable', 'set_env', 'unset_env', 'append_env',
                         'push_ros_namespace', 'set_parameter', 'set_remap', 'timer', 'log',
                         'node_container', 'load_composable_node', 'set_parameters_from_file')
SUBSTITUTIONS = ('var', 'env', 'find-pkg-share', 'find-pkg-prefix', 'dirname')
_NAME = re.compile(r'^[A-Za-z_][A-Za-z0-9_]*$')
_NAMESPACE = re.compile(r'^/?([A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*)?$')


class LaunchFileError(ValueError):
    """A launch file boom launch cannot run; the message names the file, the entity and the attribute."""


@dataclass(frozen=True)
class LaunchArgument:
    """One ``arg``: its ``default`` (None = required) and ``choice`` values."""

    name: str
    default: str | None = None
    description: str = ''
    choices: tuple[str, ...] = ()
    condition: tuple[str, str] | None = None     # ('if' | 'unless', expression)


@dataclass(frozen=True)
class ParamFile:
    """``param: [{from: PATH}]``: ``--params-file PATH``."""

    path: str


@dataclass(frozen=True)
class ParamValue:
    """``param: [{name: N, value: V}]``: ``-p N:=V``."""

    name: str
    value: Any


@dataclass(frozen=True)
class NodeSpec:
    """One node with every substitution performed: what ``boom launch`` starts.

    ``label`` is ``exec_name`` (else the node name, else the executable): the output prefix and the
    name for ``--only`` / ``--exclude``. ``required`` is ``on_exit: shutdown``.
    """

    label: str
    package: str
    executable: str
    name: str = ''
    namespace: str = ''
    arguments: tuple[str, ...] = ()
    ros_arguments: tuple[str, ...] = ()
    params: tuple[ParamFile | ParamValue, ...] = ()
    remaps: tuple[tuple[str, str], ...] = ()
    env: tuple[tuple[str, str], ...] = ()
    required: bool = False
    respawn: bool = False
    respawn_delay: float = 0.0
    respawn_max_retries: int = -1
    sigterm_timeout: float | None = None
    sigkill_timeout: float | None = None
    output: str = ''

    def ros_command_tail(self) -> list[str]:
        """What follows the executable, in launch_ros's order: ``args``, ``--ros-args`` + ``ros_args``,
        then ``--ros-args -r __node:= -r __ns:=``, every param (``--params-file`` / ``-p``) in order, remaps."""
        tail = list(self.arguments)
        if self.ros_arguments:
            tail += ['--ros-args', *self.ros_arguments]
        ros = []
        if self.name:
            ros += ['-r', f'__node:={self.name}']
        if self.namespace:
            ros += ['-r', f'__ns:={self.namespace if self.namespace.startswith("/") else "/" + self.namespace}']
        for p in self.params:
            ros += (['--params-file', p.path] if isinstance(p, ParamFile)
                    else ['-p', f'{p.name}:={_param_text(p.value)}'])
        for src, dst in self.remaps:
            ros += ['-r', f'{src}:={dst}']
        return tail + (['--ros-args', *ros] if ros else [])


def _param_text(value: Any) -> str:
    """``-p name:=value`` text: YAML flow style (strings, numbers, booleans and lists keep their types)."""
    return yaml.safe_dump(value, default_flow_style=True, width=1 << 30).strip().removesuffix('...').strip()


@dataclass(frozen=True)
class NodeEntity:
    """A parsed ``node`` entity before substitution (attribute values as written)."""

    where: str
    attrs: Mapping[str, Any]


@dataclass(frozen=True)
class LaunchDescription:
    """A parsed launch file: its arguments and node entities, in file order."""

    path: pathlib.Path
    arguments: tuple[LaunchArgument, ...]
    nodes: tuple[NodeEntity, ...]
    _order: tuple[tuple[str, int], ...] = field(default=(), repr=False)   # (kind, index) in file order

    def evaluate(self, values: Mapping[str, str] | None = None) -> list[NodeSpec]:
        """Nodes whose condition holds, with the launch arguments ``values`` (``NAME:=VALUE``) applied.

        An argument not declared in the file, a required argument without a value or a value outside
        its ``choice`` list raises :class:`LaunchFileError`.
        """
        values = dict(values or {})
        declared = {a.name for a in self.arguments}
        unknown = sorted(set(values) - declared)
        if unknown:
            raise LaunchFileError(f'{self.path}: unknown launch argument(s) {unknown}; declared: {sorted(declared)}')
        ctx = _Context(self.path, {})
        nodes = []
        for kind, i in self._order:
            if kind == 'arg':
                arg = self.arguments[i]
                if arg.condition and not _condition(arg.condition, ctx, f'arg {arg.name}'):
                    continue
                if arg.name in values:
                    value = values[arg.name]
                elif arg.default is not None:
                    value = ctx.substitute(arg.default, f'arg {arg.name}.default')
                else:
                    raise LaunchFileError(f'{self.path}: launch argument {arg.name!r} is required '
                                          f'({arg.description or "no description"}); pass {arg.name}:=VALUE')
                if arg.choices and value not in arg.choices:
                    raise LaunchFileError(f'{self.path}: launch argument {arg.name}: {value!r} is not one of '
                                          f'{list(arg.choices)}')
                ctx.values[arg.name] = value
            else:
                spec = _evaluate_node(self.nodes[i], ctx)
                if spec is not None:
                    nodes.append(spec)
        labels = [n.label for n in nodes]
        dup = sorted({x for x in labels if labels.count(x) > 1})
        if dup:
            raise LaunchFileError(f'{self.path}: several nodes are labelled {dup} (set exec_name)')
        return nodes

    def all_nodes(self, values: Mapping[str, str] | None = None) -> list[tuple[str, str]]:
        """(pkg, exec) of every node entity whatever its condition (for :func:`missing_executables`)."""
        ctx = _Context(self.path, {a.name: v for a in self.arguments
                                   if (v := (values or {}).get(a.name, a.default)) is not None})
        return [(ctx.substitute(n.attrs['pkg'], f'{n.where}.pkg'), ctx.substitute(n.attrs['exec'], f'{n.where}.exec'))
                for n in self.nodes]


# ------------------------------------------------------------------------------ parsing

def read_launch_file(path: str | os.PathLike) -> LaunchDescription:
    """Parse ``path`` (YAML frontend); :class:`LaunchFileError` for anything this reader does not implement."""
    path = pathlib.Path(path)
    try:
        doc = yaml.safe_load(path.read_text(encoding='utf-8'))
    except OSError as exc:
        raise LaunchFileError(f'launch file {str(path)!r}: {exc}') from exc
    except yaml.YAMLError as exc:
        raise LaunchFileError(f'{path}: invalid YAML: {exc}') from exc
    if not isinstance(doc, dict) or list(doc) != ['launch'] or not isinstance(doc['launch'], list):
        raise LaunchFileError(f'{path}: expected a mapping with the single key `launch` holding a list of '
                              f'entities, got {type(doc).__name__} {list(doc) if isinstance(doc, dict) else ""}')
    args, nodes, order = [], [], []
    for i, entity in enumerate(doc['launch']):
        where = f'{path.name}: launch[{i}]'
        if not isinstance(entity, dict) or len(entity) != 1:
            raise LaunchFileError(f'{where}: an entity is a mapping with one key (its tag), got {entity!r}')
        (tag, body), = entity.items()
        if tag == 'arg':
            order.append(('arg', len(args)))
            args.append(_parse_arg(body, f'{where} (arg)'))
        elif tag == 'node':
            order.append(('node', len(nodes)))
            nodes.append(_parse_node(body, f'{where} (node)'))
        elif tag in _NOT_IMPLEMENTED_TAGS:
            raise LaunchFileError(f'{where}: tag {tag!r} is a launch frontend tag that boom launch does not '
                                  'implement (implemented: arg, node)')
        else:
            raise LaunchFileError(f'{where}: unknown tag {tag!r} (implemented: arg, node)')
    names = [a.name for a in args]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise LaunchFileError(f'{path}: launch argument(s) {dup} declared twice')
    return LaunchDescription(path, tuple(args), tuple(nodes), tuple(order))


def _check_attrs(body: Any, allowed: Mapping[str, type], where: str) -> dict:
    if not isinstance(body, dict):
        raise LaunchFileError(f'{where}: expected a mapping of attributes, got {body!r}')
    unknown = sorted(set(body) - set(allowed))
    if unknown:
        raise LaunchFileError(f'{where}: attribute(s) {unknown} not implemented by boom launch '
                              f'(implemented: {sorted(allowed)})')
    for key, value in body.items():
        _check_type(value, allowed[key], f'{where}.{key}')
    return body


def _check_type(value: Any, kind: type, where: str) -> None:
    """launch_yaml's check: strings for str attributes; float/int attributes may also be strings."""
    if kind is str:
        ok = isinstance(value, str)
    elif kind is float:
        ok = isinstance(value, (float, str))
    elif kind is int:
        ok = isinstance(value, (int, str)) and not isinstance(value, bool)
    elif kind is list:
        ok = isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)
    else:  # pragma: no cover - table error
        raise AssertionError(kind)
    if not ok:
        want = {str: 'a string (quote it)', float: 'a float or a string', int: 'an integer or a string',
                list: 'a non-empty list of mappings'}[kind]
        raise LaunchFileError(f'{where}: expected {want}, got {type(value).__name__} {value!r}')


def _condition_of(body: dict, where: str) -> tuple[str, str] | None:
    if 'if' in body and 'unless' in body:
        raise LaunchFileError(f'{where}: `if` and `unless` cannot be used together')
    for key in ('if', 'unless'):
        if key in body:
            return key, body[key]
    return None


def _parse_arg(body: Any, where: str) -> LaunchArgument:
    body = _check_attrs(body, _ARG_ATTRS, where)
    if 'name' not in body:
        raise LaunchFileError(f'{where}: attribute `name` is required')
    if not _NAME.match(body['name']):
        raise LaunchFileError(f'{where}.name: {body["name"]!r} is not a valid argument name')
    choices = []
    for j, c in enumerate(body.get('choice') or ()):
        c = _check_attrs(c, {'value': str}, f'{where}.choice[{j}]')
        if 'value' not in c:
            raise LaunchFileError(f'{where}.choice[{j}]: attribute `value` is required')
        choices.append(c['value'])
    return LaunchArgument(body['name'], body.get('default'), body.get('description', ''), tuple(choices),
                          _condition_of(body, where))


def _parse_node(body: Any, where: str) -> NodeEntity:
    body = _check_attrs(body, _NODE_ATTRS, where)
    if 'exec' not in body:
        raise LaunchFileError(f'{where}: attribute `exec` is required')
    if 'pkg' not in body:
        raise LaunchFileError(f'{where}: attribute `pkg` is required by boom launch (executables are '
                              'found through the ament index)')
    if 'on_exit' in body and body['on_exit'] != 'shutdown':
        raise LaunchFileError(f'{where}.on_exit: only `shutdown` is supported (as by the frontend), '
                              f'got {body["on_exit"]!r}')
    if 'on_exit' in body and 'respawn' in body and body['respawn'].strip().lower() not in ('false', '0'):
        raise LaunchFileError(f'{where}: respawn together with on_exit: shutdown: ros2 launch shuts the '
                              'graph down at the first exit, boom launch would respawn; choose one')
    _condition_of(body, where)
    for j, p in enumerate(body.get('param') or ()):
        w = f'{where}.param[{j}]'
        if 'from' in p:
            _check_attrs(p, {'from': str, 'allow_substs': str}, w)
            if 'allow_substs' in p:
                raise LaunchFileError(f'{w}.allow_substs: substitutions inside params files are not '
                                      'implemented by boom launch')
        elif 'name' in p:
            if 'param' in p:
                raise LaunchFileError(f'{w}: nested params are not implemented by boom launch')
            _check_type(p['name'], str, f'{w}.name')
            unknown = sorted(set(p) - {'name', 'value'})
            if unknown:
                raise LaunchFileError(f'{w}: attribute(s) {unknown} not implemented (implemented: name, value)')
            if 'value' not in p:
                raise LaunchFileError(f'{w}: a named param needs `value`')
            _check_param_value(p['value'], f'{w}.value')
        else:
            raise LaunchFileError(f'{w}: a param needs `from` (a params file) or `name` and `value`')
    for key, pair in (('remap', ('from', 'to')), ('env', ('name', 'value'))):
        for j, r in enumerate(body.get(key) or ()):
            r = _check_attrs(r, dict.fromkeys(pair, str), f'{where}.{key}[{j}]')
            missing = [k for k in pair if k not in r]
            if missing:
                raise LaunchFileError(f'{where}.{key}[{j}]: attribute(s) {missing} required')
    return NodeEntity(where, dict(body))


def _check_param_value(value: Any, where: str) -> None:
    """launch_yaml accepts a scalar (str, int, float, bool) or a uniform list of them."""
    scalar = (str, int, float, bool)
    if isinstance(value, list):
        kinds = {type(v) for v in value}
        if not all(isinstance(v, scalar) for v in value) or len(kinds - {str}) > 1:
            raise LaunchFileError(f'{where}: a list value must hold scalars of one type, got {value!r}')
    elif not isinstance(value, scalar):
        raise LaunchFileError(f'{where}: expected a scalar or a list, got {type(value).__name__} {value!r}')


# ------------------------------------------------------------------------------ evaluation

@dataclass
class _Context:
    path: pathlib.Path
    values: dict[str, str]

    def substitute(self, text: str, where: str) -> str:
        """``text`` with every ``$(...)`` substitution performed (nested ones first)."""
        out, i = [], 0
        while i < len(text):
            start = text.find('$(', i)
            if start < 0:
                out.append(text[i:])
                break
            out.append(text[i:start])
            depth, j = 1, start + 2
            while j < len(text) and depth:
                if text.startswith('$(', j):
                    depth, j = depth + 1, j + 2
                    continue
                depth += {'(': 1, ')': -1}.get(text[j], 0)
                j += 1
            if depth:
                raise LaunchFileError(f'{self.path.name}: {where}: unbalanced substitution in {text!r}')
            out.append(self._one(self.substitute(text[start + 2:j - 1], where), where))
            i = j
        return ''.join(out)

    def _one(self, body: str, where: str) -> str:
        try:
            words = shlex.split(body)
        except ValueError as exc:
            raise LaunchFileError(f'{self.path.name}: {where}: $({body}): {exc}') from exc
        if not words:
            raise LaunchFileError(f'{self.path.name}: {where}: empty substitution $()')
        name, args = words[0], words[1:]
        arity = {'var': (1, 1), 'env': (1, 2), 'find-pkg-share': (1, 1), 'find-pkg-prefix': (1, 1), 'dirname': (0, 0)}
        if name not in arity:
            raise LaunchFileError(f'{self.path.name}: {where}: substitution $({name} ...) is not implemented by '
                                  f'boom launch (implemented: {", ".join(SUBSTITUTIONS)})')
        lo, hi = arity[name]
        if not lo <= len(args) <= hi:
            raise LaunchFileError(f'{self.path.name}: {where}: $({body}): {name} takes {lo}..{hi} argument(s)')
        if name == 'var':
            if args[0] not in self.values:
                raise LaunchFileError(f'{self.path.name}: {where}: $(var {args[0]}): no launch argument '
                                      f'{args[0]!r} declared before this point (declared: {sorted(self.values)})')
            return self.values[args[0]]
        if name == 'env':
            if args[0] in os.environ:
                return os.environ[args[0]]
            if len(args) == 2:
                return args[1]
            raise LaunchFileError(f'{self.path.name}: {where}: $(env {args[0]}): environment variable not set')
        if name == 'dirname':
            return str(self.path.resolve().parent)
        from ament_index_python.packages import PackageNotFoundError, get_package_prefix, get_package_share_directory
        try:
            return get_package_share_directory(args[0]) if name == 'find-pkg-share' else get_package_prefix(args[0])
        except PackageNotFoundError as exc:
            raise LaunchFileError(f'{self.path.name}: {where}: $({name} {args[0]}): package not in the ament index '
                                  f'(AMENT_PREFIX_PATH={os.environ.get("AMENT_PREFIX_PATH", "")!r})') from exc


def _truth(text: str, where: str) -> bool:
    """launch's condition / boolean rule: true, false, 1, 0 (any case)."""
    low = text.strip().lower()
    if low in ('true', '1'):
        return True
    if low in ('false', '0'):
        return False
    raise LaunchFileError(f'{where}: {text!r} is not a boolean (true, false, 1, 0)')


def _condition(cond: tuple[str, str], ctx: _Context, where: str) -> bool:
    kind, expr = cond
    value = _truth(ctx.substitute(expr, f'{where}.{kind}'), f'{ctx.path.name}: {where}.{kind}')
    return value if kind == 'if' else not value


def _coerce(text: str) -> Any:
    """A substituted param value: int, float, bool (true/false) or the string (launch's type inference)."""
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return {'true': True, 'false': False}.get(text.lower(), text)


def _number(value: Any, kind: type, ctx: _Context, where: str):
    if isinstance(value, str):
        value = ctx.substitute(value, where)
        try:
            value = kind(value)
        except ValueError as exc:
            raise LaunchFileError(f'{ctx.path.name}: {where}: {value!r} is not a {kind.__name__}') from exc
    return value


def _evaluate_node(entity: NodeEntity, ctx: _Context) -> NodeSpec | None:
    a, w = entity.attrs, entity.where
    cond = _condition_of(a, w)
    if cond and not _condition(cond, ctx, w):
        return None

    def sub(key: str, default: str = '') -> str:
        return ctx.substitute(a[key], f'{w}.{key}') if key in a else default
    name, namespace = sub('name'), sub('namespace')
    if name and not _NAME.match(name):
        raise LaunchFileError(f'{w}.name: {name!r} is not a valid node name ([A-Za-z_][A-Za-z0-9_]*)')
    if namespace and not _NAMESPACE.match(namespace):
        raise LaunchFileError(f'{w}.namespace: {namespace!r} is not a valid namespace')
    params: list[ParamFile | ParamValue] = []
    for j, p in enumerate(a.get('param') or ()):
        if 'from' in p:
            params.append(ParamFile(ctx.substitute(p['from'], f'{w}.param[{j}].from')))
        else:
            v = p['value']
            if isinstance(v, str):
                v = _coerce(ctx.substitute(v, f'{w}.param[{j}].value'))
            elif isinstance(v, list):
                v = [_coerce(ctx.substitute(x, f'{w}.param[{j}].value')) if isinstance(x, str) else x for x in v]
            params.append(ParamValue(ctx.substitute(p['name'], f'{w}.param[{j}].name'), v))
    delay = _number(a.get('respawn_delay', 0.0), float, ctx, f'{w}.respawn_delay')
    if delay < 0.0:
        raise LaunchFileError(f'{w}.respawn_delay: must be >= 0, got {delay}')
    timeouts = {}
    for key in ('sigterm_timeout', 'sigkill_timeout'):
        if key in a:
            timeouts[key] = _number(a[key], float, ctx, f'{w}.{key}')
            if timeouts[key] < 0.0:
                raise LaunchFileError(f'{w}.{key}: must be >= 0, got {timeouts[key]}')
    executable = sub('exec')
    return NodeSpec(
        label=sub('exec_name') or name or executable, package=sub('pkg'), executable=executable, name=name,
        namespace=namespace,
        arguments=tuple(shlex.split(sub('args'))), ros_arguments=tuple(shlex.split(sub('ros_args'))),
        params=tuple(params),
        remaps=tuple((ctx.substitute(r['from'], f'{w}.remap'), ctx.substitute(r['to'], f'{w}.remap'))
                     for r in a.get('remap') or ()),
        env=tuple((ctx.substitute(e['name'], f'{w}.env'), ctx.substitute(e['value'], f'{w}.env'))
                  for e in a.get('env') or ()),
        required='on_exit' in a,
        respawn=_truth(sub('respawn', 'false'), f'{ctx.path.name}: {w}.respawn'),
        respawn_delay=float(delay),
        respawn_max_retries=int(_number(a.get('respawn_max_retries', -1), int, ctx, f'{w}.respawn_max_retries')),
        output=sub('output'), **timeouts)


# ------------------------------------------------------------------------------ ament index

def missing_executables(pairs: Sequence[tuple[str, str]]) -> list[str]:
    """Problems with (pkg, exec) pairs: a package not in the ament index, or no ``lib/<pkg>/<exec>``
    executable under its prefix (where ``ros2 run`` and ``ros2 launch`` look). Empty = all found."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    problems = []
    for pkg, exe in pairs:
        try:
            prefix = pathlib.Path(get_package_prefix(pkg))
        except PackageNotFoundError:
            problems.append(f'package {pkg!r} is not in the ament index')
            continue
        path = prefix / 'lib' / pkg / exe
        if not (path.is_file() and os.access(path, os.X_OK)):
            problems.append(f'{pkg}/{exe}: no executable {path}')
    return problems


def parse_launch_arguments(items: Sequence[str]) -> dict[str, str]:
    """``['a:=1', 'b:=x']`` -> ``{'a': '1', 'b': 'x'}`` (ros2 launch's argument form); ValueError otherwise."""
    out = {}
    for item in items:
        name, sep, value = item.partition(':=')
        if not sep or not _NAME.match(name):
            raise ValueError(f'launch argument {item!r}: expected NAME:=VALUE')
        out[name] = value
    return out
