"""Evaluation: the paper's experiments, peer planners, the optimum, world generators, plots.

Sits on top of :mod:`apf_mujoco.planning` and :mod:`apf_mujoco.sim`; nothing in
those imports from here.
"""
