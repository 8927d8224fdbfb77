"""Give pip-installed ament_python packages the executables layout of colcon.

colcon installs an ament_python package's console scripts to
``<prefix>/lib/<package>/<executable>`` (setup.cfg ``install_scripts``), which is
where ``ros2 run`` and ``boom run`` look them up through the ament index. pip
builds a wheel and ignores setup.cfg's ``[install]`` section, so its scripts land
in ``<prefix>/bin``. This script links each console script of the named
distributions into ``<prefix>/lib/<package>/``. Usage:

    python tools/link_ament_executables.py PKG [PKG ...]
"""
import os
import pathlib
import sys
from importlib import metadata


def link(packages: list[str], prefix: pathlib.Path) -> list[pathlib.Path]:
    """Create ``prefix/lib/<pkg>/<exe>`` -> ``prefix/bin/<exe>`` for every console script."""
    made = []
    for pkg in packages:
        dist = metadata.distribution(pkg)
        for ep in dist.entry_points:
            if ep.group != 'console_scripts':
                continue
            target = prefix / 'bin' / ep.name
            if not target.exists():
                raise SystemExit(f'{pkg}: console script {target} is missing')
            dest = prefix / 'lib' / pkg / ep.name
            dest.parent.mkdir(parents=True, exist_ok=True)
            if dest.is_symlink() or dest.exists():
                dest.unlink()
            os.symlink(target, dest)
            made.append(dest)
    return made


if __name__ == '__main__':
    for path in link(sys.argv[1:], pathlib.Path(sys.prefix)):
        print(f'linked {path}')
