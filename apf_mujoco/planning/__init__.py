"""The method of the seed paper (Li, Tamura, Yamashita, Asama 2013), MuJoCo-free.

One module per idea of the paper:

=====================  ==========================================================
``scenario``           scenario files (SCENARIO.md) -> typed, immutable objects
``world``              the planner's view: known shapes and/or sensed points
``geometry``           C-space clearances, eq. (6); segment clearance (compiled)
``forces``             attraction eqs. (3)-(4), (15)-(16); repulsion (6)-(10),
                       vanishing near the goal (19)-(20); tangents (Figs. 5-6)
``local_minimum``      local minimum and oscillation tests, eqs. (13)-(14)
``apf``                the APF point sequence (Section 3.1), escapes (3.2-3.3)
``escape``             the memory of stops and leave points shared by the
                       one-shot planner and the replanner
``wall_following``     known world: the shorter side (Fig. 7); sensed world:
                       rules (a)-(d) (Section 3.3)
``regression_search``  shortcutting that keeps clearance D0 (Section 3.4)
``bidirectional``      both directions, keep the shorter (Section 5.2)
``perception``         rangefinder scans -> obstacle points and visible sides
``replanning``         replanning every control step (moving target/obstacles,
                       local sensing)
``planners``           planners by name, ``PlanResult``
=====================  ==========================================================

Nothing here imports MuJoCo; :mod:`apf_mujoco.sim` sits on top.
"""
