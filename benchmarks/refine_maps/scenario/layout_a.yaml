# A hand-written layout for benchmarks/refine.py: five zones of mixed sizes, two narrow gaps.
name: layout_a
zones:
  - {center: [60, 40], radius: 170}
  - {center: [-330, -120], radius: 110}
  - {center: [330, -260], radius: 120}
  - {center: [-200, 330], radius: 90}
  - {center: [60, -330], radius: 70}
goal: [-150, -450]
goal_radius: 20
start_region: [[-500, 500], [-500, 500]]
world: [[-750, 750], [-750, 750]]
start: null
start_spread: 0
