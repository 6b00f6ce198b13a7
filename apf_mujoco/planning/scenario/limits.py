"""The fixed numbers and names of the scenario format (``SCENARIO.md``).

The format's version, its top-level keys, the tolerance of geometric
comparisons, and the upper bounds on the work any input can cause: the
``MAX_*`` constants (our extension of the format, each named in its error),
with Python's own limit on the digits of an integer.
"""

from __future__ import annotations

import sys

FORMAT_VERSION = 1
# Geometric comparisons (start/goal clearance, target path start) tolerate this much
# floating-point noise, so a point exactly robot.radius away is not rejected.
_EPS = 1e-9

# Upper bounds: our extension of SCENARIO.md, so that no input can cause unbounded
# work or memory. Each violation is a ScenarioError naming the file and the field.
#: Largest scenario file read (bytes): 16 MiB.
MAX_FILE_BYTES = 16 * 1024 * 1024
#: Most values (scalars, lists, mappings) a YAML document may hold, counting every
#: alias as the values it repeats (so an "alias bomb" is rejected while parsing).
MAX_YAML_VALUES = 500_000
#: Deepest nesting of lists and mappings in a YAML document.
MAX_YAML_NESTING = 50
#: Most items in any one list or mapping of a YAML document.
MAX_YAML_ITEMS = 10_000
#: Longest scenario or case name (characters).
MAX_NAME_LENGTH = 256
#: Largest world side (m): 10 km.
MAX_WORLD_SIDE = 10_000.0
#: Largest robot radius (m).
MAX_ROBOT_RADIUS = 100.0
#: Largest magnitude of any other number: coordinates, sizes, radii, speeds,
#: ``params`` and ``sensing.range``.
MAX_MAGNITUDE = 1.0e6
#: Largest ``tuning.inflation`` (m): a preferred clearance, not a room size (the
#: geodesic grid looks at every obstacle within it of each cell).
MAX_INFLATION = 5.0
#: Most APF steps around the world's border: world perimeter / ``params.step``
#: (a 10 km square world at a step of 1 cm, a 10 m one at 10 micrometres).
MAX_PERIMETER_STEPS = 4_000_000
#: Most steps of one plan: ``tuning.budget_perimeters`` (and
#: ``tuning.replan_budget_perimeters``) x world perimeter / ``params.step``; the
#: default budget of 25 perimeters at MAX_PERIMETER_STEPS is exactly this.
MAX_PLAN_STEPS = 100_000_000
#: Most rangefinder rays (one every 0.1 degree).
MAX_RAYS = 3600
#: Most static obstacles.
MAX_OBSTACLES = 10_000
#: Most moving obstacles.
MAX_MOVING_OBSTACLES = 1_000
#: Most cases in one file.
MAX_CASES = 1_000
#: Most points of one path (moving obstacle or target).
MAX_PATH_POINTS = 10_000
#: Longest ``time_limit`` of a case (simulated seconds): one hour.
MAX_TIME_LIMIT = 3600.0
#: Largest integer ``tuning`` value, largest ``tuning.narrower_walls``, and largest
#: ``tuning.geodesic_max_cells`` (a grid of 4 000 000 cells takes some 150 MB).
MAX_TUNING_INT = 1_000_000
MAX_NARROWER_WALLS = 16
MAX_GEODESIC_CELLS = 4_000_000

#: The top-level keys: required, then optional.
_TOP_REQUIRED = ("format", "name", "world", "cases")
_TOP_OPTIONAL = ("robot", "params", "tuning", "sensing", "obstacles", "moving_obstacles")


def _int_digit_limit() -> int:
    """The most digits Python converts to an integer (0: no limit)."""
    get = getattr(sys, "get_int_max_str_digits", None)
    return get() if get is not None else 0


def _too_many_digits(text: str) -> int:
    """The digit count of an integer literal Python refuses to convert (a part of a
    YAML sexagesimal ``1:30`` counts alone; hex and binary have no limit), else 0."""
    limit = _int_digit_limit()
    digits = text.strip().replace("_", "").lstrip("+-")
    parts = digits.split(":")
    if limit and not digits.startswith(("0b", "0x")) and any(len(x) > limit for x in parts):
        return len(digits) - len(parts) + 1
    return 0
