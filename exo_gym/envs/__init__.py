"""One module per environment."""

from exo_gym.envs.exo_arm_v0 import ExoArmEnv

__all__ = ["ExoArmEnv"]
