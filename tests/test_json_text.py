"""apf_mujoco.output.json_text: the JSON every output file is written as --
the value of ``json.dumps(..., indent=1)`` with NaN and inf as ``null``, a
path one point a line, made by the C encoder."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from apf_mujoco.output import json_text, write_json

_scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**20), 10**20),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=6),  # "], [" and quotes included
    st.sampled_from(["], [", '"', "\\", "\n"]),
)
_keys = st.one_of(st.text(max_size=4), st.integers(-5, 5), st.floats(), st.booleans(), st.none())
_values = st.recursive(
    _scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.tuples(inner, inner),
        st.dictionaries(_keys, inner, max_size=4),
    ),
    max_leaves=25,
)


def _reference(data):
    """What the encoder wrote before: NaN and inf cleaned to None, then indent=1."""

    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        return v

    return json.dumps(clean(data), indent=1)


@settings(max_examples=400, deadline=None)
@given(_values)
def test_the_same_value_as_the_indented_encoder(data):
    text = json_text(data)

    def refuse(token):
        raise AssertionError(f"{token} written: JSON has no such value")

    assert json.loads(text, parse_constant=refuse) == json.loads(_reference(data))


def test_a_path_is_one_point_a_line_and_nan_is_null(tmp_path):
    record = {
        "case": "c1",
        "path": np.array([[1.0, 2.0], [3.5, np.nan], [5.0, 6.0]]).tolist(),
        "kernels": {"compiled": 3},
        "empty": [],
        "ms": [0.5, math.inf],
    }
    out = write_json(tmp_path / "r.json", [record])
    text = out.read_text()
    assert text.endswith("\n")
    lines = text.splitlines()
    assert "   [1.0, 2.0]," in lines and "   [3.5, null]," in lines and "   [5.0, 6.0]" in lines
    assert '  "ms": [0.5, null]' in lines and '  "empty": [],' in lines
    assert json.loads(text) == [
        {
            "case": "c1",
            "path": [[1.0, 2.0], [3.5, None], [5.0, 6.0]],
            "kernels": {"compiled": 3},
            "empty": [],
            "ms": [0.5, None],
        }
    ]


def test_what_json_cannot_write_is_refused_as_by_json():
    with pytest.raises(TypeError):
        json_text({"a": object()})
    with pytest.raises(TypeError):
        json_text({(1, 2): 0})


@pytest.mark.parametrize(
    "tricky",
    [
        [[1, 2], ["], [", 3]],  # a string with the points' separator in it
        [[1], 5, [[2]]],  # brackets that add up, not every item a list
        [[1, [2]], [3]],
        [[{}], [1]],
        [[1.0, math.nan], [2.0, 3.0]],
        ([], {math.inf: None}),  # a key json writes as "Infinity"
    ],
)
def test_lists_that_only_look_like_paths(tricky):
    assert json.loads(json_text(tricky)) == json.loads(_reference(tricky))
