# pathrl: train TD3 (DDPG's successor; agent=ddpg is the paper's DDPG) to plan paths around circular no-go zones.
#   python -m pathrl.train                          # the single-zone scenario, apf_delta reward
#   python -m pathrl.train reward=apf_static env.smart_heading=false
#   python -m pathrl.train -m seed=0,1,2            # several seeds
#   python -m pathrl.train -m hydra/sweeper=optuna  # tune w1, w2, w3 (search/optuna.yaml)
# Each group below is a directory of pathrl/conf/; a file of the same group in your own config directory
# ($PATHRL_CONFIG_DIR, else ./conf) is found first, e.g. ./conf/scenario/my_map.yaml for scenario=my_map.
# The defaults list, in override order (later entries override earlier ones):
defaults:
  - _self_
  - scenario: single        # the world: zones, goal, start square        (scenario/: single | triple)
  - reward: apf_delta       # the APF reward, its weights and covariances (reward/: apf_delta | apf_static | apf_multi)
  - env: default            # vehicle and batched env                     (env/)
  - agent: td3              # networks, loss, optimisers                  (agent/: td3 | ddpg, the paper's)
  - training: default       # the two stages, budgets in frames           (training/)
  - evaluation: default     # the feasible-set grid                       (evaluation/)
  - logging: default        # CSV metrics, MCAP episodes, progress bar    (logging/)
  - experiment: null        # an overlay of experiment/, e.g. experiment=paper_reward; null: none
  - debug: null             # debug=smoke shrinks any run to under a minute; null: none
  - optional search: ${hydra/sweeper}   # the search space of a sweeper (search/optuna.yaml)

seed: 0                     # the run's random seed (networks, noise, starts): an integer in [0, 2**63)
threads: 1                  # torch's CPU threads, an integer >= 1 (1: the fastest for these small MLPs on 2 cores)
resume: null                # a run directory: continue it from its checkpoints/last.pt; null: a new run
device: auto                # where the env, networks, buffer and evaluation run: auto (CUDA when available) | cpu |
                            # cuda | cuda:<index>

hydra:
  output_subdir: ${pathrl_output_subdir:${resume}}   # .hydra; on resume none (the run keeps its own)
  run:
    dir: ${pathrl_run_dir:${resume},logs/runs/${now:%Y-%m-%d_%H-%M-%S}_${scenario.name}_${reward.name}_s${seed}}
  sweep:
    dir: logs/multiruns/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
