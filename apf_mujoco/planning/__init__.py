"""The method of the seed paper (Li, Tamura, Yamashita, Asama 2013), MuJoCo-free.

One module per idea of the paper:

=====================  ==========================================================
``scenario``           scenario files (SCENARIO.md) -> typed, immutable objects
``world``              the planner's view: known shapes and/or sensed points
``geometry``           C-space clearances rho of eq. (6); segment clearance (compiled)
``forces``             attraction eqs. (4), (16); repulsion (7)-(10),
                       vanishing near the goal (19)-(20); tangents (Figs. 5-6)
``mechanisms``         the method's mechanisms by name, each can be switched off
``local_minimum``      force test eq. (14); oscillation, no-progress tests (ours)
``apf``                the APF point sequence (Sections 3.1-3.2, steps 1-5 of
                       Section 3.4), escapes by wall-following (Section 3.3)
``escape``             the memory of stops and leave points shared by the
                       one-shot planner and the replanner
``wall_following``     known world: the shorter side (Fig. 7); sensed world:
                       rules (a)-(d) (Section 3.3, Figs. 7-8)
``tendency``           the moving tendency of the last five moves (rule (c))
``regression_search``  shortcutting that keeps clearance D0 (Section 3.4, Fig. 9)
``bidirectional``      both directions, keep the shorter (Section 5.2); RS
                       before comparing is our variant
``perception``         rangefinder scans -> obstacle points and visible sides
``replanning``         replanning every control step (moving target/obstacles,
                       local sensing)
``planners``           planners by name, ``PlanResult``
=====================  ==========================================================

Nothing here imports MuJoCo; :mod:`apf_mujoco.sim` sits on top.
"""
