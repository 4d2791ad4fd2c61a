# @package _global_
# One policy for every map (pathrl.anymap, docs/anymap.md): each agent of the training env flies its own map,
# drawn at each reset from any_map.maps seeded random_layout maps of 1 to 5 zones; the networks see the goal, the
# exact shortest path's next waypoints (the subgoal) and the nearest zones in the vehicle's frame. The periodic
# evaluations (the kept policy, the stops) fly scenario's map: random3_s500000, a map of no training seed and of
# no held-out one (benchmarks/anymap.py).
#   python -m pathrl.train experiment=any_map
defaults:
  - override /scenario: random
scenario:
  n_zones: 3
  layout_seed: 500000
any_map:
  max_zones: 5          # zone slots of every agent, an integer in [1, 32]
  nearest: 5            # the zone slots the networks see, nearest first, an integer in [1, max_zones]
  subgoal: true         # the exact shortest path's next waypoint and its exit from that circle as inputs
  maps: 4096            # training maps: random_layout(first_seed + i, min_zones + i % (max_zones - min_zones + 1))
  first_seed: 1000000   # ... an integer >= 0 (held-out maps: seeds below 1000000 other than 500000)
  min_zones: 1          # ... an integer in [1, max_zones]
  keep: last            # policy.pt2: the networks at the end (last) or the kept policy on scenario's one map (best)
agent:
  hidden: [256, 256]
training:
  stages:               # one stage, a fixed budget of frames (the measured run: docs/anymap.md)
    - {name: explore, frames: 1048576, sigma_deg: 4.8, until_coverage: null}
  until_coverage: null  # one evaluation map does not say when every map is learnt: the budget ends the run
  plateau_evals: null
  max_minutes: 16       # a bound on a loaded machine (the budget took 14 min on 2 shared cores)
logging:
  mcap: false           # the any-map env logs no reward terms
evaluation:
  every_frames: 131072  # a periodic evaluation on the 31 x 31 grid every 256 collector batches
  grid: 51              # the final grid on scenario's map (benchmarks/anymap.py measures the held-out maps)
