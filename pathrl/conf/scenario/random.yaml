# A random map (pathrl.scenario.random_layout): n_zones circular zones and a goal drawn from layout_seed, the
# same map for the same keys on every machine (and for a saved run's evaluate, plan, compare, resume).
#   python -m pathrl.train scenario=random scenario.n_zones=4 scenario.layout_seed=7
# Every layout is valid and its goal reachable from every free start: zones inside the world, the goal in the
# start square at least 2 goal_radius from every zone, at most half the start square covered.
# `python -m pathrl.maps scenario=random scenario.n_zones=4 scenario.layout_seed=7` writes the map out as a scenario
# file (its zones and goal as numbers) to keep and edit in conf/scenario/.
name: random${.n_zones}_s${.layout_seed}   # a non-empty string (in run directory names): random4_s7
n_zones: 4                  # zones drawn, an integer >= 1 (18 fit with the default keys; crowded maps get smaller radii)
layout_seed: 0              # the layout's seed, an integer >= 0 (independent of the run's seed)
radius_range: [60, 240]     # [min, max] zone radius, world units, 0 < min <= max (the turn radius is 38.2)
min_gap: 20                 # the least distance between two zones' edges (and 1 or more from the world's edge),
                            # world units; gaps narrower than the 76-unit turn diameter are flown straight
                            # through; < 0: zones may overlap by that much (never in a ring that walls off a pocket)
zones: null                 # drawn from layout_seed (must stay null)
goal: null                  # drawn from layout_seed (must stay null)
goal_radius: 20             # success: a step comes this close to the goal, world units, > 0
start_region: [[-500, 500], [-500, 500]]   # [[xmin, xmax], [ymin, ymax]]: zone centres, the goal, random starts and
                                           # the feasible-set grid
world: [[-750, 750], [-750, 750]]          # [[xmin, xmax], [ymin, ymax]]: leaving it ends the episode (out_of_bounds)
start: null                 # a fixed start [x, y] (kept clear of the zones), or null: uniform over start_region
start_spread: 0             # with start: starts are drawn uniformly within +/- this of it, world units, >= 0
