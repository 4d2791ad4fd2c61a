# One no-go zone (paper section 3). SPEC section 2.
name: single                # a non-empty string (in run directory names)
zones:                      # circular no-go zones: {center: [x, y], radius > 0}, world units
  - {center: [0, 0], radius: 240}
goal: [-200, -400]          # the destination [x, y], outside every zone, inside world
goal_radius: 20             # success: a step comes this close to the goal, world units, > 0
start_region: [[-500, 500], [-500, 500]]   # [[xmin, xmax], [ymin, ymax]]: random starts and the feasible-set grid
world: [[-750, 750], [-750, 750]]          # [[xmin, xmax], [ymin, ymax]]: leaving it ends the episode (out_of_bounds)
start: null                 # a fixed start [x, y] (the specialised agent), or null: uniform over start_region
start_spread: 0             # with start: starts are drawn uniformly within +/- this of it, world units, >= 0
