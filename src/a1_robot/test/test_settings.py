"""The one settings loader: keys from the fields, exact keys at every level, strict types."""

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from a1_robot.settings import (
    SettingError,
    load_settings,
    nest_dotted,
    parameter_specs,
    read_settings,
    setting,
)


class DemoError(ValueError):
    pass


def _mode(value: object) -> str:
    if value not in ("fast", "slow"):
        raise ValueError(f"must be fast or slow, got {value!r}")
    return str(value)


def _steps(value: object) -> tuple[tuple[str, float], ...]:
    if not isinstance(value, dict):
        raise ValueError("must be a mapping name: duration")
    for name, duration in value.items():
        if not duration > 0:
            raise SettingError(name, f"must be positive, got {duration!r}")
    return tuple(value.items())


@dataclass(frozen=True)
class Solver:
    tolerance: float = setting(gt=0.0)
    max_iter: int = setting(ge=1, doc="iteration cap")


@dataclass(frozen=True)
class Demo:
    rate_hz: float = setting(ge=1.0, le=100.0, note="what the loop holds")
    enabled: bool = setting()
    name: str = setting(min_length=1)
    gains: np.ndarray = setting("pd.gains", length=2, ge=0.0)
    limits: tuple[float, float] = setting("pd.limits")
    weights: tuple[float, ...] = setting(keys=("w.x", "w.z"), ge=0.0)
    solver: Solver = setting()
    options: dict = setting()
    mode: str = setting(parse=_mode)
    steps: tuple[tuple[str, float], ...] = setting(parse=_steps)
    margin_m: float = setting(default=0.05, ge=0.0)
    path: Path | None = field(default=None, compare=False)

    def setting_problems(self) -> Iterator[tuple[str, str]]:
        if self.limits[0] >= self.limits[1]:
            yield "limits", "must be increasing"


@dataclass(frozen=True)
class Outer:
    count: int = setting(ge=0)
    inner: Solver = setting("")


def document() -> dict:
    return {
        "rate_hz": 30, "enabled": True, "name": "demo",
        "pd": {"gains": [1.0, 2], "limits": [-1.0, 1.0]},
        "w": {"x": 1.0, "z": 0.0},
        "solver": {"tolerance": 1.0e-6, "max_iter": 10},
        "options": {"print_level": 5},
        "mode": "fast",
        "steps": {"up": 0.1, "down": 0.2},
    }


def read(raw: dict) -> Demo:
    return read_settings(Demo, raw, "demo.yaml", DemoError, path=Path("demo.yaml"))


def test_a_valid_document_reads_into_the_dataclass():
    demo = read(document())
    assert demo.rate_hz == 30.0 and isinstance(demo.rate_hz, float)  # an integer is promoted
    assert demo.gains.tolist() == [1.0, 2.0] and demo.gains.dtype == np.float64
    assert not demo.gains.flags.writeable
    assert demo.limits == (-1.0, 1.0) and demo.weights == (1.0, 0.0)
    assert demo.solver == Solver(tolerance=1.0e-6, max_iter=10)
    assert demo.options == {"print_level": 5} and demo.mode == "fast"
    assert demo.steps == (("up", 0.1), ("down", 0.2))
    assert demo.margin_m == 0.05  # optional: the field's default
    assert demo.path == Path("demo.yaml")  # not read: given by the caller
    assert read({**document(), "margin_m": 0}).margin_m == 0.0


def edit(path: str, value: object = None, drop: bool = False) -> dict:
    raw = document()
    *parents, last = path.split(".")
    node = raw
    for parent in parents:
        node = node[parent]
    if drop:
        del node[last]
    else:
        node[last] = value
    return raw


