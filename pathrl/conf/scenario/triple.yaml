# Three no-go zones (paper section 4). Gaps: 57.2 between zones 0 and 1 (the
# "narrow passage"), 20.6 between zones 0 and 2. SPEC section 2.
name: triple                # a non-empty string (in run directory names)
zones:                      # circular no-go zones: {center: [x, y], radius > 0}, world units
  - {center: [0, 0], radius: 240}
  - {center: [200, -400], radius: 150}
  - {center: [-300, 200], radius: 100}
goal: [-200, -400]          # the destination [x, y], outside every zone, inside world
goal_radius: 20             # success: a step comes this close to the goal, world units, > 0
start_region: [[-500, 500], [-500, 500]]   # [[xmin, xmax], [ymin, ymax]]: random starts and the feasible-set grid
world: [[-750, 750], [-750, 750]]          # [[xmin, xmax], [ymin, ymax]]: leaving it ends the episode (out_of_bounds)
start: null                 # a fixed start [x, y], or null: uniform over start_region (the paper's specialised
                            # agent: start=[400,400], experiment=triple_specialised)
start_spread: 0             # with start: starts are drawn uniformly within +/- this of it, world units, >= 0
