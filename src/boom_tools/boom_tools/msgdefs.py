"""``ros2msg`` schema text of an installed message type, concatenated as rosbag2 does.

rosbag2 (``rosbag2_storage_mcap``'s message definition cache) stores, per
type, the ``.msg`` file text of the type followed by the text of every type
it depends on (transitively, each once, in first-use order), each preceded by
a line of 80 ``=`` and a ``MSG: pkg/Name`` line. The ``.msg`` files are read
from ``<prefix>/share/<pkg>/msg/<Name>.msg`` of the ament index.
"""
from __future__ import annotations

import functools
import pathlib
import re

SEPARATOR = '=' * 80
BUILTIN_TYPES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring', 'time', 'duration'})


class MessageDefinitionError(LookupError):
    """A message type or one of its dependencies has no installed ``.msg`` file."""


def split_type(type_name: str) -> tuple[str, str]:
    """``'pkg/msg/Name'`` or ``'pkg/Name'`` -> ``('pkg', 'Name')``."""
    parts = type_name.split('/')
    if len(parts) == 3 and parts[1] == 'msg':
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise MessageDefinitionError(f'message type {type_name!r}: expected pkg/msg/Name')


@functools.cache
def msg_file_text(package: str, name: str) -> str:
    """Text of ``<share>/<package>/msg/<name>.msg`` (ament index lookup)."""
    from ament_index_python.packages import (
        PackageNotFoundError,
        get_package_share_directory,
    )
    try:
        path = pathlib.Path(get_package_share_directory(package)) / 'msg' / f'{name}.msg'
    except PackageNotFoundError as exc:
        raise MessageDefinitionError(f'package {package!r} not in the ament index') from exc
    if not path.is_file():
        raise MessageDefinitionError(f'{package}/msg/{name}: no file {path}')
    return path.read_text(encoding='utf-8')


def field_dependencies(text: str, package: str) -> list[str]:
    """Non-builtin field types of a ``.msg`` text as ``pkg/Name`` in order of first use.

    Comments and constants (``TYPE NAME=value``) are skipped; array suffixes
    (``[]``, ``[N]``, ``[<=N]``) and string bounds (``string<=N``) are
    stripped; an unqualified type refers to ``package`` (``Header`` to
    ``std_msgs/Header``).
    """
    deps: list[str] = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        tokens = line.split()
        if len(tokens) < 2 or '=' in tokens[1] or (len(tokens) > 2 and tokens[2].startswith('=')):
            continue
        base = re.sub(r'\[.*\]$', '', tokens[0])
        base = re.sub(r'<=\d+$', '', base)
        if base in BUILTIN_TYPES:
            continue
        if '/' in base:
            pkg, name = split_type(base)
        elif base == 'Header':
            pkg, name = 'std_msgs', 'Header'
        else:
            pkg, name = package, base
        dep = f'{pkg}/{name}'
        if dep not in deps:
            deps.append(dep)
    return deps


@functools.cache
def message_definition(type_name: str) -> str:
    """The full ``ros2msg`` schema text of ``type_name`` (``pkg/msg/Name``), rosbag2 layout."""
    package, name = split_type(type_name)
    root = msg_file_text(package, name)
    order: list[str] = []
    stack = list(reversed(field_dependencies(root, package)))
    while stack:  # depth-first, each dependency once, in first-use order
        dep = stack.pop()
        if dep in order:
            continue
        order.append(dep)
        pkg, nm = split_type(dep)
        stack.extend(reversed([d for d in field_dependencies(msg_file_text(pkg, nm), pkg)
                               if d not in order]))
    parts = [root]
    for dep in order:
        pkg, nm = split_type(dep)
        parts.append(f'{SEPARATOR}\nMSG: {dep}\n{msg_file_text(pkg, nm)}')
    return '\n'.join(parts)


def message_class(type_name: str):
    """The Python class of ``pkg/msg/Name`` (as rosidl_runtime_py's ``get_message``)."""
    import importlib
    package, name = split_type(type_name)
    try:
        return getattr(importlib.import_module(f'{package}.msg'), name)
    except (ImportError, AttributeError) as exc:
        raise MessageDefinitionError(f'message type {type_name!r} is not importable: {exc}') from exc
