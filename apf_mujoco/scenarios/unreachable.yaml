# Valid input with no solution: the goal sits inside a sealed diamond of four
# rotated walls. A planner must report it unreachable (or fail within the time
# limit) without crashing and without claiming success.
format: 1
name: unreachable
world: {size: [12.0, 12.0]}
obstacles:
  - {type: box, center: [9.0607, 9.0607], size: [0.4, 3.4], yaw: 0.785398}
  - {type: box, center: [6.9393, 9.0607], size: [0.4, 3.4], yaw: 2.356194}
  - {type: box, center: [6.9393, 6.9393], size: [0.4, 3.4], yaw: 3.926991}
  - {type: box, center: [9.0607, 6.9393], size: [0.4, 3.4], yaw: 5.497787}
  - {type: cylinder, center: [4.0, 5.0], radius: 0.8}               # something to go round on the way
cases:
  - {name: walled-in, start: [1.0, 1.0], goal: [8.0, 8.0], time_limit: 40.0}
