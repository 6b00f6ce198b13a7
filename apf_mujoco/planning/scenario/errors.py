"""The one error a bad scenario raises, and how its messages show wrong values.

:class:`ScenarioError` names the file, the field (``cases[2].goal``) and the
problem. The values it quotes are described without building their full text,
so a YAML alias bomb or a huge number is described in bounded time and memory.
"""

from __future__ import annotations

import datetime
import math
import re
from collections.abc import Iterator, Mapping
from typing import Any

#: Longest text of one value in a message.
_SHORT = 60


def _scalar_text(value: object) -> str:
    """The repr of a scalar, short whatever the value (long strings are cut first)."""
    if isinstance(value, str):
        return repr(value[: _SHORT + 1])
    if isinstance(value, (bytes, bytearray)):
        return repr(bytes(value[: _SHORT + 1]))
    if value is None or isinstance(value, (bool, float, datetime.date, datetime.time)):
        return repr(value)
    if isinstance(value, int):
        if value.bit_length() > 192:  # repr is slow, or refused, for huge integers
            digits = int(value.bit_length() * math.log10(2)) + 1
            return f"{'-' if value < 0 else ''}<integer of about {digits} digits>"
        return repr(value)
    return f"<{type(value).__name__}>"


def _pieces(value: object, outer_list: bool = False) -> Iterator[str]:
    """The repr of ``value``, lazily, piece by piece (tuples in brackets when ``outer_list``).

    Every nested container yields its opening bracket before descending, so a
    reader that stops after n characters never goes deeper than n levels.
    """
    if isinstance(value, (list, tuple)):
        bracket = isinstance(value, list) or outer_list
        yield "[" if bracket else "("
        for i, item in enumerate(value):
            if i:
                yield ", "
            yield from _pieces(item)
        if not bracket and len(value) == 1:
            yield ","
        yield "]" if bracket else ")"
    elif isinstance(value, Mapping):
        yield "{"
        for i, (key, item) in enumerate(value.items()):
            if i:
                yield ", "
            yield from _pieces(key)
            yield ": "
            yield from _pieces(item)
        yield "}"
    elif isinstance(value, (set, frozenset)):
        if not value:
            yield f"{type(value).__name__}()"
            return
        yield "{"
        for i, item in enumerate(value):
            if i:
                yield ", "
            yield from _pieces(item)
        yield "}"
    else:
        yield _scalar_text(value)


def _short(value: object, limit: int = _SHORT, outer_list: bool = False) -> str:
    """The repr of ``value`` cut to ``limit`` characters, without building the rest.

    A YAML alias bomb (a list repeating a list repeating a list ...) or a huge
    value is described in time and memory bounded by ``limit``.
    """
    out: list[str] = []
    size = 0
    for piece in _pieces(value, outer_list):
        out.append(piece)
        size += len(piece)
        if size > limit:
            break
    text = "".join(out)
    return text if len(text) <= limit else text[: limit - 3] + "..."


class ScenarioError(ValueError):
    """A bad scenario: one clear message naming the file, the field and the problem.

    ``str(err)`` is ``"{source}: {field}: {problem}"`` (or ``"{source}: {problem}"``
    when the problem concerns the whole file and ``field`` is empty).
    """

    def __init__(self, source: str, field: str, problem: str) -> None:
        self.source = source
        self.field = field
        self.problem = problem
        shown = source if source.isprintable() else repr(source)  # one line, whatever the name
        message = f"{shown}: {field}: {problem}" if field else f"{shown}: {problem}"
        super().__init__(message)

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (self.source, self.field, self.problem))


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def _describe(value: object) -> str:
    """A short description of a wrong value for error messages."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, str):
        return f"string {_short(value)}"
    if isinstance(value, Mapping):
        return "a mapping"
    if isinstance(value, (list, tuple)):
        return f"list {_short(value, outer_list=True)}"
    return f"{type(value).__name__} {_short(value)}"


def _key_text(key: object) -> str:
    """A mapping key as it appears in a field name: as is when short and printable."""
    if isinstance(key, str):
        return key if len(key) <= _SHORT and key.isprintable() else _short(key)
    if key is None or isinstance(key, (bool, float)):
        return str(key)
    if isinstance(key, int) and key.bit_length() <= 192:
        return str(key)
    return _short(key)


#: Python's advice in its error for a too-long integer, meant for programmers.
_INT_ADVICE = re.compile(r";? *use sys\.set_int_max_str_digits\(\)[^;]*")


def _one_line(text: str, limit: int = 200) -> str:
    """``text`` on one line, at most ``limit`` characters (without Python's advice)."""
    text = _INT_ADVICE.sub("", text)
    line = " ".join(part.strip() for part in text.splitlines() if part.strip())
    return line if len(line) <= limit else line[: limit - 3] + "..."


def _line_column(text: str, at: int) -> tuple[int, int]:
    """1-based line and column of the character at index ``at`` of ``text``."""
    return text.count("\n", 0, at) + 1, at - (text.rfind("\n", 0, at) + 1) + 1
