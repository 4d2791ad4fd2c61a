# @package _global_
# One policy for the whole three-zone square (not in the paper): the default (TD3, inputs relative to the
# goal and the zones, the navigation potential, the stop at a full or plateaued coarse grid) on scenario=triple,
# random starts over the whole square [-500, 500]^2. The same as `scenario=triple`.
#   python -m pathrl.train experiment=triple_generalist
#   python -m pathrl.train -m experiment=triple_generalist seed=0,1,2
# Measured in docs/results.md ("Three zones and the passage"): from (400, 400) it flies through the passage.
defaults:
  - override /scenario: triple
