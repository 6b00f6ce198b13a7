"""The layout of a sweep's rows: its version, JSON-safe values, and the fields that are timings.

A row is one world of a sweep, one JSON line of its output: the key, the
sweep's settings, the world and one record per case (written by
:func:`~apf_mujoco.bench.sweep.world.run_world`). Results are the same
whichever executor runs them, apart from :data:`TIMING_KEYS`, which
:func:`comparable` strips. :func:`row_problem` checks a row read back from a
file: every field its readers use, with its type, naming the first bad one.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from typing import Any

from apf_mujoco.bench.families import FAMILIES
from apf_mujoco.bench.sweep.grid import MODES
from apf_mujoco.bench.sweep.scenario_files import family_problem, is_file_family
from apf_mujoco.planning.planners import PLANNERS
from apf_mujoco.planning.scenario import KNOWLEDGE_LEVELS

#: Version of the row layout; a file of another version is refused.
SWEEP_FORMAT = 1
#: Row and case fields measured on a clock or naming the machine: stripped by
#: :func:`comparable`. (An optimum's ``timeout`` status depends on the clock too.)
TIMING_KEYS: frozenset[str] = frozenset(
    {
        "plan_time_ms",
        "optimum_ms",
        "generation_ms",
        "wall_time_s",
        "replan_ms_median",
        "host",
    }
)


def _json_safe(obj: Any) -> Any:
    """JSON has no NaN or infinity: they become null (numpy scalars become numbers)."""
    if isinstance(obj, dict):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, int):
        return int(obj)
    try:
        v = float(obj)
    except (TypeError, ValueError):
        return str(obj)
    return v if math.isfinite(v) else None


def comparable(row: Mapping[str, Any]) -> dict[str, Any]:
    """``row`` without :data:`TIMING_KEYS` (at every level): what must not depend
    on the executor, the machine or its load."""

    def strip(obj: Any) -> Any:
        if isinstance(obj, Mapping):
            return {k: strip(v) for k, v in obj.items() if k not in TIMING_KEYS}
        if isinstance(obj, list):
            return [strip(v) for v in obj]
        return obj

    return strip(row)


# ------------------------------------------------------------------ row checks

#: Case fields read as numbers (absent or null allowed), and whether they must be >= 0.
_CASE_NUMBERS: dict[str, bool] = {
    "ratio": True,
    "plan_time_ms": True,
    "min_clearance_m": False,
    "replan_ms_median": True,
    "sim_time_s": True,
    "control_steps": True,
}
#: Case fields a run-mode success must hold as numbers (its summary takes their medians).
_RUN_SUCCESS_NUMBERS = ("sim_time_s", "control_steps")


def _json_text(value: Any) -> str:
    """``value`` as the file shows it (JSON), cut to 40 characters: one printable line."""
    try:
        text = json.dumps(value, ensure_ascii=True, allow_nan=True)
    except (TypeError, ValueError, RecursionError):
        text = type(value).__name__
    return text if len(text) <= 40 else text[:37] + "..."


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _finite_number(value: Any) -> bool:
    if not _is_number(value):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:  # an integer too large for a float
        return False


def _name_problem(field: str, value: Any, known: Sequence[str]) -> str | None:
    """A world-key name: a string, one of this version's ``known`` names."""
    if not isinstance(value, str):
        return f"{field}: expected a string, got {_json_text(value)}"
    if value not in known:
        return f"{field}: unknown {_json_text(value)} (this version knows {', '.join(known)})"
    return None


def _text_problem(field: str, value: Any) -> str | None:
    """A string that is printed: no lone surrogates (they cannot be written as UTF-8)."""
    if not isinstance(value, str):
        return f"{field}: expected a string, got {_json_text(value)}"
    try:
        value.encode("utf-8")
    except UnicodeEncodeError:
        return f"{field}: not valid Unicode text, got {_json_text(value)}"
    return None


def _family_problem(row: Mapping[str, Any]) -> str | None:
    """``family``: a generated family of this version, or a scenario file's
    (``file:<name>``, whose row names the file and the SHA-256 of its bytes)."""
    family = row["family"]
    if not (isinstance(family, str) and is_file_family(family)):
        return _name_problem("family", family, FAMILIES)
    why = family_problem(family)
    if why:
        return f"family: {why}, got {_json_text(family)}"
    why = _text_problem("scenario_file", row.get("scenario_file"))
    if why:
        return why
    sha = row.get("scenario_sha256")
    if not (isinstance(sha, str) and len(sha) == 64 and all(c in "0123456789abcdef" for c in sha)):
        return f"scenario_sha256: expected 64 hexadecimal digits, got {_json_text(sha)}"
    return None


