# Our own trap gallery: one scene per failure of the traditional APF that the
# seed paper names (its Figs. 1 and 12), each isolated in its own corner of a
# 20 m x 20 m world. The traditional APF stops in a local minimum, oscillates
# or never reaches a goal beside an obstacle; the improved APF (eqs. (15)-(16)
# and (19)-(20), Figs. 5-6, wall-following of Section 3.3) with regression
# search reaches every goal.
format: 1
name: traps
world: {size: [20.0, 20.0]}
obstacles:
  - {type: box, center: [5.0, 17.0], size: [0.6, 3.0], yaw: 0.0}      # collinear: start, wall and goal on one line
  - {type: box, center: [15.0, 17.0], size: [4.4, 0.6], yaw: 0.0}     # U-trap open to the south: back wall
  - {type: box, center: [13.1, 15.4], size: [0.6, 2.6], yaw: 0.0}     #         west arm
  - {type: box, center: [16.9, 15.4], size: [0.6, 2.6], yaw: 0.0}     #         east arm
  - {type: cylinder, center: [5.0, 4.0], radius: 1.2}                 # a lone circle, head-on
  - {type: box, center: [15.0, 9.0], size: [2.4, 1.0], yaw: 0.4}      # rotated box, the goal 0.3 m off its face
  - {type: box, center: [2.0, 11.0], size: [4.0, 0.8], yaw: 0.0}      # narrow passage: a wall with a 1.0 m gap
  - {type: box, center: [7.0, 11.0], size: [4.0, 0.8], yaw: 0.0}
  - {type: box, center: [15.5, 4.0], size: [2.2, 2.2], yaw: 0.785398}  # square, a vertex pointing at the robot
cases:
  - {name: collinear, start: [1.5, 17.0], goal: [8.5, 17.0]}
  - {name: u-trap, start: [15.0, 12.5], goal: [15.0, 19.0]}
  - {name: circle-head-on, start: [1.2, 4.0], goal: [9.0, 4.0]}
  - {name: goal-near-obstacle, start: [13.33, 12.96], goal: [14.69, 9.74]}
  - {name: narrow-passage, start: [4.5, 8.5], goal: [4.5, 13.5]}
  - {name: vertex, start: [11.5, 4.0], goal: [19.0, 4.0]}
  - {name: u-trap-unknown, start: [15.0, 12.5], goal: [15.0, 19.0], knowledge: unknown}
