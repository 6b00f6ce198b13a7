"""Robot models (MJCF), installed as the package ``apf_mujoco.models``.

pyproject.toml maps this top-level folder to ``apf_mujoco.models`` so that
``importlib.resources.files("apf_mujoco.models")`` finds the XML files in a
wheel and in an editable install alike (see ``apf_mujoco.sim.scene``).
"""
