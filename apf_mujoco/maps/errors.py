"""The one error of map import, :class:`MapImportError`, and how its one line is made.

Every bad map, scenario or option raises it with one line naming the file and
what is wrong: ``{file}: {what is wrong}``.
"""

from __future__ import annotations

import os


class MapImportError(ValueError):
    """A bad map, scenario or option: one line ``{file}: {what is wrong}``."""


def _shown(path: str | os.PathLike[str]) -> str:
    text = os.fspath(path)
    return text if text.isprintable() else repr(text)


def _fail(path: str | os.PathLike[str], problem: str) -> MapImportError:
    return MapImportError(f"{_shown(path)}: {problem}")


def _describe(value: object) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, str):
        return f"string {value[:40]!r}"
    if isinstance(value, (list, tuple)):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "a mapping"
    return f"{type(value).__name__} {str(value)[:40]}"


def _one_line(err: BaseException) -> str:
    text = " ".join(str(err).split()) or type(err).__name__
    return text if len(text) <= 200 else text[:197] + "..."
