"""exo_gym: a Gymnasium/MuJoCo environment of an upper-limb exoskeleton (the bundled 7-DoF one, or any serial arm
from an MJCF) worn by a simulated human."""

from gymnasium.envs.registration import register, registry

from exo_gym.envs.exo_arm_v0 import ExoArmEnv
from exo_gym.low_level import LowLevelController
from exo_gym.model import EXO_ARM_5DOF_XML, EXO_ARM_XML, RRR_XML, ArmSpec, arm_info, load_model
from exo_gym.observation import OBS_LAYOUT, OBSERVATION_STRUCTURE, ObservationLayout

# The envs truncate themselves after ``episode_duration`` (10 s) of simulated time, whatever frame_skip and
# timestep are: the one source of the episode length, so no max_episode_steps here.
if "ExoArm-v0" not in registry:
    register(id="ExoArm-v0", entry_point="exo_gym.envs.exo_arm_v0:ExoArmEnv")
if "ExoArmResidual-v0" not in registry:
    register(id="ExoArmResidual-v0", entry_point="exo_gym.envs.exo_arm_residual_v0:ExoArmResidualEnv")
# v1: the same envs with the strapped wearer (the person's arm as its own chain, coupled at two cuffs and the
# handle; exo_gym.strapped). The dynamics differ from v0, so a new version (Gymnasium's convention).
if "ExoArm-v1" not in registry:
    register(id="ExoArm-v1", entry_point="exo_gym.envs.exo_arm_v0:ExoArmEnv", kwargs={"wearer": "strapped"})
if "ExoArmResidual-v1" not in registry:
    register(
        id="ExoArmResidual-v1",
        entry_point="exo_gym.envs.exo_arm_residual_v0:ExoArmResidualEnv",
        kwargs={"wearer": "strapped"},
    )

# v2: the v1 envs on the exo as it is built: drives (delay, torque-loop bandwidth, Stribeck friction, optional
# backlash) and encoders (quantised angles, filtered velocity) calibrated to the paper's hardware (exo_gym.drives)
if "ExoArm-v2" not in registry:
    register(
        id="ExoArm-v2",
        entry_point="exo_gym.envs.exo_arm_v0:ExoArmEnv",
        kwargs={"wearer": "strapped", "hardware": "exoarm-v2"},
    )
if "ExoArmResidual-v2" not in registry:
    register(
        id="ExoArmResidual-v2",
        entry_point="exo_gym.envs.exo_arm_residual_v0:ExoArmResidualEnv",
        kwargs={"wearer": "strapped", "hardware": "exoarm-v2"},
    )

__all__ = [
    "EXO_ARM_5DOF_XML",
    "EXO_ARM_XML",
    "ArmSpec",
    "OBSERVATION_STRUCTURE",
    "OBS_LAYOUT",
    "RRR_XML",
    "ExoArmEnv",
    "LowLevelController",
    "ObservationLayout",
    "arm_info",
    "load_model",
]
