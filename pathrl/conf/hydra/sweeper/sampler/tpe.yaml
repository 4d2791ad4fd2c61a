# The default sampler of hydra/sweeper/optuna.yaml: TPE, seeded in search/optuna.yaml.
# It takes the place of hydra-optuna-sweeper's `tpe` config to model the weights jointly
# and to keep parallel trials apart; hydra/sweeper/sampler=gp or cmaes select the others.
_target_: optuna.samplers.TPESampler
seed: null                  # search/optuna.yaml: hydra.sweeper.sampler.seed
n_startup_trials: 10        # random trials before TPE models the results
n_ei_candidates: 24         # candidates drawn per trial, the one of the best expected improvement run, an integer >= 1
multivariate: true          # one joint model of w1, w2, w3 (their ratios matter, not each alone)
group: false                # with multivariate: model the groups of parameters sampled together apart: true | false
constant_liar: true         # running trials count as bad guesses: parallel trials do not pile onto one point
