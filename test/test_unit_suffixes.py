"""One unit-suffix dialect: the message layouts' ``_m_s``, ``_rad_s``, ``_m_s2`` everywhere.

The layouts of ``a1_robot.interfaces`` (and so every recorded bag's channel names) spell a
velocity ``_m_s``; a second spelling of the same unit in code, tests, settings or docs is one
more thing to remember and to grep for. The README's *Settings files* states the rule.
"""

import re
from pathlib import Path

from a1_robot import interfaces

REPO = Path(__file__).resolve().parents[1]
SCANNED_DIRS = ("src", "test", "benchmarks", "config", "docs", "scripts", "gaits")
SUFFIXES = (".py", ".yaml", ".md", ".xml", ".sh")
OTHER_DIALECT = re.compile(r"_(?:m" r"ps2?|rad" r"ps)(?![A-Za-z0-9])", re.IGNORECASE)
"""The other spelling, in any case (a constant's too; written in pieces so that this file does
not match itself)."""


def scanned_files() -> list[Path]:
    files = [REPO / "README.md"]
    for directory in SCANNED_DIRS:
        for path in sorted((REPO / directory).rglob("*")):
            parts = path.relative_to(REPO).parts
            if path.suffix in SUFFIXES and path.is_file() and not any(
                    part.startswith(".") or part in ("build", "install", "log", "__pycache__")
                    or part.endswith(".egg-info") for part in parts):
                files.append(path)
    return files


def test_no_name_spells_a_unit_the_other_way():
    found = []
    for path in scanned_files():
        for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            found += [f"{path.relative_to(REPO)}:{number}: {m.group(0)}"
                      for m in OTHER_DIALECT.finditer(line)]
    assert found == []


def test_the_scan_sees_the_layouts_dialect_and_would_see_the_other():
    channels = {c for layout in (interfaces.JUMP_REFERENCE_CHANNELS, interfaces.LOW_STATE_LAYOUT)
                for c in layout.channels}
    assert {"vx_m_s", "pitch_rate_rad_s", "imu_acc_x_m_s2"} <= channels
    assert not any(OTHER_DIALECT.search(c) for c in channels)
    assert [OTHER_DIALECT.search(f"vy_m{'ps'}").group(0), OTHER_DIALECT.search(
        f"a_m{'ps'}2 = 1").group(0)] == [f"_m{'ps'}", f"_m{'ps'}2"]
    assert OTHER_DIALECT.search(f"STD_M{'PS'} = 0.5").group(0) == f"_M{'PS'}"  # constants too
    assert REPO / "src" / "a1_robot" / "a1_robot" / "interfaces.py" in scanned_files()
