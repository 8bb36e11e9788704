"""Find the repository's ``config/`` directory, wherever the code runs from.

Lookup order (first hit wins):

1. ``$A1_JUMP_CONFIG_DIR`` if set (an explicit override: it must exist, or we fail loudly rather
   than silently falling back to another set of gains and courses);
2. the source tree: ``<repo>/config`` next to ``src/a1_robot/``, which is what the editable venv
   install sees;
3. ``share/a1_robot/config`` of a colcon install, found through ``ament_index_python``.

A directory counts as a config directory when it holds :data:`MARKER_FILE`.

:func:`data_dir` finds the other top-level data directories (e.g. ``gaits/``) the same way.
"""

from __future__ import annotations

import os
from pathlib import Path

CONFIG_DIR_ENV = "A1_JUMP_CONFIG_DIR"
MARKER_FILE = "robot.yaml"
PACKAGE = "a1_robot"


class ConfigDirNotFoundError(FileNotFoundError):
    """Raised when no config directory can be found (the message lists where we looked)."""


class DataDirNotFoundError(FileNotFoundError):
    """Raised when no candidate holds the data asked for (the message lists where we looked)."""


def _source_tree_dir(subdir: str) -> Path:
    # <repo>/src/a1_robot/a1_robot/config_paths.py -> <repo>/<subdir>
    return Path(__file__).resolve().parents[3] / subdir


def _source_tree_config_dir() -> Path:
    return _source_tree_dir("config")


def _ament_share_dir(package: str, subdir: str) -> Path | None:
    try:
        from ament_index_python.packages import (
            PackageNotFoundError,
            get_package_share_directory,
        )
    except ImportError:
        return None
    try:
        return Path(get_package_share_directory(package)) / subdir
    except (PackageNotFoundError, ValueError, OSError):
        # OSError: ament_index_python raises it when AMENT_PREFIX_PATH is unset.
        return None


def _ament_share_config_dir() -> Path | None:
    return _ament_share_dir(PACKAGE, "config")


def config_dir() -> Path:
    """Return the project's config directory (see the module docstring for the lookup order).

    Raises:
        ConfigDirNotFoundError: if ``$A1_JUMP_CONFIG_DIR`` is set but holds no ``robot.yaml``,
            or if none of the candidates does.
    """
    override = os.environ.get(CONFIG_DIR_ENV)
    if override:
        path = Path(override).expanduser()
        if not (path / MARKER_FILE).is_file():
            raise ConfigDirNotFoundError(
                f"${CONFIG_DIR_ENV}={override!r} is not a config directory (no {MARKER_FILE})"
            )
        return path
    candidates = [_source_tree_config_dir()]
    if (candidates[0] / MARKER_FILE).is_file():
        return candidates[0]
    share = _ament_share_config_dir()
    if share is not None:
        candidates.append(share)
        if (share / MARKER_FILE).is_file():
            return share
    raise ConfigDirNotFoundError(
        f"no config directory with {MARKER_FILE} found; looked in {[str(c) for c in candidates]}; "
        f"set ${CONFIG_DIR_ENV} to point at one"
    )


def data_dir(subdir: str, package: str, pattern: str) -> Path:
    """Return the project's top-level data directory ``subdir`` (e.g. ``gaits``).

    Lookup order (first hit wins): beside the config directory (``config_dir().parent``, so
    ``$A1_JUMP_CONFIG_DIR`` moves it too), the source tree's ``<repo>/<subdir>``, then
    ``share/<package>/<subdir>`` of a colcon install (``package`` installs it).

    Args:
        subdir: the directory's name at the repository's top level.
        package: the ROS package whose share directory holds it once installed.
        pattern: a glob a directory must match at least one file of to count (``"*.npz"``).

    Raises:
        DataDirNotFoundError: no candidate holds such a file.
        ConfigDirNotFoundError: ``$A1_JUMP_CONFIG_DIR`` is set but is no config directory, or
            there is no config directory at all.
    """
    candidates = [config_dir().parent / subdir, _source_tree_dir(subdir)]
    share = _ament_share_dir(package, subdir)
    if share is not None:
        candidates.append(share)
    for candidate in dict.fromkeys(candidates):
        if any(candidate.glob(pattern)):
            return candidate
    raise DataDirNotFoundError(
        f"no {subdir} directory with {pattern} found; looked in "
        f"{[str(c) for c in dict.fromkeys(candidates)]}"
    )
