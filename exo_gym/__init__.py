"""exo_gym: a Gymnasium/MuJoCo environment of an upper-limb exoskeleton (the bundled 7-DoF one, or any serial arm
from an MJCF) worn by a simulated human."""

from gymnasium.envs.registration import register, registry

import exo_gym.leading  # noqa: F401  (registers the leading wearer and the ExoArmTransparency/Assistance ids)
import exo_gym.wearers.builtin  # noqa: F401  (registers the payload, strapped and myoarm wearers)
from exo_gym.envs.exo_arm import EPISODE_STEPS, ExoArmEnv
from exo_gym.low_level import LowLevelController
from exo_gym.model import EXO_ARM_5DOF_XML, EXO_ARM_XML, RRR_XML, ArmSpec, arm_info, load_model
from exo_gym.observation import OBS_LAYOUT, OBSERVATION_STRUCTURE, ObservationLayout
from exo_gym.wearers import WEARERS, Wearer, register_wearer

ENV_IDS: dict[str, dict[str, str]] = {
    "ExoArm-v0": {},
    "ExoArm-v1": {"wearer": "strapped"},  # the person's arm as its own chain, coupled at two cuffs and the handle
    "ExoArm-v2": {"wearer": "strapped", "hardware": "exoarm-v2"},  # v1 on the drives and encoders as built
}
"""The ids of ``ExoArmEnv`` and their arguments; each has an ``ExoArmResidual`` twin (VDC inside, the action a
residual). A new dynamics is a new version (Gymnasium's convention)."""

# The envs also truncate themselves after ``episode_duration`` of simulated time, whatever frame_skip and timestep
# are; max_episode_steps is what that gives at the defaults (10 s at 100 Hz).
for _id, _kwargs in ENV_IDS.items():
    for _name, _entry in (("ExoArm", "exo_arm:ExoArmEnv"), ("ExoArmResidual", "exo_arm_residual:ExoArmResidualEnv")):
        _full = _id.replace("ExoArm", _name)
        if _full not in registry:
            register(
                id=_full, entry_point=f"exo_gym.envs.{_entry}", kwargs=dict(_kwargs), max_episode_steps=EPISODE_STEPS
            )

__all__ = [
    "ENV_IDS",
    "EPISODE_STEPS",
    "EXO_ARM_5DOF_XML",
    "EXO_ARM_XML",
    "OBSERVATION_STRUCTURE",
    "OBS_LAYOUT",
    "RRR_XML",
    "WEARERS",
    "ArmSpec",
    "ExoArmEnv",
    "LowLevelController",
    "ObservationLayout",
    "Wearer",
    "arm_info",
    "load_model",
    "register_wearer",
]
