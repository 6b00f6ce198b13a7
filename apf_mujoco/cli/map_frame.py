"""What ``plan`` and ``run`` share about cases, frames and path files (ours):

* ``--case`` takes a case name or ``X0,Y0,X1,Y1``, a start/goal pair added as a
  case ``query-<i>`` (:func:`select_cases`), in the ``--frame`` given;
* ``--frame map`` reports every point (``start``, ``goal``, ``path``,
  ``apf_path``, ``planned_path``) in the map frame of the scenario's
  ``world.origin``; every record says its ``frame`` and ``origin``
  (:func:`records_in_frame`);
* ``--path-out`` writes each case's ``path`` as a ``nav_msgs/Path`` YAML or a
  CSV (:func:`write_path_files`), one file per case (:func:`per_case_paths`,
  the rule of ``--video``).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from apf_mujoco.cli.parsing import UsageError, parse_case_pair
from apf_mujoco.output import safe_name
from apf_mujoco.planning.frames import from_frame, to_frame
from apf_mujoco.planning.scenario import Case, Scenario, ScenarioError, scenario_with_case

#: Record fields holding a list of ``[x, y]`` points.
POINT_LISTS = ("path", "apf_path", "planned_path")

__all__ = [
    "POINT_LISTS",
    "per_case_path",
    "per_case_paths",
    "record_in_frame",
    "records_in_frame",
    "select_cases",
    "write_path_files",
]


def _query_name(scenario: Scenario, i: int) -> str:
    names = {c.name for c in scenario.cases}
    name, n = f"query-{i}", i
    while name in names:
        n += 1000
        name = f"query-{n}"
    return name


def select_cases(
    scenario: Scenario,
    specs: Sequence[str] | None,
    frame: str = "world",
    knowledge: str | None = None,
) -> tuple[Scenario, tuple[Case, ...]]:
    """The scenario and its cases selected by ``--case`` values ``specs`` (every case
    when empty), in the order given (duplicates dropped).

    A value is the name of a case of the scenario or, when no case has that
    name, ``X0,Y0,X1,Y1``: a case ``query-<i>`` from ``(X0, Y0)`` to ``(X1,
    Y1)`` in ``frame`` (``map``: shifted by ``world.origin``), checked as a
    scenario file's case is and added to the scenario (knowledge ``known``
    unless ``knowledge``). ``knowledge`` given overrides the knowledge of every
    case selected. Bad values are :class:`UsageError` or a
    :class:`~apf_mujoco.planning.scenario.ScenarioError` naming ``--case``.
    """
    names: list[str] = []
    known = {c.name for c in scenario.cases}
    queries = 0
    for spec in dict.fromkeys(specs or ()):
        if spec in known or "," not in spec:
            names.append(spec)  # a name (an unknown one: the scenario's error lists them)
            continue
        try:
            x0, y0, x1, y1 = parse_case_pair(spec)
        except argparse.ArgumentTypeError as e:
            raise UsageError(f"--case {spec!r}: neither a case name nor {e}") from None
        start, goal = from_frame([[x0, y0], [x1, y1]], scenario, frame).tolist()
        queries += 1
        try:
            scenario, case = scenario_with_case(
                scenario,
                _query_name(scenario, queries),
                start,
                goal,
                knowledge=knowledge or "known",
                field=f"--case {spec}",
            )
        except ScenarioError as e:
            if frame != "map":
                raise
            raise ScenarioError(e.source, e.field, f"{e.problem} {_map_note(scenario)}") from None
        names.append(case.name)
    if knowledge is not None:
        scenario = scenario.with_knowledge(knowledge, names or None)
    return scenario, scenario.select_cases(names)


def _map_note(scenario: Scenario) -> str:
    """How the world lies in the map frame, for errors about map-frame points."""
    (x0, y0), (w, h) = scenario.origin, scenario.world_size
    return (
        f"(world coordinates; --frame map: the world is [{x0:g}, {x0 + w:g}] x "
        f"[{y0:g}, {y0 + h:g}] in the map frame, world.origin [{x0:g}, {y0:g}])"
    )


def record_in_frame(
    record: dict[str, Any], scenario: Scenario, case: Case, frame: str
) -> dict[str, Any]:
    """``record`` (a result of ``case``) with ``frame``, ``origin``, ``start`` and
    ``goal`` set and its point lists (:data:`POINT_LISTS`) in ``frame``."""
    out = dict(record)
    out["frame"] = frame
    out["origin"] = [float(v) for v in scenario.origin]
    start, goal = to_frame([case.start, case.goal], scenario, frame).tolist()
    out["start"], out["goal"] = start, goal
    for key in POINT_LISTS:
        if out.get(key) is not None:
            out[key] = to_frame(out[key], scenario, frame).reshape(-1, 2).tolist()
    return out


def records_in_frame(
    records: Sequence[dict[str, Any]], scenario: Scenario, cases: Sequence[Case], frame: str
) -> list[dict[str, Any]]:
    """:func:`record_in_frame` of every record, the cases in the same order."""
    return [record_in_frame(r, scenario, c, frame) for r, c in zip(records, cases, strict=True)]


def per_case_path(template: str, case_name: str, n_cases: int) -> str:
    """An output path for one case: ``{case}`` in ``template`` is replaced by the case
    name made file-safe (:func:`~apf_mujoco.output.safe_name`, so it never adds a
    folder nor leaves the one asked for); otherwise, with several cases, each
    gets ``_<case>`` before the extension."""
    name = safe_name(case_name)
    if "{case}" in template:
        return template.replace("{case}", name)
    if n_cases == 1:
        return template
    p = Path(template)
    return str(p.with_name(f"{p.stem}_{name}{p.suffix}"))


def per_case_paths(
    template: str, cases: Sequence[Case], flag: str, verb: str = "written"
) -> dict[str, str]:
    """``flag``'s path per case name; :class:`UsageError` when two cases would share one
    (they "would both be ``verb`` to" it)."""
    paths: dict[str, str] = {}
    by_path: dict[str, str] = {}
    for c in cases:
        path = per_case_path(template, c.name, len(cases))
        if path in by_path:
            # only file-safe names can collide: the cases' own names are distinct, and
            # '{case}' or the '_<case>' suffix puts each into its path
            raise UsageError(
                f"{flag} {template!r}: cases {by_path[path]!r} and {c.name!r} would both be "
                f"{verb} to {path!r}: both names are {safe_name(c.name)!r} once made "
                "file-safe (characters outside A-Z a-z 0-9 . _ - become '_'); rename one "
                "of the cases"
            )
        by_path[path] = c.name
        paths[c.name] = path
    return paths


def write_path_files(
    files: dict[str, str], records: Sequence[dict[str, Any]], written: list[str]
) -> None:
    """``--path-out``: each record's ``path`` to its case's file in ``files``, in the
    record's ``frame`` (``header.frame_id``), noted in ``written``."""
    from apf_mujoco.maps.ros_path import write_path

    for r in records:
        file = files.get(r["case"])
        if file is None:
            continue
        write_path(file, r["path"], frame_id=r.get("frame", "world"), what="--path-out")
        written.append(f"path written to {file} (frame {r.get('frame', 'world')})")
