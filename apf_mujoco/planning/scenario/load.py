"""Loading a scenario file: read it, boundedly, parse it as JSON or YAML, validate it.

:func:`load_scenario` reads a file (``.json`` as JSON, anything else as YAML
through :mod:`~apf_mujoco.planning.scenario.safe_yaml`), or a packaged example
by name, and validates it with :func:`~apf_mujoco.planning.scenario.validate.scenario_from_dict`.
The file is read by :func:`~apf_mujoco.planning.scenario.regular_file.read_regular_file`:
at most ``MAX_FILE_BYTES``, and never anything but a regular file.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import yaml

from apf_mujoco.planning.scenario.errors import ScenarioError, _line_column, _one_line, _short
from apf_mujoco.planning.scenario.limits import MAX_FILE_BYTES, _int_digit_limit, _too_many_digits
from apf_mujoco.planning.scenario.regular_file import NotRegularFileError, read_regular_file
from apf_mujoco.planning.scenario.safe_yaml import _parse_yaml, _yaml_problem
from apf_mujoco.planning.scenario.types import Scenario
from apf_mujoco.planning.scenario.validate import scenario_from_dict


def _parse_json(text: str, source: str) -> object:
    def no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
        result: dict[str, Any] = {}
        for key, value in pairs:
            if key in result:
                raise ScenarioError(source, "", f"JSON error: duplicate key {_short(key)}")
            result[key] = value
        return result

    def integer(literal: str) -> int:
        digits = _too_many_digits(literal)
        if digits:  # Python would refuse it, with advice meant for programmers
            line, column = _line_column(text, text.find(literal))
            raise ScenarioError(
                source,
                "",
                f"JSON error at line {line}, column {column}: cannot parse an integer of "
                f"{digits} digits, more than the {_int_digit_limit()} an integer may have",
            )
        return int(literal)

    try:
        return json.loads(text, object_pairs_hook=no_duplicates, parse_int=integer)
    except json.JSONDecodeError as err:
        raise ScenarioError(
            source, "", f"JSON syntax error at line {err.lineno}, column {err.colno}: {err.msg}"
        ) from None


def packaged_scenario(name: str) -> Path | None:
    """The scenario file shipped with the package under ``name``, if any.

    Only a bare name (no folder) counts: ``paper_like`` or ``paper_like.yaml``.
    """
    if not name or Path(name).name != name:
        return None
    from apf_mujoco import scenarios

    return scenarios.path(name)


def _read_text(file: Path, source: str) -> str:
    """The text of ``file`` (UTF-8, an optional BOM, universal newlines), at most
    MAX_FILE_BYTES long: a larger file is rejected before it is read, and so is
    anything but a regular file (a FIFO would block, a device never end).

    The file is opened without blocking (a FIFO opens at once) and checked on
    the open descriptor, so what is checked is what would be read.
    """
    try:
        raw, size = read_regular_file(file, MAX_FILE_BYTES)
    except NotRegularFileError:
        raise ScenarioError(source, "", "not a regular file") from None
    except FileNotFoundError:
        from apf_mujoco import scenarios

        known = ", ".join(scenarios.names()) or "none"
        raise ScenarioError(
            source, "", f"file not found (nor a packaged scenario name; packaged: {known})"
        ) from None
    except IsADirectoryError:
        raise ScenarioError(source, "", "is a directory, not a scenario file") from None
    except OSError as err:
        raise ScenarioError(source, "", f"cannot read file: {err.strerror or err}") from None
    except ValueError:  # a NUL in the name
        raise ScenarioError(source, "", "not a valid file name (it contains a NUL)") from None
    if len(raw) > MAX_FILE_BYTES:
        amount = f"{size} bytes" if size > MAX_FILE_BYTES else f"more than {MAX_FILE_BYTES} bytes"
        raise ScenarioError(
            source,
            "",
            f"file too large: {amount} (at most {MAX_FILE_BYTES} bytes, "
            f"{MAX_FILE_BYTES // 2**20} MiB)",
        )
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise ScenarioError(source, "", f"not UTF-8 text ({err.reason})") from None
    if "\r" in text:  # as text mode reads it
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    return text


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read and validate a scenario file (``.json`` as JSON, anything else as YAML).

    A ``path`` that names no existing file but the name of a packaged example
    (``"paper_like"``, see :mod:`apf_mujoco.scenarios`) loads that example.
    The work is bounded whatever the file: see the ``MAX_*`` limits.
    """
    source = os.fspath(path)
    file = Path(source)
    try:
        exists = file.exists()
    except OSError as err:  # e.g. a name too long
        raise ScenarioError(source, "", f"cannot read file: {err.strerror or err}") from None
    if not exists and (packaged := packaged_scenario(source)) is not None:
        file = packaged
    text = _read_text(file, source)
    try:
        if file.suffix.lower() == ".json":
            data = _parse_json(text, source)
        else:
            data = _parse_yaml(text, source)  # SafeLoader-based: no Python objects
    except yaml.YAMLError as err:
        raise ScenarioError(source, "", _yaml_problem(err)) from None
    except RecursionError:
        raise ScenarioError(source, "", "document is nested too deeply") from None
    except ScenarioError:
        raise
    except (ValueError, OverflowError) as err:  # e.g. an integer beyond Python's digit limit
        raise ScenarioError(source, "", f"cannot parse: {_one_line(str(err))}") from None
    return scenario_from_dict(data, source)
