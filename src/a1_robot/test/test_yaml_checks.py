"""The shared YAML checks: the strict file loader, message format, number rules, mappings."""

import pytest

from a1_robot.yaml_checks import YamlChecks, is_finite_number, is_number, load_yaml_file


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


def write(tmp_path, content):
    path = tmp_path / "demo.yaml"
    path.write_bytes(content.encode() if isinstance(content, str) else content)
    return path


def test_load_yaml_file_reads_one_document(tmp_path):
    assert load_yaml_file(write(tmp_path, "a: 1\nb: {c: [2, 3]}\n"), DemoError, "demo") == {
        "a": 1, "b": {"c": [2, 3]},
    }
    assert load_yaml_file(write(tmp_path, ""), DemoError, "demo") is None


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("a: 1\nb: 2\na: 3\n", "line 3: key 'a' given twice (first at line 1)"),
        ("top:\n  x: 1\n  y: 2\n  x: 1\n", "line 4: key 'x' given twice (first at line 2)"),
        ("- {k: 1, k: 2}\n", "line 1: key 'k' given twice (first at line 1)"),
        ("1: a\n1: b\n", "line 2: key 1 given twice (first at line 1)"),
    ],
)
def test_load_yaml_file_refuses_a_repeated_key_naming_file_key_and_line(tmp_path, text, reason):
    path = write(tmp_path, text)
    with pytest.raises(DemoError) as info:
        load_yaml_file(path, DemoError, "demo")
    assert str(info.value) == f"{path}: cannot read demo: {reason}"


def test_load_yaml_file_lets_a_merged_key_be_overridden(tmp_path):
    path = write(tmp_path, "base: &b {x: 1, y: 2}\nderived:\n  <<: *b\n  x: 5\n")
    assert load_yaml_file(path, DemoError, "demo")["derived"] == {"x": 5, "y": 2}


def test_load_yaml_file_names_the_file_and_line_of_a_syntax_error(tmp_path):
    path = write(tmp_path, "a: [1\nb: 2\n")
    with pytest.raises(DemoError) as info:
        load_yaml_file(path, DemoError, "demo")
    message = str(info.value)
    assert message.startswith(f"{path}: cannot read demo: not valid YAML: line 2, column 2: ")
    assert "(while parsing a flow sequence at line 1)" in message
    assert "<unicode string>" not in message and "\n" not in message


def test_load_yaml_file_names_the_file_of_bad_bytes_and_of_a_missing_file(tmp_path):
    path = write(tmp_path, b"a: \xff\n")
    with pytest.raises(DemoError, match=r"demo\.yaml: cannot read demo: not valid YAML: ") as info:
        load_yaml_file(path, DemoError, "demo")
    assert "byte string" not in str(info.value)
    with pytest.raises(DemoError, match=r"absent\.yaml: cannot read demo: .*No such file"):
        load_yaml_file(tmp_path / "absent.yaml", DemoError, "demo")
