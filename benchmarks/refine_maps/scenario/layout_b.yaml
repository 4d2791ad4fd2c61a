# A hand-written layout for benchmarks/refine.py: a wall of three zones between most starts and the goal.
name: layout_b
zones:
  - {center: [-280, -150], radius: 130}
  - {center: [0, -150], radius: 130}
  - {center: [280, -150], radius: 130}
  - {center: [250, 300], radius: 100}
goal: [100, -450]
goal_radius: 20
start_region: [[-500, 500], [-500, 500]]
world: [[-750, 750], [-750, 750]]
start: null
start_spread: 0
