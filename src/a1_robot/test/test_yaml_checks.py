"""The shared YAML checks: message format, number rules, mappings, dotted look-ups."""

import pytest

from a1_robot.yaml_checks import YamlChecks, is_finite_number, is_number


class DemoError(ValueError):
    pass


@pytest.fixture
def checks():
    return YamlChecks("demo.yaml", DemoError)


def test_numbers_are_ints_and_floats_but_not_booleans():
    assert is_number(3) and is_number(0.5) and is_number(float("nan"))
    assert not is_number(True) and not is_number("1.0") and not is_number(None)
    assert is_finite_number(-2.5) and not is_finite_number(float("inf"))


def test_fail_names_the_source_and_the_key(checks):
    error = checks.fail("a.b", "broken")
    assert isinstance(error, DemoError)
    assert str(error) == "demo.yaml: key 'a.b': broken"


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("x", "demo.yaml: key 'k': not a number: 'x'"),
        (False, "demo.yaml: key 'k': not a number: False"),
        (float("nan"), "demo.yaml: key 'k': not a finite number: nan"),
        (float("-inf"), "demo.yaml: key 'k': not a finite number: -inf"),
    ],
)
def test_number_refuses_non_numbers_and_non_finite_values(checks, value, message):
    with pytest.raises(DemoError) as info:
        checks.number(value, "k")
    assert str(info.value) == message


def test_number_wording_is_the_callers():
    checks = YamlChecks("f.yaml", DemoError, not_number="must be a number, got {value}")
    assert checks.number(2, "k") == 2.0 and isinstance(checks.number(2, "k"), float)
    with pytest.raises(DemoError, match=r"^f\.yaml: key 'k': must be a number, got 'two'$"):
        checks.number("two", "k")


def test_number_list_names_the_item(checks):
    assert checks.number_list([1, 2.5], "d") == [1.0, 2.5]
    with pytest.raises(DemoError, match=r"key 'd\[1\]': not a number"):
        checks.number_list([1, "x"], "d")
    with pytest.raises(DemoError, match=r"key 'd': must be a list of numbers, got float"):
        checks.number_list(0.7, "d")


def test_exact_mapping_names_the_first_unknown_then_the_first_missing_key(checks):
    assert checks.exact_mapping({"a": 1, "b": 2}, "top", {"a", "b"}) == {"a": 1, "b": 2}
    with pytest.raises(DemoError, match=r"key 'top\.c': unknown key"):
        checks.exact_mapping({"a": 1, "b": 2, "c": 3}, "top", {"a", "b"})
    with pytest.raises(DemoError, match=r"key 'b': missing"):
        checks.exact_mapping({"a": 1}, "", {"a", "b"})
    with pytest.raises(DemoError, match=r"key 'top': must be a mapping, got list"):
        checks.exact_mapping([1], "top", {"a"})


def test_lookup_walks_dotted_keys(checks):
    raw = {"grf": {"mu": 0.6}, "flat": 3}
    assert checks.lookup(raw, "grf.mu") == 0.6
    assert checks.lookup(raw, "flat") == 3
    with pytest.raises(DemoError, match=r"key 'grf\.nu': missing"):
        checks.lookup(raw, "grf.nu")
    with pytest.raises(DemoError, match=r"key 'flat': must be a mapping"):
        checks.lookup(raw, "flat.x")
