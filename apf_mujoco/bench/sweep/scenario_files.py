"""The user's own scenario files in a sweep (``--scenarios FILE ...``), families ``file:<name>``.

A scenario file (one written by ``apf-mujoco import-map`` or by hand, or a
packaged example's name) is one world of its own family, ``file:<name>``, where
``<name>`` is the file's name without its extension (``maps/maze.yaml`` is
``file:maze``). Every case of the file is run, so ``--cases`` does not apply;
nor do ``--sizes`` and ``--seeds``: the key of a file's world has the world's
larger side as its ``size`` (for the summary's column) and seed 0. The
planners and knowledge levels apply as to the generated families: each
(file, planner, knowledge) is one world, its cases all given that knowledge
level. The sweep's settings apply too (``--rules`` and ``--without`` on top of
the file's own tuning, ``--time-limit``, the optimum); the robot, parameters,
sensing and moving obstacles are the file's (``--movers`` is for generated
families only).

Every file is loaded and validated before any world runs
(:func:`~apf_mujoco.planning.scenario.load_scenario`: a bad one is a
:class:`~apf_mujoco.bench.sweep.grid.SweepError` for ``--scenarios`` holding the
loader's one line, naming the file and the field). Two files of the same name
are refused (their families would be one). The loaded scenario travels with the
job (:class:`ScenarioFile`), so workers on other machines need not have the
file. Each row of a file's world records the file as given and the SHA-256 of
its bytes; resuming with a file that changed since its rows were written is
refused (:func:`check_unchanged`).
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from apf_mujoco.planning.scenario import Scenario, ScenarioError, load_scenario

#: The families of scenario files start with this.
FILE_PREFIX = "file:"
#: The longest name of a file's family (``file:`` and the file's name).
MAX_FAMILY_CHARS = 200
#: Most scenario files in one sweep.
MAX_FILES = 10_000


class ScenarioFileError(ValueError):
    """A bad ``--scenarios`` file: the message names it (and the field)."""


@dataclass(frozen=True)
class ScenarioFile:
    """One scenario file of a sweep, loaded: its family, the path as given, the
    SHA-256 of its bytes, and the validated scenario."""

    family: str
    path: str
    sha256: str
    scenario: Scenario

    @property
    def size(self) -> float:
        """The world's larger side (m): the ``size`` of its worlds' keys."""
        return float(max(self.scenario.world_size))


def is_file_family(family: str) -> bool:
    """Whether ``family`` is that of a scenario file (``file:<name>``)."""
    return family.startswith(FILE_PREFIX)


def family_problem(value: Any) -> str | None:
    """Why ``value`` is no scenario file's family (``file:<name>``, printable); None if it is."""
    if not isinstance(value, str) or not is_file_family(value):
        return "expected file:<name>"
    name = value[len(FILE_PREFIX) :]
    if not name or not value.isprintable() or len(value) > MAX_FAMILY_CHARS:
        return f"expected file:<name>, a printable name of at most {MAX_FAMILY_CHARS} characters"
    return None


def _family_of(path: str) -> str:
    return FILE_PREFIX + Path(path).stem


def _sha256(scenario: Scenario, path: str) -> str:
    """The SHA-256 of the bytes the loader read (the packaged example's for a bare name)."""
    from apf_mujoco.planning.scenario.limits import MAX_FILE_BYTES
    from apf_mujoco.planning.scenario.load import packaged_scenario
    from apf_mujoco.planning.scenario.regular_file import read_regular_file

    file = Path(path)
    if not file.exists() and (packaged := packaged_scenario(path)) is not None:
        file = packaged
    try:
        data, _ = read_regular_file(file, MAX_FILE_BYTES)
    except (OSError, ValueError) as err:  # it was just read: removed or changed meanwhile
        raise ScenarioFileError(f"{path}: cannot read file: {err}") from None
    return hashlib.sha256(data).hexdigest()


def load_scenario_files(paths: Sequence[str | os.PathLike[str]]) -> tuple[ScenarioFile, ...]:
    """Every file of ``paths`` loaded and validated, in the order given (a path given
    twice counts once); :class:`ScenarioFileError` naming the first bad one."""
    shown = list(dict.fromkeys(os.fspath(p) for p in paths))
    if len(shown) > MAX_FILES:
        raise ScenarioFileError(f"at most {MAX_FILES} scenario files, got {len(shown)}")
    out: dict[str, ScenarioFile] = {}
    for path in shown:
        family = _family_of(path)
        why = family_problem(family)
        if why:
            raise ScenarioFileError(f"{path!r}: its family {family!r}: {why}")
        if family in out:
            raise ScenarioFileError(
                f"{out[family].path!r} and {path!r} would both be the family {family} (a "
                "file's family is its name without the extension); rename one"
            )
        try:
            scenario = load_scenario(path)
        except ScenarioError as err:
            raise ScenarioFileError(str(err)) from None
        out[family] = ScenarioFile(family, path, _sha256(scenario, path), scenario)
    return tuple(out.values())


def check_unchanged(
    rows: Iterable[Mapping[str, Any]], mode: str, files: Sequence[ScenarioFile], out: str
) -> None:
    """:class:`ScenarioFileError` when a row of ``mode`` in ``out`` ran another version
    (another SHA-256) of one of ``files`` than the one given now."""
    by_family = {f.family: f for f in files}
    for row in rows:
        f = by_family.get(row["family"])
        if f is None or row["mode"] != mode or row.get("scenario_sha256") == f.sha256:
            continue
        raise ScenarioFileError(
            f"{f.path!r} is not the file the {mode}-mode rows of {f.family} in {out} were "
            f"run from ({row.get('scenario_file')!r}, SHA-256 "
            f"{str(row.get('scenario_sha256'))[:12]}...; now {f.sha256[:12]}...): it changed, "
            "or is another file of that name; mixed, their rows would not compare: give "
            "another --out, or the file as it was to resume"
        )


def file_world(scenario: Scenario, knowledge: str) -> Scenario:
    """The scenario of a file's world: every case at the knowledge level ``knowledge``."""
    import dataclasses

    cases = tuple(dataclasses.replace(c, knowledge=knowledge) for c in scenario.cases)
    return dataclasses.replace(scenario, cases=cases)
