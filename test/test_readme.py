"""README.md stays true: its topic and parameter tables match the code and the config files."""

import re
from pathlib import Path

import pytest

from a1_robot import interfaces
from a1_robot.param_schema import load_param_file

REPO = Path(__file__).resolve().parents[1]
README = (REPO / "README.md").read_text()
NODE_CONFIGS = sorted((REPO / "config").glob("*_node.yaml"))


def table_rows(first_cell: str) -> list[list[str]]:
    """Cells of the README table rows whose first cell is ``first_cell``."""
    rows = []
    for line in README.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and cells[0] == first_cell:
            rows.append(cells)
    return rows


def readme_default(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if value == "":
        return '""'
    return str(value)


@pytest.mark.parametrize("topic", interfaces.ALL_TOPICS, ids=lambda t: t.name)
def test_every_topic_is_in_the_readme_with_its_type_and_qos(topic):
    rows = table_rows(f"`{topic.name}`")
    assert len(rows) == 1, f"README has {len(rows)} rows for {topic.name}"
    package, _, name = topic.msg_type.split("/")
    assert rows[0][1] == f"{package}/{name}"
    assert rows[0][2] == topic.qos.value


def test_the_readme_lists_no_topic_the_code_does_not_define():
    listed = set(re.findall(r"^\| `(/[^`]+)` \|", README, flags=re.MULTILINE))
    assert listed == {t.name for t in interfaces.ALL_TOPICS + interfaces.BAG_ONLY_TOPICS}


@pytest.mark.parametrize("topic", interfaces.BAG_ONLY_TOPICS, ids=lambda t: t.name)
def test_every_bag_only_topic_is_in_the_bag_table_with_its_type(topic):
    rows = table_rows(f"`{topic.name}`")
    assert len(rows) == 1, f"README has {len(rows)} rows for {topic.name}"
    package, _, name = topic.msg_type.split("/")
    assert rows[0][1] == f"{package}/{name}"


@pytest.mark.parametrize("config", NODE_CONFIGS, ids=lambda p: p.name)
def test_every_parameter_is_in_the_readme_with_its_default(config):
    node = config.stem
    params = load_param_file(config, node)
    rows = {row[1].strip("`"): row[2].strip("`") for row in table_rows(node)}
    assert set(rows) == set(params), f"README parameters of {node} differ from {config.name}"
    for name, value in params.items():
        assert rows[name] == readme_default(value), f"{node}.{name}: README {rows[name]!r}"


def test_the_readme_commands_exist():
    for script in re.findall(r"bash (scripts/\S+\.sh)", README):
        assert (REPO / script).is_file(), script
    for bench in re.findall(r"(benchmarks/\S+\.py)", README):
        assert (REPO / bench).is_file(), bench


@pytest.mark.parametrize("kind", list(interfaces.QosKind), ids=lambda k: k.value)
def test_the_qos_table_matches_the_policies(kind):
    rows = table_rows(kind.value)
    assert len(rows) == 1, f"README has {len(rows)} QoS rows for {kind.value}"
    policy = kind.policy
    assert rows[0][1:4] == [
        policy.reliability.value, policy.durability.value, str(policy.depth)
    ]
