"""The README's Tuning block lists every field of ``Tuning`` with its default value.

The block (a YAML ``tuning:`` mapping under the README's ``### Tuning`` heading) is
the users' reference of the fields; this keeps it from drifting again when a field
is added, renamed, removed or given another default.
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import pytest
import yaml

from apf_mujoco.planning.scenario import load_scenario
from apf_mujoco.planning.scenario.tuning import Tuning

README = Path(__file__).resolve().parents[1] / "README.md"


def _tuning_block() -> dict:
    """The ``tuning:`` mapping of the first YAML block under ``### Tuning``."""
    text = README.read_text(encoding="utf-8")
    heading = re.search(r"^### Tuning\s*$", text, flags=re.MULTILINE)
    assert heading, "README.md has no '### Tuning' section"
    block = re.search(r"^```yaml\n(.*?)^```", text[heading.end() :], flags=re.S | re.M)
    assert block, "README.md's Tuning section has no ```yaml block"
    data = yaml.safe_load(block.group(1))
    assert isinstance(data, dict) and isinstance(data.get("tuning"), dict), (
        "the Tuning block must be one mapping 'tuning:' of fields"
    )
    return data["tuning"]


def _same(documented: object, default: object) -> bool:
    if isinstance(default, frozenset):
        return isinstance(documented, list) and set(documented) == set(default)
    if isinstance(default, (bool, str)):
        return documented == default
    if isinstance(documented, bool) or not isinstance(documented, (int, float)):
        return False
    return math.isclose(float(documented), float(default), rel_tol=1e-12, abs_tol=0.0)


FIELDS = [f.name for f in dataclasses.fields(Tuning)]


@pytest.mark.parametrize("name", FIELDS)
def test_every_tuning_field_is_in_the_readme_with_its_default(name):
    block = _tuning_block()
    assert name in block, f"README.md's Tuning block lacks the field {name!r}"
    default = getattr(Tuning(), name)
    assert _same(block[name], default), (
        f"README.md's Tuning block gives {name}: {block[name]!r}, the default is {default!r}"
    )


def test_the_readme_block_names_no_field_that_is_gone():
    stale = sorted(set(_tuning_block()) - set(FIELDS))
    assert not stale, f"README.md's Tuning block names fields Tuning does not have: {stale}"


def test_the_readme_block_is_a_valid_tuning_block(tmp_path):
    """Copied into a scenario file as it is, the block loads and gives the defaults."""
    text = README.read_text(encoding="utf-8")
    heading = re.search(r"^### Tuning\s*$", text, flags=re.MULTILINE)
    block = re.search(r"^```yaml\n(.*?)^```", text[heading.end() :], flags=re.S | re.M)
    scenario = tmp_path / "s.yaml"
    scenario.write_text(
        "format: 1\nname: readme-tuning\nworld: {size: [10.0, 10.0]}\n"
        "cases:\n  - {name: c1, start: [1.0, 1.0], goal: [9.0, 9.0]}\n" + block.group(1),
        encoding="utf-8",
    )
    assert load_scenario(scenario).tuning == Tuning()
