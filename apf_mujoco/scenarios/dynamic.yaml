# Moving targets and moving obstacles on our paper-like world, after the seed
# paper's Figs. 16 (moving target, known world, Section 4.4), 18 (moving target
# and moving obstacle, partially known world, Section 4.5) and 21 (unknown world,
# rangefinders only, Section 4.6). Every case replans each control step in
# MuJoCo and must reach the target without contact within its time limit.
format: 1
name: dynamic
world: {size: [20.0, 20.0]}
obstacles:
  - {type: box, center: [10.0, 10.0], size: [2.4, 2.4], yaw: 0.785}    # the static world of paper_like.yaml
  - {type: box, center: [5.5, 14.5], size: [4.0, 0.7], yaw: 0.3}
  - {type: cylinder, center: [4.0, 7.0], radius: 1.3}
  - {type: box, center: [16.8, 6.0], size: [0.6, 4.2], yaw: 0.0}
  - {type: box, center: [15.2, 7.8], size: [3.8, 0.6], yaw: 0.0}
  - {type: box, center: [15.2, 4.2], size: [3.8, 0.6], yaw: 0.0}
  - {type: cylinder, center: [14.0, 15.5], radius: 1.0}
  - {type: box, center: [9.0, 3.5], size: [0.8, 3.6], yaw: -0.25}
  - {type: cylinder, center: [17.5, 12.0], radius: 0.7}
  - {type: box, center: [10.5, 17.5], size: [3.2, 0.8], yaw: 0.0}
  - {type: cylinder, center: [6.5, 10.5], radius: 0.6}
  - {type: box, center: [2.5, 18.0], size: [1.8, 0.6], yaw: -0.6}
moving_obstacles:
  - {type: cylinder, radius: 0.5, path: [[7.0, 5.5], [7.0, 9.0]], speed: 0.3, loop: true}    # across unknown-dynamic's route
  - {type: box, size: [0.6, 0.6], yaw: 0.0, path: [[12.5, 8.6], [12.5, 12.4]], speed: 0.3, loop: true}  # across partial's route
cases:
  - name: d1
    start: [1.0, 19.0]
    goal: [16.0, 19.0]
    target_motion: {path: [[16.0, 19.0], [19.0, 17.5], [19.0, 14.5]], speed: 0.2, loop: false}
    time_limit: 60.0
  - name: d2
    start: [19.0, 1.0]
    goal: [2.0, 1.5]
    target_motion: {path: [[2.0, 1.5], [1.5, 4.0]], speed: 0.15, loop: false}
    time_limit: 60.0
  - name: d3
    start: [1.0, 12.0]
    goal: [12.0, 1.0]
    target_motion: {path: [[12.0, 1.0], [15.0, 1.8], [19.0, 2.0]], speed: 0.2, loop: false}
    time_limit: 60.0
  - name: partial
    start: [19.0, 8.8]
    goal: [1.5, 12.0]
    knowledge: partial
    target_motion: {path: [[1.5, 12.0], [1.5, 9.5]], speed: 0.1, loop: true}
    time_limit: 60.0
  - name: unknown-static
    start: [1.0, 1.0]
    goal: [18.0, 19.0]
    knowledge: unknown
    time_limit: 60.0
  - name: unknown-dynamic
    start: [19.0, 1.0]
    goal: [3.0, 12.5]
    knowledge: unknown
    target_motion: {path: [[3.0, 12.5], [1.0, 11.0]], speed: 0.1, loop: true}
    time_limit: 60.0
