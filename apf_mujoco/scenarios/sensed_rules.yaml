# The four side rules of the improved wall-following in an unknown world (the
# seed paper's Section 3.3 and Fig. 8): one scene per rule, each in its own
# quarter of a 20 m x 20 m world. The robot knows only its pose and the goal and
# sees walls through its ring of 3 m rangefinders; in a MuJoCo run with
# improved-apf-rs it stops about 0.9 m in front of the wall (the APF is stuck)
# and the FIRST side choice is decided by the rule in the case's name:
#
#   rule-a (south-west): a 6 m wall, the robot heads straight at it 1.0 m below
#       its north end, so that end is in sensing range and the south end (5 m
#       away) is not: (a) go round the visible, north end.
#   rule-b (south-east): a short 2.8 m wall, the robot heads at it off-centre,
#       0.9 m above its south end and 1.9 m below its north end: both ends in
#       range, (b) go round the closer, south end.
#   rule-c (north-east): a 7 m wall met obliquely: the robot drives up and to the
#       right (about 45 degrees off the wall's normal) and stops with both ends
#       3.3 m and 3.7 m away, out of range: (c) keep the moving tendency of its
#       last five moves, up the wall, and go round the north end.
#   rule-d (north-west): start, the middle of a 7 m wall and goal on one line;
#       the robot drives straight at the wall, no end is in range and its
#       tendency is the wall's normal: (d) a random side (seeded; either end).
#
# An end counts as in range only when the ray just past it would have seen the
# wall continued within range, so from 0.9 m in front of a wall an end more
# than about 2.4 m off the robot's line is out of range. Every scene is more
# than 3 m from the others' routes: no robot ever senses another scene's wall.
format: 1
name: sensed_rules
world: {size: [20.0, 20.0]}
obstacles:
  - {type: box, center: [5.0, 4.5], size: [0.4, 6.0], yaw: 0.0}     # rule-a: y 1.5 .. 7.5
  - {type: box, center: [15.0, 6.1], size: [0.4, 2.8], yaw: 0.0}    # rule-b: y 4.7 .. 7.5
  - {type: box, center: [15.0, 15.0], size: [0.4, 7.0], yaw: 0.0}   # rule-c: y 11.5 .. 18.5
  - {type: box, center: [5.0, 15.0], size: [0.4, 7.0], yaw: 0.0}    # rule-d: y 11.5 .. 18.5
cases:
  - {name: rule-a, start: [1.5, 6.5], goal: [8.5, 6.5], knowledge: unknown, time_limit: 30.0}
  - {name: rule-b, start: [11.5, 5.6], goal: [18.5, 5.6], knowledge: unknown, time_limit: 30.0}
  - {name: rule-c, start: [11.0, 12.9], goal: [17.5, 15.6], knowledge: unknown, time_limit: 30.0}
  - {name: rule-d, start: [1.5, 15.0], goal: [8.5, 15.0], knowledge: unknown, time_limit: 30.0}
