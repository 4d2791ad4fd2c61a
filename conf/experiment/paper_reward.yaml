# @package _global_
# The paper's rewards exactly as printed: no terminal terms, no scaling.
#   python -m pathrl.train experiment=paper_reward
#   python -m pathrl.train experiment=paper_reward reward=apf_static env.smart_heading=false
reward:
  goal_bonus: 0
  collision_penalty: 0
  out_of_bounds_penalty: 0
  timeout_penalty: 0
  scale: 1.0
