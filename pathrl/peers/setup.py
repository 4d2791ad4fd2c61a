"""What both benchmarks of :mod:`pathrl.peers` set up the same way: the methods, the composed config of a run and
SB3 with pathrl's two learning rates (:mod:`pathrl.peers.benchmark` and :mod:`pathrl.peers.updates` use them)."""

from __future__ import annotations

from pathrl.errors import ConfigError

__all__ = ["METHODS", "LONG_STAGE", "bench_cfg", "two_learning_rates"]

METHODS = ("pathrl-ddpg", "pathrl-td3", "sb3-ddpg", "sb3-td3")
LONG_STAGE = 10**9  # frames of the last noise stage: no budget (the last checkpoint or until_coverage ends it)


# ----------------------------------------------------------------------------- config
def bench_cfg(method: str, seed: int, overrides=(), quick: bool = False):
    """The composed config of one benchmark run (agent from ``method``, mcap and the bar off)."""
    from omegaconf import OmegaConf

    from pathrl.config import compose

    if method not in METHODS:
        raise ConfigError(f"methods: {method!r} is not one of {', '.join(METHODS)}")
    agent = method.split("-", 1)[1]
    base = [f"agent={agent}", f"seed={seed}", "logging.mcap=false", "logging.progress=false"]
    if quick:
        base.append("debug=smoke")
    cfg = compose([*base, *overrides])
    stages = OmegaConf.to_container(cfg.training.stages, resolve=True)
    stages[-1]["frames"] = LONG_STAGE
    cfg.training.stages = stages
    cfg.training.until_coverage = None  # the minutes measure a learning curve: no early end at the run's target
    cfg.training.until_path_ratio = None  # nor a path condition on the stages' ends (the peers give no path ratio)
    cfg.training.plateau_evals = None  # nor a plateau
    return cfg


def two_learning_rates(base, actor_lr: float, critic_lr: float):
    """SB3's ``TD3`` or ``DDPG`` (``base``) with pathrl's two constant learning rates, ``agent.actor_lr`` for
    the actor's Adam and ``agent.critic_lr`` for the critic's (SB3 sets one ``learning_rate`` on both at each
    ``train`` call; this sets each its own instead)."""
    from stable_baselines3.common.utils import update_learning_rate

    class TwoRates(base):
        def _update_learning_rate(self, optimizers) -> None:
            self.logger.record("train/learning_rate", actor_lr)
            self.logger.record("train/critic_learning_rate", critic_lr)
            update_learning_rate(self.actor.optimizer, actor_lr)
            update_learning_rate(self.critic.optimizer, critic_lr)

    TwoRates.__name__ = TwoRates.__qualname__ = f"{base.__name__}TwoRates"
    return TwoRates
