# One no-go zone (paper section 3). SPEC section 2.
name: single
zones:
  - {center: [0, 0], radius: 240}
goal: [-200, -400]
goal_radius: 20            # success: a step comes this close to the goal
start_region: [[-500, 500], [-500, 500]]   # random starts and the feasible-set grid
world: [[-750, 750], [-750, 750]]          # leaving it ends the episode (out_of_bounds)
start: null                # a fixed start [x, y] (the specialised agent), or null: uniform
start_spread: 0            # with start: starts are drawn uniformly within +/- this of it
