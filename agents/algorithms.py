"""The RL algorithm registry: one mapping from the names the CLI and YAML files use to SB3 classes.

A new algorithm is one line here (plus its hyperparameters in ``agents/hyperparams/<env>.yml``).
"""

from __future__ import annotations

from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm

ALGOS: dict[str, type[BaseAlgorithm]] = {"sac": SAC, "td3": TD3, "ppo": PPO}
"""Algorithm name → SB3 class (rl-baselines3-zoo's ``ALGOS``)."""
