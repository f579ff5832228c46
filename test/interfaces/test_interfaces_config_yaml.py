"""Config YAML parsed by libyaml reads as PyYAML's own parser reads it: the same values for
every shipped file, the same one-line message for a bad one."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from rob1a_interfaces.config import ConfigError, YamlLoader, parse_yaml, read_yaml

SHIPPED = Path(__file__).resolve().parents[2] / "src" / "rob1a_config"


def test_every_shipped_config_file_parses_to_what_pythons_parser_gives():
    files = sorted(SHIPPED.rglob("*.y*ml"))
    assert len(files) > 20
    for path in files:
        text = path.read_text(encoding="utf-8")
        assert parse_yaml(text) == yaml.load(text, Loader=YamlLoader), path  # noqa: S506 - a safe loader


def test_floats_however_written_and_integers_stay_integers():
    values = parse_yaml("a: 1e308\nb: 2.5E-3\nc: 7\nd: -.inf\ne: 1_000\nf: .5\n")
    assert values == {"a": 1e308, "b": 0.0025, "c": 7, "d": float("-inf"), "e": 1000, "f": 0.5}
    assert isinstance(values["c"], int) and isinstance(values["a"], float)


@pytest.mark.parametrize("text, where", [
    ("name: x\nwalls: [\n", "at line 3, column 1"),
    ("a: 1\n b: 2\n", "at line 2, column 3"),
])
def test_a_bad_file_is_named_with_pythons_line_column_and_problem(tmp_path, text, where):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    try:
        yaml.load(text, Loader=YamlLoader)  # noqa: S506 - a safe loader
    except yaml.MarkedYAMLError as exc:
        expected_problem = exc.problem
    with pytest.raises(ConfigError) as raised:
        read_yaml(path, "scene")
    assert str(raised.value) == f"{path}: not valid YAML {where}: {expected_problem}"
