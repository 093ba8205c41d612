"""The wearer leads (exo-gym issue 29): transparency and assistance tasks in which the person moves on their own and
the exo must follow or help, each scored against the same person's free arm (docs/leading.md).

Modules: ``min_jerk`` (the hand path), ``movements`` (the reaches and ADL sequences), ``arm_alone`` (the person's
arm without the exo), ``redundancy`` (their own joint path), ``person`` (their adaptive torque law and conditions),
``free_arm`` (the free arm), ``floor`` (the misalignment floor), ``wearer`` (``LeadingWearer``, ``wearer="leading"``),
``observation`` (the layout and the controllers' adapter), ``rewards`` (the terms), ``envs`` (the envs).

Importing this package registers the wearer and the ids ``ExoArmTransparency-v1``/``-v2`` and
``ExoArmAssistance-v1``/``-v2``."""

from gymnasium.envs.registration import register, registry

from exo_gym.leading.envs import LEADING_EPISODE_STEPS, ExoArmLeadingEnv
from exo_gym.leading.wearer import LeadingWearer
from exo_gym.wearers import register_wearer

register_wearer("leading", LeadingWearer)

LEADING_ENV_IDS: dict[str, dict[str, str]] = {
    "ExoArmTransparency-v1": {"task": "transparency"},
    "ExoArmTransparency-v2": {"task": "transparency", "hardware": "exoarm-v2"},
    "ExoArmAssistance-v1": {"task": "assistance"},
    "ExoArmAssistance-v2": {"task": "assistance", "hardware": "exoarm-v2"},
}
"""The leading ids and their arguments (v1: the ideal exo; v2: the drives and encoders as built)."""

for _id, _kwargs in LEADING_ENV_IDS.items():
    if _id not in registry:
        register(
            id=_id,
            entry_point="exo_gym.leading.envs:ExoArmLeadingEnv",
            kwargs=dict(_kwargs),
            max_episode_steps=LEADING_EPISODE_STEPS,
        )

__all__ = ["LEADING_ENV_IDS", "ExoArmLeadingEnv", "LeadingWearer"]
