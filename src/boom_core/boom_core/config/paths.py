"""Where the config files are: the one lookup of the ``config/`` directory."""
from __future__ import annotations

import os
import pathlib


class ConfigDirError(FileNotFoundError):
    """No config directory was found; the message says where it was looked for."""


def default_config_dir() -> pathlib.Path:
    """The config directory (robot description, params files, scenarios, launch file).

    In this order: ``$BOOM_CONFIG_DIR``; the ``config/`` of a source tree above this file (the
    repository, also when the packages are installed into a venv inside it); ``./config`` of the
    working directory; ``<prefix>/share/boom_core/config`` of an installed boom_core (which installs
    every file of the repository's ``config/``). A candidate counts when it holds ``boom.yaml``.
    """
    env = os.environ.get('BOOM_CONFIG_DIR')
    if env:
        return pathlib.Path(env)
    here = pathlib.Path(__file__).resolve()
    candidates = [parent / 'config' for parent in here.parents] + [pathlib.Path.cwd() / 'config']
    for candidate in candidates:
        if (candidate / 'boom.yaml').is_file():
            return candidate
    try:
        from ament_index_python.packages import get_package_share_directory
        share = pathlib.Path(get_package_share_directory('boom_core')) / 'config'
    except Exception as exc:  # noqa: BLE001 - not installed in an ament prefix
        raise ConfigDirError(f'cannot find the config directory (set BOOM_CONFIG_DIR): looked above '
                             f'{here} and in {pathlib.Path.cwd()}; no ament package boom_core ({exc})') from None
    if not (share / 'boom.yaml').is_file():
        raise ConfigDirError(f'cannot find the config directory (set BOOM_CONFIG_DIR): {share} has no boom.yaml')
    return share
