"""Child-process plumbing shared by ``boom launch`` and the test harness.

Stopping follows ros2 launch's ``ExecuteLocal`` escalation: SIGINT, then
SIGTERM after ``sigterm_timeout`` seconds, then SIGKILL after a further
``sigkill_timeout`` seconds. A process that had to be SIGKILLed cannot remove
its Fast DDS shared-memory segments, so the segments it had mapped (read from
``/proc/<pid>/maps`` before the kill) are removed afterwards (shared port
segments only when no other live process maps them).
"""
from __future__ import annotations

import os
import pathlib
import re
import shutil
import signal
import subprocess
import sys
from dataclasses import dataclass

SHM_DIR = pathlib.Path('/dev/shm')
SHM_PREFIX = 'fastrtps_'


@dataclass(frozen=True)
class StopResult:
    """How a process ended: its exit code and the last signal that was needed.

    ``returncode`` follows :class:`subprocess.Popen` (negative = killed by that
    signal); ``escalation`` is ``'none'`` (had already exited), ``'SIGINT'``,
    ``'SIGTERM'`` or ``'SIGKILL'``; ``removed_shm`` lists segments cleaned up.
    """

    returncode: int
    escalation: str
    removed_shm: tuple[str, ...] = ()


def mapped_shm_segments(pid: int) -> set[str]:
    """Paths of Fast DDS segments (``/dev/shm/fastrtps_*``) mapped by ``pid``; empty if gone."""
    try:
        with open(f'/proc/{pid}/maps', encoding='utf-8', errors='replace') as f:
            paths = {line.split(maxsplit=5)[-1].strip() for line in f if str(SHM_DIR) in line}
    except OSError:
        return set()
    return {p for p in paths if pathlib.Path(p).name.startswith(SHM_PREFIX)}


def _mapped_by_anyone(exclude_pid: int) -> set[str]:
    """Every Fast DDS segment mapped by a live process other than ``exclude_pid``."""
    used: set[str] = set()
    for entry in pathlib.Path('/proc').iterdir():
        if entry.name.isdigit() and int(entry.name) != exclude_pid:
            used |= mapped_shm_segments(int(entry.name))
    return used


def remove_shm_segments(segments: set[str], dead_pid: int) -> tuple[str, ...]:
    """Remove the segments a dead process mapped, with their ``_el`` lock file and ``sem.*_mutex``.

    Its own data segments (``fastrtps_<hex>``) are always removed: peers that
    still map them keep a valid mapping, only the name goes. Port segments
    (``fastrtps_port<N>``) are shared by every participant listening on that
    port and are removed only when no live process maps them.
    """
    removed = []
    ports = {s for s in segments if pathlib.Path(s).name.startswith(SHM_PREFIX + 'port')}
    in_use = _mapped_by_anyone(dead_pid) if ports else set()
    for seg in sorted((segments - ports) | (ports - in_use)):
        path = pathlib.Path(seg)
        for extra in (path, path.with_name(path.name + '_el'),
                      path.with_name('sem.' + path.name + '_mutex')):
            try:
                extra.unlink()
                removed.append(str(extra))
            except FileNotFoundError:
                pass
            except OSError:  # pragma: no cover - permissions
                pass
    return tuple(removed)


def remove_stale_shm() -> tuple[str, ...]:
    """Remove every Fast DDS segment in /dev/shm that no live process maps (left by processes that
    died or exited without cleaning up: this Fast DDS build keeps port segments after a clean exit).

    A segment nobody maps is used by nobody; the files of running participants stay.
    """
    present = {str(p) for p in SHM_DIR.glob(SHM_PREFIX + '*') if not p.name.endswith('_el')}
    return remove_shm_segments(present - _mapped_by_anyone(-1), -1)


