"""Numbers that only YAML 1.1 reads as numbers are refused, naming the field.

PyYAML reads YAML 1.1, where ``1:30`` is 90 (base 60), ``017`` is 15 (octal),
``0b101`` is 5 and ``1_000`` is 1000; YAML 1.2 readers and JSON read the same
text as a string or as another number (``017`` is 17). A scenario file must
mean the same to every reader of the contract, so such a value is an error
that says how to write it (``safe_yaml._check_yaml11_number``).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from apf_mujoco.planning.scenario import ScenarioError, load_scenario

_DOC = """format: 1
name: numbers
world: {{size: [10, 10]}}
cases:
  - {{name: c, start: [1, 1], goal: [8, 8], time_limit: {value}}}
"""


def _write(tmp_path: Path, value: str) -> Path:
    path = tmp_path / "numbers.yaml"
    path.write_text(_DOC.format(value=value), encoding="utf-8")
    return path


@pytest.mark.parametrize("value", ["1:30", "017", "+017", "0b101", "1_000", "1:30.5", "1.5_0"])
def test_a_yaml_1_1_only_number_is_refused_naming_the_field(tmp_path: Path, value: str) -> None:
    with pytest.raises(ScenarioError) as err:
        load_scenario(_write(tmp_path, value))
    text = str(err.value)
    assert "cases[0].time_limit" in text and value in text
    assert "YAML 1.1" in text and "plain decimal number" in text
    assert "\n" not in text


@pytest.mark.parametrize(
    ("value", "seconds"),
    [("90", 90.0), ("017.5", 17.5), ("0x1F", 31.0), ("1e2", 100.0), ("0.5", 0.5), ("120.", 120.0)],
)
def test_numbers_every_reader_reads_alike_still_load(
    tmp_path: Path, value: str, seconds: float
) -> None:
    assert load_scenario(_write(tmp_path, value)).cases[0].time_limit == seconds


def test_quoted_text_is_text_not_a_number(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"time_limit: must be a number, got string '1:30'"):
        load_scenario(_write(tmp_path, '"1:30"'))


def test_a_key_or_a_name_with_a_colon_is_not_a_number(tmp_path: Path) -> None:
    path = tmp_path / "names.yaml"
    path.write_text(
        "format: 1\nname: a_b\nworld: {size: [10, 10]}\n"
        "cases:\n  - {name: '1:30', start: [1, 1], goal: [8, 8]}\n"
        "  - {name: c_2, start: [1, 2], goal: [8, 8]}\n",
        encoding="utf-8",
    )
    assert [c.name for c in load_scenario(path).cases] == ["1:30", "c_2"]
