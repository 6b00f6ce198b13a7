# Our own 20 m x 20 m example world in the spirit of the seed paper's Fig. 13
# (Li, Tamura, Yamashita, Asama 2013), Table 1 parameters: rotated and
# axis-aligned boxes, cylinders, a U-shaped trap open to the west and a goal
# within d_ob of an obstacle. Ten static known-world cases c1-c10: the
# traditional APF is caught (local minimum, oscillation, non-reachable target)
# on about half of them, the improved APF escapes by wall-following and the
# regression search shortens what it found.
format: 1
name: paper-like
world: {size: [20.0, 20.0]}
obstacles:
  - {type: box, center: [10.0, 10.0], size: [2.4, 2.4], yaw: 0.785}    # diamond on the diagonal of c1
  - {type: box, center: [5.5, 14.5], size: [4.0, 0.7], yaw: 0.3}       # rotated wall, upper left
  - {type: cylinder, center: [4.0, 7.0], radius: 1.3}
  - {type: box, center: [16.8, 6.0], size: [0.6, 4.2], yaw: 0.0}       # U-trap, open to the west: back wall
  - {type: box, center: [15.2, 7.8], size: [3.8, 0.6], yaw: 0.0}       #         upper arm
  - {type: box, center: [15.2, 4.2], size: [3.8, 0.6], yaw: 0.0}       #         lower arm
  - {type: cylinder, center: [14.0, 15.5], radius: 1.0}
  - {type: box, center: [9.0, 3.5], size: [0.8, 3.6], yaw: -0.25}      # slanted post, lower middle
  - {type: cylinder, center: [17.5, 12.0], radius: 0.7}                # the goal of c5 sits close to it
  - {type: box, center: [10.5, 17.5], size: [3.2, 0.8], yaw: 0.0}
  - {type: cylinder, center: [6.5, 10.5], radius: 0.6}
  - {type: box, center: [2.5, 18.0], size: [1.8, 0.6], yaw: -0.6}
cases:
  - {name: c1, start: [1.0, 1.0], goal: [19.0, 19.0]}     # corner to corner, dead into the diamond
  - {name: c2, start: [19.0, 3.0], goal: [7.0, 12.0]}      # round the back of the U-trap
  - {name: c3, start: [13.0, 6.0], goal: [19.0, 6.0]}     # from inside the U-trap, goal behind its back wall
  - {name: c4, start: [19.0, 9.3], goal: [1.0, 11.5]}
  - {name: c5, start: [12.0, 12.2], goal: [17.5, 12.95]}  # goal 0.25 m from the cylinder: eqs. 19-20
  - {name: c6, start: [19.0, 14.0], goal: [8.0, 19.0]}
  - {name: c7, start: [13.0, 19.0], goal: [2.0, 2.0]}
  - {name: c8, start: [1.0, 4.0], goal: [18.0, 1.5]}      # along the bottom, into the slanted post
  - {name: c9, start: [12.0, 19.0], goal: [12.0, 1.0]}     # top to bottom, straight into the end of a box
  - {name: c10, start: [1.0, 9.0], goal: [13.0, 13.0]}
