"""Gymnasium environments (the ``rl`` extra: ``pip install 'apf-mujoco[rl]'``).

Importing this package registers :data:`ENV_ID` (``apf_mujoco/OmniNav-v0``,
:class:`~apf_mujoco.envs.omni_nav.OmniNavEnv`) with Gymnasium, so that::

    import gymnasium
    import apf_mujoco.envs

    env = gymnasium.make("apf_mujoco/OmniNav-v0", scenario="paper_like", case="c3")

works, and so does ``gymnasium.make("apf_mujoco.envs:apf_mujoco/OmniNav-v0")``
(Gymnasium imports the module itself). The entry point,
:func:`~apf_mujoco.envs.omni_nav.make_env`, wraps the env in a ``TimeLimit`` of the
scenario's and case's own time limit in control steps (``env.spec.max_episode_steps``;
the env truncates each case at its own limit too). The expert policy is
:class:`~apf_mujoco.envs.expert.ApfPolicy`. Without gymnasium, importing this
package raises :class:`~apf_mujoco.extras.MissingExtraError` naming the extra.
"""

from __future__ import annotations

import importlib
from typing import Any

from apf_mujoco.extras import require

_gym = require("gymnasium", "rl", "apf_mujoco.envs (the Gymnasium environment)")

#: The Gymnasium id of :class:`~apf_mujoco.envs.omni_nav.OmniNavEnv`.
ENV_ID = "apf_mujoco/OmniNav-v0"

if ENV_ID not in _gym.registry:
    # max_episode_steps is not fixed here: the entry point computes it from the time
    # limit of the scenario and case the env is made with (a number for the default
    # scenario would cut the cases of scenarios with longer limits short).
    _gym.register(id=ENV_ID, entry_point="apf_mujoco.envs.omni_nav:make_env")

__all__ = ["ENV_ID", "ApfPolicy", "GeodesicDistance", "OmniNavEnv", "max_episode_steps"]

_WHERE = {
    "OmniNavEnv": "omni_nav",
    "max_episode_steps": "omni_nav",
    "ApfPolicy": "expert",
    "GeodesicDistance": "geodesic_reward",
}


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
