"""exo_gym: a Gymnasium/MuJoCo environment of a 7-DoF upper-limb exoskeleton worn by a simulated human."""

from gymnasium.envs.registration import register, registry

from exo_gym.envs.exo_arm_v0 import ExoArmEnv
from exo_gym.low_level import LowLevelController
from exo_gym.model import EXO_ARM_XML, RRR_XML, arm_info, load_model
from exo_gym.observation import OBS_LAYOUT, OBSERVATION_STRUCTURE, ObservationLayout

# 10 s episodes at the default 100 Hz agent rate (frame_skip=10, timestep=0.001).
if "ExoArm-v0" not in registry:
    register(id="ExoArm-v0", entry_point="exo_gym.envs.exo_arm_v0:ExoArmEnv", max_episode_steps=1000)
if "ExoArmResidual-v0" not in registry:
    register(
        id="ExoArmResidual-v0",
        entry_point="exo_gym.envs.exo_arm_residual_v0:ExoArmResidualEnv",
        max_episode_steps=1000,
    )

__all__ = [
    "EXO_ARM_XML",
    "OBSERVATION_STRUCTURE",
    "OBS_LAYOUT",
    "RRR_XML",
    "ExoArmEnv",
    "LowLevelController",
    "ObservationLayout",
    "arm_info",
    "load_model",
]
