# An example of a user's own map. pathrl searches ./conf (and $PATHRL_CONFIG_DIR) before its shipped
# configs, so this file is selected with `python -m pathrl.train scenario=four_zones` from this directory.
# Units are the paper's length units; the vehicle and the start square are those of the shipped maps.
name: four_zones
zones:                     # circles the vehicle must not enter: center [x, y], radius > 0
  - {center: [0, 0], radius: 160}
  - {center: [260, -300], radius: 110}
  - {center: [-320, 180], radius: 120}
  - {center: [300, 260], radius: 90}
goal: [-250, -400]         # the goal's center; it must lie outside every zone
goal_radius: 20            # reaching within this distance of the goal ends the episode as a success
start_region: [[-500, 500], [-500, 500]]   # starts are drawn in this square ([x range], [y range])
world: [[-750, 750], [-750, 750]]          # leaving this box ends the episode
start: null                # null: random starts in start_region; [x, y]: one fixed start
start_spread: 0            # with a fixed start, the half-width of a square of jitter around it
