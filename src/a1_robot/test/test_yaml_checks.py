"""The strict YAML file loader (repeated keys, messages) and the number rule."""

import pytest

from a1_robot.yaml_checks import is_finite_number, is_number, load_yaml_file


class DemoError(ValueError):
    pass


def test_numbers_are_ints_and_floats_but_not_booleans():
    assert is_number(3) and is_number(0.5) and is_number(float("nan"))
    assert not is_number(True) and not is_number("1.0") and not is_number(None)
    assert is_finite_number(-2.5) and not is_finite_number(float("inf"))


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
