"""Finding the project's data directories (config/, gaits/) wherever the code runs from."""

from pathlib import Path

import pytest

from a1_robot.config_paths import (
    CONFIG_DIR_ENV,
    MARKER_FILE,
    ConfigDirNotFoundError,
    DataDirNotFoundError,
    data_dir,
)

REPO = Path(__file__).resolve().parents[3]


def test_data_dir_finds_the_source_tree_library(monkeypatch):
    monkeypatch.delenv(CONFIG_DIR_ENV, raising=False)
    assert data_dir("gaits", "jump_planner", "*.npz") == REPO / "gaits"


def test_data_dir_beside_an_overridden_config_dir_comes_first(monkeypatch, tmp_path):
    (tmp_path / "config").mkdir()
    (tmp_path / "config" / MARKER_FILE).write_text("")
    (tmp_path / "gaits").mkdir()
    (tmp_path / "gaits" / "periodic_D0.60.npz").write_bytes(b"")
    monkeypatch.setenv(CONFIG_DIR_ENV, str(tmp_path / "config"))
    assert data_dir("gaits", "jump_planner", "*.npz") == tmp_path / "gaits"


def test_data_dir_skips_a_directory_without_matching_files(monkeypatch, tmp_path):
    (tmp_path / "config").mkdir()
    (tmp_path / "config" / MARKER_FILE).write_text("")
    (tmp_path / "gaits").mkdir()
    (tmp_path / "gaits" / "README.md").write_text("no gaits here")
    monkeypatch.setenv(CONFIG_DIR_ENV, str(tmp_path / "config"))
    assert data_dir("gaits", "jump_planner", "*.npz") == REPO / "gaits"


def test_data_dir_names_where_it_looked(monkeypatch):
    monkeypatch.delenv(CONFIG_DIR_ENV, raising=False)
    with pytest.raises(DataDirNotFoundError, match=r"no no_such_dir directory with \*\.npz"):
        data_dir("no_such_dir", "jump_planner", "*.npz")


def test_data_dir_fails_loudly_on_a_bad_config_override(monkeypatch, tmp_path):
    monkeypatch.setenv(CONFIG_DIR_ENV, str(tmp_path))
    with pytest.raises(ConfigDirNotFoundError, match=CONFIG_DIR_ENV):
        data_dir("gaits", "jump_planner", "*.npz")
