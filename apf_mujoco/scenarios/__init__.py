"""Example scenario files shipped with the package (SCENARIO.md format).

``apf-mujoco plan paper_like`` and ``load_scenario("paper_like")`` find these
by name, so a clone or an installed wheel runs with nothing beside it.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["names", "path"]

SUFFIX = ".yaml"


def _folder() -> Path:
    # The package is always installed as files (never zipped), so this is a real folder.
    return Path(str(resources.files(__name__)))


def names() -> tuple[str, ...]:
    """Names of the packaged scenarios, sorted (``paper_like``, ``traps``, ...)."""
    return tuple(sorted(p.stem for p in _folder().glob(f"*{SUFFIX}")))


def path(name: str) -> Path | None:
    """The packaged file called ``name`` (with or without ``.yaml``), or None."""
    stem = name[: -len(SUFFIX)] if name.endswith(SUFFIX) else name
    if stem not in names():
        return None
    return _folder() / f"{stem}{SUFFIX}"
