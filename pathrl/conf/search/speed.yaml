# @package _global_
# The speed study (issue 15): which agent and training settings reach a full feasible set
# soonest. The objective is time_to_coverage (pathrl/sweep/objectives.py): the run's training
# time (metrics/scalars/time/elapsed_s.csv, evaluations included) when its final 101 x 101
# coverage is at least 99.5 %; a run that ends below is penalised (2 x its budget + the
# shortfall), so every miss ranks behind every hit. The path quality is a constraint: the
# median flown length over the exact optimum, over 201 random starts with a start it does not
# reach counted as an infinitely long path, at most 1.02 (median_path_ratio_all: over the
# successes alone, a policy that fails the hard starts met it; docs/results.md).
#   python -m pathrl.train -m hydra/sweeper=optuna search=speed hydra/launcher=joblib hydra.launcher.n_jobs=2
# Results: docs/results.md, "The speed study" (three studies: speed_td3_until's trial 17 is experiment=fast;
# speed_near's trial 38, with the three pinned settings below given as the default's on the command line
# (docs/sweeps.md), is the default's TD3 learning settings, collector, update ratio and stages).
# Every trial ends at training.until_coverage=99.5 on the coarse grid (the target's level).
hydra:
  sweep:
    dir: sweeps
  sweeper:
    direction: minimize
    objectives: [time_to_coverage]
    constraints: {median_path_ratio_all: 1.02}   # failures count as infinitely long: no gaming by failing hard starts
    n_trials: 40
    sampler:
      seed: 0
    params:
      agent.batch_size: choice(64, 128, 256, 512)
      agent.actor_lr: tag(log, interval(0.0001, 0.003))
      agent.critic_lr: tag(log, interval(0.0001, 0.01))
      agent.tau: tag(log, interval(0.001, 0.05))
      training.updates_per_batch: choice(8, 16, 32, 64, 128)
      training.frames_per_batch: choice(256, 512, 1024, 2048)
      env.num_envs: choice(16, 32, 64, 128)
      training.stages.0.sigma_deg: interval(1.0, 8.0)
      training.stages.1.sigma_deg: interval(0.5, 4.0)
      training.stages.0.until_coverage: interval(90.0, 100.0)
      training.stages.1.until_coverage: interval(99.0, 100.0)
      evaluation.every_frames: choice(8192, 16384, 32768)
      reward.shaping_gamma: choice(0.99, 1.0)   # 0.99: shaping (the default); 1.0: the paper's plain difference
      # the per-trial budget, the same for every trial: one minute of training (evaluations included)
      training.max_minutes: 1
      training.until_coverage: 99.5   # every trial ends at the target's level (the default waits for a full coarse grid)
      # no nearness inputs, no path rule, the shorter paths kept at equal coverage
      agent.near_scale: 0
      training.until_path_ratio: null
      evaluation.keep_best: coverage_then_steps
    enqueue:                # trial 0, the baseline: TD3 with 64 agents, 64 updates of batch 256 per 1024 frames,
                            # lr 1e-3, tau 0.005, the paper's two stages
      - agent.batch_size: 256
        agent.actor_lr: 0.001
        agent.critic_lr: 0.001
        agent.tau: 0.005
        training.updates_per_batch: 64
        training.frames_per_batch: 1024
        env.num_envs: 64
        training.stages.0.sigma_deg: 5.0
        training.stages.1.sigma_deg: 2.0
        training.stages.0.until_coverage: 98.0
        training.stages.1.until_coverage: 100.0
        evaluation.every_frames: 16384   # the default's
        reward.shaping_gamma: 0.99
