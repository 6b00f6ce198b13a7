"""The method of the seed paper (Li, Tamura, Yamashita, Asama 2013), MuJoCo-free.

One module per idea of the paper:

=====================  ==========================================================
``scenario``           scenario files (SCENARIO.md) -> typed, immutable objects
``world``              the planner's view: known shapes and/or sensed points
``geometry``           C-space clearances rho of eq. (6); segment clearance (compiled:
                       ``shape_features``, ``feature_rows``, ``clearance``,
                       ``spatial_index`` on ``packed_world``)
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
``geodesic``           known maps: the shorter side of Fig. 7 measured on the map
                       (ours; ``geodesic_way``, ``geodesic_field``, ``geodesic_grid``,
                       ``grid_search``, ``focused_search``, ``search_arrays``,
                       ``corridor``, ``binary_heap``)
``tendency``           the moving tendency of the last five moves (rule (c))
``regression_search``  shortcutting that keeps clearance D0 (Section 3.4, Fig. 9)
``bidirectional``      both directions, keep the shorter (Section 5.2); RS
                       before comparing is our variant
``occupancy``          occupied grid cells merged into few boxes
``perception``         rangefinder scans -> obstacle points and visible sides
``seen_map``           escapes on the map seen so far (ours)
``moving_obstacles``   which hits move and where they go (Sections 4.4-4.5)
``replanning``         replanning every control step (moving target/obstacles,
                       local sensing)
``plan_result``        ``PlanResult``, ``PlannerError``, input checks
``planners``           planners by name, ``prepare``, ``plan``
=====================  ==========================================================

Every module in one line: ``docs/ARCHITECTURE.md``.

Nothing here imports MuJoCo; :mod:`apf_mujoco.sim` sits on top.
"""
