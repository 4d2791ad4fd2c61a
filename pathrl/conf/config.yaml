# pathrl: train TD3 (DDPG's successor; agent=ddpg is the paper's DDPG) to plan paths around circular no-go zones.
#   python -m pathrl.train                          # the single-zone scenario, apf_delta reward
#   python -m pathrl.train reward=apf_static env.smart_heading=false
#   python -m pathrl.train -m seed=0,1,2            # several seeds
#   python -m pathrl.train -m hydra/sweeper=optuna  # tune w1, w2, w3 (conf/search/optuna.yaml)
# The defaults list, in override order (later entries override earlier ones):
defaults:
  - _self_
  - scenario: single        # the world: zones, goal, start square      (conf/scenario)
  - reward: apf_delta       # the APF reward, its weights and covariances (conf/reward)
  - env: default            # vehicle and batched env                    (conf/env)
  - agent: td3              # networks, loss, optimisers (agent=ddpg: the paper's) (conf/agent)
  - training: default       # the paper's two stages, budgets in frames  (conf/training)
  - evaluation: default     # the feasible-set grid                      (conf/evaluation)
  - logging: default        # CSV metrics, MCAP episodes, progress bar   (conf/logging)
  - experiment: null        # an overlay of conf/experiment, e.g. experiment=paper_static
  - debug: null             # debug=smoke shrinks any run to under a minute
  - optional search: ${hydra/sweeper}   # the search space of a sweeper (conf/search/optuna.yaml)

seed: 0
threads: 1                  # torch threads; 1 is fastest for these small MLPs on a busy 2-core box
resume: null                # a run directory: continue it from checkpoints/last.pt
device: auto                # auto (CUDA when available) | cpu | cuda | cuda:<i>: env, networks, buffer, evaluation

hydra:
  output_subdir: ${pathrl_output_subdir:${resume}}   # .hydra, or nothing on resume (the run keeps its own)
  run:
    dir: ${pathrl_run_dir:${resume},logs/runs/${now:%Y-%m-%d_%H-%M-%S}_${scenario.name}_${reward.name}_s${seed}}
  sweep:
    dir: logs/multiruns/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