@pytest.mark.parametrize(("raw", "message"), [
    # the key tree, every level
    (edit("extra", 1), "key 'extra': unknown key (known: rate_hz, enabled, name, pd, w, "),
    (edit("pd.gain", 1), "key 'pd.gain': unknown key (known: gains, limits)"),
    (edit("solver.tol", 1), "key 'solver.tol': unknown key (known: tolerance, max_iter)"),
    (edit("w.y", 1), "key 'w.y': unknown key (known: x, z)"),
    (edit("pd.gains", drop=True), "key 'pd.gains': missing"),
    (edit("solver", drop=True), "key 'solver': missing"),
    (edit("pd", [1.0]), "key 'pd': must be a mapping, got list"),
    # strict types
    (edit("rate_hz", True), "key 'rate_hz': must be a finite number, got True"),
    (edit("rate_hz", "30"), "key 'rate_hz': must be a finite number, got '30'"),
    (edit("rate_hz", float("inf")), "key 'rate_hz': must be a finite number, got inf"),
    (edit("solver.max_iter", 10.0), "key 'solver.max_iter': must be an integer, got 10.0"),
    (edit("solver.max_iter", True), "key 'solver.max_iter': must be an integer, got True"),
    (edit("enabled", 1), "key 'enabled': must be true or false, got 1"),
    (edit("name", ""), "key 'name': must be a non-empty string, got ''"),
    (edit("name", 3), "key 'name': must be a non-empty string, got 3"),
    (edit("pd.gains", [1.0]), "key 'pd.gains': must be a list of 2 numbers, got 1"),
    (edit("pd.gains", 1.0), "key 'pd.gains': must be a list of 2 numbers, got float"),
    (edit("pd.gains", [1.0, "x"]), "key 'pd.gains[1]': must be a finite number, got 'x'"),
    (edit("pd.limits", [1.0, 2.0, 3.0]), "key 'pd.limits': must be a list of 2 numbers, got 3"),
    (edit("options", [1]), "key 'options': must be a mapping, got list"),
    (edit("mode", "medium"), "key 'mode': must be fast or slow, got 'medium'"),
    (edit("steps.down", -0.2), "key 'steps.down': must be positive, got -0.2"),
    (edit("steps", 0.2), "key 'steps': must be a mapping name: duration"),
    # bounds, with their note
    (edit("rate_hz", 0.5), "key 'rate_hz': must be >= 1.0 (what the loop holds), got 0.5"),
    (edit("rate_hz", 200), "key 'rate_hz': must be <= 100.0 (what the loop holds), got 200.0"),
    (edit("pd.gains", [1.0, -2.0]), "key 'pd.gains[1]': must be >= 0.0, got -2.0"),
    (edit("w.z", -1.0), "key 'w.z': must be >= 0.0, got -1.0"),
    (edit("solver.tolerance", 0.0), "key 'solver.tolerance': must be > 0.0, got 0.0"),
    (edit("solver.max_iter", 0), "key 'solver.max_iter': must be >= 1, got 0"),
    (edit("margin_m", -0.01), "key 'margin_m': must be >= 0.0, got -0.01"),
    # the class's own rules, named by the field's key
    (edit("pd.limits", [1.0, -1.0]), "key 'pd.limits': must be increasing"),
])
def test_each_problem_names_the_source_the_key_and_the_problem(raw, message):
    with pytest.raises(DemoError) as info:
        read(raw)
    assert str(info.value).startswith(f"demo.yaml: {message}")


def test_the_key_tree_is_checked_before_any_value():
    raw = edit("rate_hz", "bad")
    raw["solver"]["tol"] = 1
    with pytest.raises(DemoError, match=r"key 'solver\.tol': unknown key"):
        read(raw)


def test_a_document_that_is_not_a_mapping_is_refused():
    with pytest.raises(DemoError, match=r"^demo\.yaml: must be a YAML mapping at the top level, "
                                        r"got NoneType$"):
        read_settings(Demo, None, "demo.yaml", DemoError)


def test_a_nested_dataclass_may_sit_at_its_parents_level():
    outer = read_settings(Outer, {"count": 2, "tolerance": 0.1, "max_iter": 3}, "o", DemoError)
    assert outer == Outer(count=2, inner=Solver(tolerance=0.1, max_iter=3))
    with pytest.raises(DemoError, match=r"^o: key 'max_iter': missing$"):
        read_settings(Outer, {"count": 2, "tolerance": 0.1}, "o", DemoError)


def test_load_settings_reads_the_file_strictly(tmp_path):
    path = tmp_path / "outer.yaml"
    path.write_text("count: 1\ntolerance: 0.5\nmax_iter: 4\n")
    assert load_settings(Outer, path, DemoError, "outer config").inner.max_iter == 4
    path.write_text("count: 1\ntolerance: 0.5\nmax_iter: 4\ncount: 2\n")
    with pytest.raises(DemoError, match=r"cannot read outer config: line 4: key 'count' given "):
        load_settings(Outer, path, DemoError, "outer config")


def test_keys_specs_and_dotted_names_follow_the_fields():
    assert list(parameter_specs(Demo, read_only=False))[:7] == [
        "rate_hz", "enabled", "name", "pd.gains", "pd.limits", "w.x", "w.z"]
    specs = parameter_specs(Outer, read_only=True)
    assert list(specs) == ["count", "tolerance", "max_iter"]
    assert specs["max_iter"].description == "iteration cap (>= 1)"
    assert (specs["max_iter"].min_value, specs["max_iter"].max_value) == (1, None)
    assert specs["tolerance"].description.endswith("Solver.tolerance (> 0.0)")
    assert all(spec.read_only for spec in specs.values())
    assert nest_dotted({"count": 1, "solver.tolerance": 0.5, "solver.max_iter": 2}) == {
        "count": 1, "solver": {"tolerance": 0.5, "max_iter": 2}}
