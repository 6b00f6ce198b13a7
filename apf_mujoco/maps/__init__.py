"""Grid maps -> scenarios: ROS ``map_server`` maps and MovingAI benchmark maps.

Two map formats are read into a :class:`GridMap` (a boolean grid, row 0 at the
top, as in the image or the text), and :func:`import_map` turns one into a
:class:`~apf_mujoco.planning.scenario.Scenario` (``SCENARIO.md``):

* **ROS map_server** (:func:`read_ros_map`, :mod:`apf_mujoco.maps.ros`): a YAML
  file and its image, a PGM (P5 binary or P2 plain) or anything imageio reads
  (:mod:`apf_mujoco.maps.images`), classified as map_server does.
* **MovingAI** (:func:`read_movingai_map`, :mod:`apf_mujoco.maps.movingai`): an
  octile ``.map``, and an optional ``.scen`` file (:func:`read_scen`) giving
  the cases.

The cases (:mod:`apf_mujoco.maps.cases`) are the ``.scen`` problems, explicit
start/goal pairs and, when there are no others or when asked for, random
solvable ones (:mod:`apf_mujoco.maps.free_space`). :mod:`apf_mujoco.maps.importing`
builds the scenario; :mod:`apf_mujoco.maps.result` tells what was made.

Every bad input raises :class:`MapImportError` (a ``ValueError``) with one
line naming the file and what is wrong. The work is bounded: at most
:data:`MAX_MAP_SIDE` cells a side, files of bounded size
(:mod:`apf_mujoco.maps.files`), and the scenario limits (``MAX_*`` of
:mod:`apf_mujoco.planning.scenario`). This package imports only
:mod:`apf_mujoco.planning`.
"""

from __future__ import annotations

from apf_mujoco.maps.errors import MapImportError
from apf_mujoco.maps.files import MAX_MAP_SIDE
from apf_mujoco.maps.grid import GridMap, cell_center
from apf_mujoco.maps.importing import import_map, read_map
from apf_mujoco.maps.movingai import ScenPair, read_movingai_map, read_scen
from apf_mujoco.maps.result import ImportResult
from apf_mujoco.maps.ros import read_ros_map

__all__ = [
    "MAX_MAP_SIDE",
    "GridMap",
    "ImportResult",
    "MapImportError",
    "ScenPair",
    "cell_center",
    "import_map",
    "read_map",
    "read_movingai_map",
    "read_ros_map",
    "read_scen",
]
