"""Grid maps -> scenarios (ROS ``map_server`` and MovingAI maps): the public names.

The code lives in :mod:`apf_mujoco.maps` (one module per idea: ROS YAML
files, images, MovingAI maps and ``.scen`` files, cases, the import itself);
this module re-exports its public names (``__all__`` is the package's), so
``apf_mujoco.map_import.import_map`` keeps working.
"""

from __future__ import annotations

from apf_mujoco.maps import *  # noqa: F403
from apf_mujoco.maps import __all__  # noqa: F401

# also public, as before (not in __all__): the random-case and file-size limits
from apf_mujoco.maps.cases import (  # noqa: F401
    MAX_REACH_CELLS,
    POINT_TOLERANCE,
    RANDOM_MARGIN,
    RANDOM_SEPARATION,
)
from apf_mujoco.maps.files import MAX_IMAGE_BYTES, MAX_TEXT_BYTES, MAX_YAML_BYTES  # noqa: F401
