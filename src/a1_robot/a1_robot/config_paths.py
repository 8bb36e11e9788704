"""Find the repository's ``config/`` directory, wherever the code runs from.

Lookup order (first hit wins):

1. ``$A1_JUMP_CONFIG_DIR`` if set (an explicit override: it must exist, or we fail loudly rather
   than silently falling back to another set of gains and courses);
2. the source tree: ``<repo>/config`` next to ``src/a1_robot/``, which is what the editable venv
   install sees;
3. ``share/a1_robot/config`` of a colcon install, found through ``ament_index_python``.

A directory counts as a config directory when it holds :data:`MARKER_FILE`.
"""

from __future__ import annotations

import os
from pathlib import Path

CONFIG_DIR_ENV = "A1_JUMP_CONFIG_DIR"
MARKER_FILE = "robot.yaml"
PACKAGE = "a1_robot"


class ConfigDirNotFoundError(FileNotFoundError):
    """Raised when no config directory can be found (the message lists where we looked)."""


def _source_tree_config_dir() -> Path:
    # <repo>/src/a1_robot/a1_robot/config_paths.py -> <repo>/config
    return Path(__file__).resolve().parents[3] / "config"


def _ament_share_config_dir() -> Path | None:
    try:
        from ament_index_python.packages import (
            PackageNotFoundError,
            get_package_share_directory,
        )
    except ImportError:
        return None
    try:
        return Path(get_package_share_directory(PACKAGE)) / "config"
    except (PackageNotFoundError, ValueError, OSError):
        # OSError: ament_index_python raises it when AMENT_PREFIX_PATH is unset.
        return None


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