def stop_process(proc: subprocess.Popen, sigterm_timeout: float = 5.0,
                 sigkill_timeout: float = 5.0, first_signal: int = signal.SIGINT) -> StopResult:
    """Stop ``proc``: ``first_signal``, SIGTERM after ``sigterm_timeout`` s, SIGKILL after ``sigkill_timeout`` s.

    Returns the exit code and the escalation used. After a SIGKILL the
    process's Fast DDS shared-memory segments are removed.
    """
    if proc.poll() is not None:
        return StopResult(proc.returncode, 'none')
    steps = [(first_signal, sigterm_timeout), (signal.SIGTERM, sigkill_timeout)]
    if first_signal == signal.SIGTERM:
        steps = [(signal.SIGTERM, sigterm_timeout)]
    for sig, timeout in steps:
        try:
            proc.send_signal(sig)
        except ProcessLookupError:
            break
        try:
            return StopResult(proc.wait(timeout), signal.Signals(sig).name)
        except subprocess.TimeoutExpired:
            continue
    if proc.poll() is not None:
        return StopResult(proc.returncode, signal.Signals(steps[-1][0]).name)
    return kill_process(proc)


def kill_process(proc: subprocess.Popen) -> StopResult:
    """SIGKILL ``proc`` now, wait for it and remove the shared-memory segments it leaves behind."""
    segments = mapped_shm_segments(proc.pid)
    try:
        proc.kill()
    except ProcessLookupError:
        pass
    code = proc.wait()
    return StopResult(code, 'SIGKILL', remove_shm_segments(segments, proc.pid))


def resolve_executable(package: str, executable: str) -> list[str]:
    """Command line for ``package``/``executable``, as ``ros2 run`` resolves it.

    First ``<prefix>/lib/<package>/<executable>`` from the ament index
    (``AMENT_PREFIX_PATH``); when the package is not installed or lacks that
    executable, ``python -m <package>.<module>`` of the working tree, with the
    module named after the console script's target in ``setup.py`` or, failing
    that, after the executable itself. Raises ``LookupError`` naming both.
    """
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_prefix
        try:
            prefix = pathlib.Path(get_package_prefix(package))
            candidate = prefix / 'lib' / package / executable
            if candidate.is_file() and os.access(candidate, os.X_OK):
                return [str(candidate)]
        except PackageNotFoundError:
            pass
    except ImportError:  # pragma: no cover - ament_index_python is a dependency
        pass
    command = working_tree_command(package, executable)
    if command is None:
        raise LookupError(f'executable {executable!r} of package {package!r} not found in the '
                          f'ament index (AMENT_PREFIX_PATH={os.environ.get("AMENT_PREFIX_PATH", "")!r}) '
                          'nor as a console script or module of the working tree')
    return command


def working_tree_command(package: str, executable: str) -> list[str] | None:
    """``python`` command running ``executable`` of ``package`` from ``sys.path``, or None.

    The console script ``executable = module:function`` declared in the
    package's ``setup.py`` wins; otherwise ``python -m <package>.<executable>``
    when such a module exists.
    """
    import importlib.util
    try:
        spec = importlib.util.find_spec(package)
    except (ModuleNotFoundError, ValueError):
        return None
    if spec is None:
        return None
    for location in spec.submodule_search_locations or ():
        setup_py = pathlib.Path(location).parent / 'setup.py'
        if setup_py.is_file():
            m = re.search(rf"""['"]\s*{re.escape(executable)}\s*=\s*([\w.]+)\s*:\s*(\w+)\s*['"]""",
                          setup_py.read_text(encoding='utf-8'))
            if m:
                module, func = m.groups()
                return [sys.executable, '-c',
                        f'import sys; from {module} import {func} as _m; sys.exit(_m())']
    name = f'{package}.{executable}'
    if importlib.util.find_spec(name) is not None:
        return [sys.executable, '-m', name]
    return None


def which(name: str) -> str | None:
    """``shutil.which`` also looking next to the running interpreter (venv ``bin/``)."""
    return shutil.which(name) or shutil.which(name, path=str(pathlib.Path(sys.executable).parent))
