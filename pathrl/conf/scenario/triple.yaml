# Three no-go zones (paper section 4). Gaps: 57.2 between zones 0 and 1 (the
# "narrow passage"), 20.6 between zones 0 and 2. SPEC section 2.
name: triple
zones:
  - {center: [0, 0], radius: 240}
  - {center: [200, -400], radius: 150}
  - {center: [-300, 200], radius: 100}
goal: [-200, -400]
goal_radius: 20
start_region: [[-500, 500], [-500, 500]]
world: [[-750, 750], [-750, 750]]
start: null                # the paper's specialised agent: start=[400,400] (conf/experiment/triple_specialised.yaml)
start_spread: 0
