# @package hydra.sweeper
params:
  reward.w1: tag(log, interval(500, 50000))
