"""Scenario files: load, validate and represent one 2-D world and its planning cases.

The file format (v1) is described in ``SCENARIO.md``. A scenario is YAML (JSON is
accepted too); :func:`load_scenario` reads a file and :func:`scenario_from_dict`
validates already-parsed data. Every violation of the format raises one
:class:`ScenarioError` naming the file, the field (``cases[2].goal``) and what is
wrong; nothing else escapes. All returned objects are immutable: frozen
dataclasses, tuples and plain Python floats.

The work any input can cause is bounded (our extension of the format, the
``MAX_*`` constants of :mod:`.limits`, each named in its error): the file size, the YAML
document's size counting aliases as what they repeat (checked on the event
stream before anything is built), the world, the step count of a plan, the
rays, the counts of obstacles, cases and path points. Wrong values are
described without building their full text. YAML is read by libyaml
(``yaml.CSafeLoader``) when PyYAML has it, the pure-Python loader otherwise;
both read the same documents.

Conventions: lengths in metres, angles in radians, speeds in m/s; the world frame
has its origin at the lower-left corner of the world, x to the right, y up. The
optional ``world.origin`` (our extension) places that corner in a map frame (an
imported ROS map's ``map`` frame): :attr:`Scenario.origin`, :class:`World`.

The package holds one idea per module: :mod:`.types` (the data types, with
:mod:`.shapes` for the obstacles and :mod:`.tuning` for :class:`Tuning`),
:mod:`.limits` (the ``MAX_*`` bounds), :mod:`.errors` (:class:`ScenarioError`
and its messages), :mod:`.fields` and :mod:`.validate` (the checks),
:mod:`.safe_yaml` (the hardened YAML reader), :mod:`.regular_file` and
:mod:`.load` (reading a file).
"""

from apf_mujoco.planning.scenario.errors import ScenarioError
from apf_mujoco.planning.scenario.limits import FORMAT_VERSION as FORMAT_VERSION
from apf_mujoco.planning.scenario.limits import MAX_CASES as MAX_CASES
from apf_mujoco.planning.scenario.limits import MAX_FILE_BYTES as MAX_FILE_BYTES
from apf_mujoco.planning.scenario.limits import MAX_MAGNITUDE as MAX_MAGNITUDE
from apf_mujoco.planning.scenario.limits import MAX_MOVING_OBSTACLES as MAX_MOVING_OBSTACLES
from apf_mujoco.planning.scenario.limits import MAX_NAME_LENGTH as MAX_NAME_LENGTH
from apf_mujoco.planning.scenario.limits import MAX_NARROWER_WALLS as MAX_NARROWER_WALLS
from apf_mujoco.planning.scenario.limits import MAX_OBSTACLES as MAX_OBSTACLES
from apf_mujoco.planning.scenario.limits import MAX_PATH_POINTS as MAX_PATH_POINTS
from apf_mujoco.planning.scenario.limits import MAX_PERIMETER_STEPS as MAX_PERIMETER_STEPS
from apf_mujoco.planning.scenario.limits import MAX_PLAN_STEPS as MAX_PLAN_STEPS
from apf_mujoco.planning.scenario.limits import MAX_RAYS as MAX_RAYS
from apf_mujoco.planning.scenario.limits import MAX_ROBOT_RADIUS as MAX_ROBOT_RADIUS
from apf_mujoco.planning.scenario.limits import MAX_TIME_LIMIT as MAX_TIME_LIMIT
from apf_mujoco.planning.scenario.limits import MAX_TUNING_INT as MAX_TUNING_INT
from apf_mujoco.planning.scenario.limits import MAX_WORLD_SIDE as MAX_WORLD_SIDE
from apf_mujoco.planning.scenario.limits import MAX_YAML_ITEMS as MAX_YAML_ITEMS
from apf_mujoco.planning.scenario.limits import MAX_YAML_NESTING as MAX_YAML_NESTING
from apf_mujoco.planning.scenario.limits import MAX_YAML_VALUES as MAX_YAML_VALUES
from apf_mujoco.planning.scenario.load import load_scenario
from apf_mujoco.planning.scenario.load import packaged_scenario as packaged_scenario
from apf_mujoco.planning.scenario.shapes import (
    Box,
    Cylinder,
    MovingObstacle,
    Obstacle,
    PathMotion,
    Point,
)
from apf_mujoco.planning.scenario.tuning import RULE_SETS as RULE_SETS
from apf_mujoco.planning.scenario.tuning import Tuning, TuningError
from apf_mujoco.planning.scenario.types import KNOWLEDGE_LEVELS as KNOWLEDGE_LEVELS
from apf_mujoco.planning.scenario.types import (
    Case,
    Knowledge,
    Params,
    Robot,
    Scenario,
    Sensing,
    World,
)
from apf_mujoco.planning.scenario.validate import (
    default_time_limit,
    scenario_from_dict,
    scenario_with_case,
)

__all__ = [
    "Box",
    "Case",
    "Cylinder",
    "Knowledge",
    "MovingObstacle",
    "Obstacle",
    "Params",
    "PathMotion",
    "Point",
    "Robot",
    "Scenario",
    "ScenarioError",
    "Sensing",
    "Tuning",
    "TuningError",
    "World",
    "default_time_limit",
    "load_scenario",
    "scenario_from_dict",
    "scenario_with_case",
]
