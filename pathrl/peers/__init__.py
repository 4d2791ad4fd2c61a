"""pathrl against the tools users would pick instead: Stable-Baselines3's DDPG and TD3 in pathrl's own world.

- :mod:`pathrl.peers.sb3_env`: pathrl's batched env as an SB3 ``VecEnv`` and SB3 network settings that match
  pathrl's (needs the ``bench`` extra: ``pip install -e .[bench]``);
- :mod:`pathrl.peers.benchmark`: ``python -m pathrl.bench peers``, the four methods under one config, one
  schedule and one model selection (:mod:`pathrl.schedule`), with wall-clock checkpoints and the tables.
"""
