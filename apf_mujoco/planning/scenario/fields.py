"""Checks of single values of parsed scenario data, each naming its field.

:class:`_FieldChecker` checks what a scenario is made of -- mappings with their
keys, bounded lists, numbers, names, points and paths -- and raises a
:class:`~apf_mujoco.planning.scenario.errors.ScenarioError` naming the file and
the field. The parts of a scenario are checked with these in
:mod:`~apf_mujoco.planning.scenario.validate`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping, Sequence
from typing import Any, TypeVar

from apf_mujoco.planning.scenario.errors import (
    ScenarioError,
    _describe,
    _join,
    _key_text,
    _short,
)
from apf_mujoco.planning.scenario.limits import (
    MAX_MAGNITUDE,
    MAX_NAME_LENGTH,
    MAX_PATH_POINTS,
)
from apf_mujoco.planning.scenario.shapes import Point

_T = TypeVar("_T")
_MISSING: Any = object()

#: Unicode's bidirectional controls: marks, embeddings, overrides and isolates.
_BIDI_CONTROLS = "\u200e\u200f\u202a-\u202e\u2066-\u2069"
_BIDI_CHAR = re.compile(f"[{_BIDI_CONTROLS}]")
#: Never allowed in a name: control characters (C0, DEL, C1), line and paragraph
#: separators, unpaired surrogates (which cannot even be printed or written) and
#: the bidirectional controls (which reorder the text shown around them).
_BAD_NAME_CHAR = re.compile("[\x00-\x1f\x7f-\x9f\u2028\u2029\ud800-\udfff" + _BIDI_CONTROLS + "]")


class _FieldChecker:
    """Validates parsed data, raising :class:`ScenarioError` that names ``source``.

    Nothing here walks a value further than it checks it, and every list is
    measured before it is walked, so the work is bounded by the MAX_* limits
    however large (or alias-repeated) the data.
    """

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, field: str, problem: str) -> ScenarioError:
        return ScenarioError(self.source, field, problem)

    # -- containers
    def mapping(
        self,
        value: object,
        field: str,
        required: Sequence[str],
        optional: Sequence[str] = (),
    ) -> dict[str, Any]:
        """Check ``value`` is a mapping with only the allowed keys and all required ones."""
        if not isinstance(value, Mapping):
            raise self.fail(field, f"must be a mapping, got {_describe(value)}")
        allowed = [*required, *optional]
        for key in value:
            if not isinstance(key, str) or key not in allowed:
                raise self.fail(
                    _join(field, _key_text(key)), f"unknown key (allowed: {', '.join(allowed)})"
                )
        for key in required:
            if key not in value:
                raise self.fail(_join(field, key), "missing required key")
        return dict(value)

    def section(self, data: Mapping[str, Any], key: str) -> Any:
        """An optional sub-mapping or list; absent or null means 'use the defaults'."""
        value = data.get(key)
        return _MISSING if value is None else value

    def items(
        self, value: object, field: str, limit: int | None = None, what: str = "items"
    ) -> list[Any]:
        """A list of at most ``limit`` items (measured before it is copied)."""
        if not isinstance(value, (list, tuple)):
            raise self.fail(field, f"must be a list, got {_describe(value)}")
        if limit is not None and len(value) > limit:
            raise self.fail(field, f"too many {what}: {len(value)} (at most {limit})")
        return list(value)

    # -- scalars
    def number(self, value: object, field: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(field, f"must be a number, got {_describe(value)}")
        try:
            result = float(value)
        except OverflowError:
            raise self.fail(field, f"must be finite, got {_short(value)}") from None
        if not math.isfinite(result):
            raise self.fail(field, f"must be finite, got {result!r}")
        return result

    def positive(
        self, value: object, field: str, maximum: float | None = None, unit: str = ""
    ) -> float:
        """A finite number > 0 (and at most ``maximum``, in ``unit``, when given)."""
        result = self.number(value, field)
        if result <= 0.0:
            raise self.fail(field, f"must be > 0, got {result!r}")
        if maximum is not None and result > maximum:
            raise self.fail(field, f"must be at most {maximum:g}{unit}, got {result:g}")
        return result

    def integer(self, value: object, field: str, minimum: int, maximum: int | None = None) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(field, f"must be an integer, got {_describe(value)}")
        if value < minimum:
            raise self.fail(field, f"must be an integer >= {minimum}, got {_short(value)}")
        if maximum is not None and value > maximum:
            raise self.fail(field, f"must be an integer <= {maximum}, got {_short(value)}")
        return int(value)

    def boolean(self, value: object, field: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(field, f"must be true or false, got {_describe(value)}")
        return value

    def name(self, value: object, field: str) -> str:
        """A short printable string (any characters but control characters, bidi ones too)."""
        if not isinstance(value, str):
            raise self.fail(field, f"must be a string, got {_describe(value)}")
        if len(value) > MAX_NAME_LENGTH:
            raise self.fail(field, f"too long: {len(value)} characters (at most {MAX_NAME_LENGTH})")
        bad = _BAD_NAME_CHAR.search(value)
        if bad is not None:
            kind = " (a bidirectional control)" if _BIDI_CHAR.match(bad.group()) else ""
            raise self.fail(
                field,
                f"must not contain control characters, got U+{ord(bad.group()):04X}{kind} "
                f"at character {bad.start() + 1} of {_short(value)}",
            )
        if not value.strip():
            raise self.fail(field, "must be a non-empty string")
        return value

    def point(
        self,
        value: object,
        field: str,
        positive: bool = False,
        maximum: float = MAX_MAGNITUDE,
        bound: str = "each coordinate",
    ) -> Point:
        """A list of exactly two finite numbers (both > 0 when ``positive``), each
        at most ``maximum`` in magnitude."""
        what = "two finite numbers > 0" if positive else "two finite numbers"
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise self.fail(field, f"must be a list of {what} [x, y], got {_describe(value)}")
        check = self.positive if positive else self.number
        try:
            x, y = (check(v, field) for v in value)
        except ScenarioError as err:
            raise self.fail(
                field, f"must be a list of {what} [x, y], got {_describe(value)}"
            ) from err
        if abs(x) > maximum or abs(y) > maximum:
            raise self.fail(field, f"{bound} must be at most {maximum:g} m, got [{x:g}, {y:g}]")
        return (x, y)

    def path(self, value: object, field: str) -> tuple[Point, ...]:
        points = self.items(value, field, MAX_PATH_POINTS, "points")
        if len(points) < 2:
            raise self.fail(field, f"must have at least 2 points, got {len(points)}")
        return tuple(self.point(p, f"{field}[{i}]") for i, p in enumerate(points))

    def optional(
        self,
        data: Mapping[str, Any],
        key: str,
        field: str,
        check: Callable[[object, str], _T],
        default: _T,
    ) -> _T:
        if key not in data:
            return default
        return check(data[key], _join(field, key))

    def bounded(self, maximum: float, unit: str = "") -> Callable[[object, str], float]:
        """A check for a finite number in (0, ``maximum``]."""
        return lambda v, f: self.positive(v, f, maximum, unit)