def _key_problem(row: Mapping[str, Any]) -> str | None:
    """The world key's fields: known names, a finite size > 0, a whole seed >= 0."""
    for field, known in (
        ("mode", MODES),
        ("family", FAMILIES),
        ("planner", PLANNERS),
        ("knowledge", KNOWLEDGE_LEVELS),
    ):
        if field not in row:
            return f"no {field!r}"
        why = _family_problem(row) if field == "family" else _name_problem(field, row[field], known)
        if why:
            return why
    for field in ("size", "seed"):
        if field not in row:
            return f"no {field!r}"
    size, seed = row["size"], row["seed"]
    if not (_finite_number(size) and size > 0):
        return f"size: expected a number > 0 (m), got {_json_text(size)}"
    if not (isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0):
        return f"seed: expected a whole number >= 0, got {_json_text(seed)}"
    return None


def _case_problem(field: str, case: Any, mode: str) -> str | None:
    """One record of a row's ``cases``: the fields the summary reads, with their types."""
    if not isinstance(case, dict):
        return f"{field}: expected a JSON object (a case record), got {_json_text(case)}"
    success = case.get("success")
    if not isinstance(success, bool):
        return f"{field}.success: expected true or false, got {_json_text(success)}"
    if "collided" in case and not isinstance(case["collided"], bool):
        return f"{field}.collided: expected true or false, got {_json_text(case['collided'])}"
    if "optimum_status" in case:
        why = _text_problem(f"{field}.optimum_status", case["optimum_status"])
        if why:
            return why
    for name, non_negative in _CASE_NUMBERS.items():
        value = case.get(name)
        need = success and mode == "run" and name in _RUN_SUCCESS_NUMBERS
        if value is None and not need:
            continue
        if not _finite_number(value) or (non_negative and value < 0):
            what = "a number >= 0" if non_negative else "a number"
            null = "" if need else " or null"
            return f"{field}.{name}: expected {what}{null}, got {_json_text(value)}"
    return None


def row_problem(row: Any) -> str | None:
    """Why ``row`` (one parsed line of a sweep file) is no sweep row, naming the field;
    None when it is one.

    Every field a reader of the file uses is checked, with its type: the
    format, the world key (``mode``, ``family``, ``planner`` and ``knowledge``
    names of this version -- or a scenario file's family ``file:<name>``, with
    ``scenario_file`` (a string) and ``scenario_sha256`` (64 hexadecimal digits)
    --, ``size`` a number > 0, ``seed`` a whole number >= 0), ``settings``
    (an object), ``error`` (absent, null or a string) and
    each record of ``cases``: ``success`` (true or false), ``collided``
    (true or false when there), ``optimum_status`` (a string when there), the
    numbers ``ratio``, ``plan_time_ms``, ``sim_time_s``, ``control_steps``,
    ``replan_ms_median`` (>= 0) and ``min_clearance_m`` (finite; absent or
    null allowed, but ``sim_time_s`` and ``control_steps`` of a run-mode
    success are required).
    """
    if not isinstance(row, dict):
        return f"not a JSON object, got {_json_text(row)}"
    if "sweep_format" not in row:
        return "no 'sweep_format'"
    fmt = row["sweep_format"]
    if isinstance(fmt, bool) or fmt != SWEEP_FORMAT:
        return f"sweep_format {_json_text(fmt)}, this version writes {SWEEP_FORMAT}"
    why = _key_problem(row)
    if why:
        return why
    if not isinstance(row.get("settings"), dict):
        return f"settings: expected a JSON object, got {_json_text(row.get('settings'))}"
    if row.get("error") is not None:
        why = _text_problem("error", row["error"])
        if why:
            return why
    cases = row.get("cases")
    if not isinstance(cases, list):
        return f"cases: expected a list of case records, got {_json_text(cases)}"
    for j, case in enumerate(cases):
        why = _case_problem(f"cases[{j}]", case, row["mode"])
        if why:
            return why
    return None
