"""The bundled MJCF models and what the env and the controllers read from them."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

ASSETS_DIR = Path(__file__).resolve().parent / "assets"
EXO_ARM_XML = str(ASSETS_DIR / "exo_arm.xml")
RRR_XML = str(ASSETS_DIR / "rrr.xml")

#: Joint (and actuator) names of the exoskeleton, proximal to distal.
EXO_JOINT_NAMES: tuple[str, ...] = (
    "shoulder_flexion",
    "shoulder_abduction",
    "humeral_rotation",
    "elbow_flexion",
    "forearm_pronation",
    "wrist_flexion",
    "wrist_deviation",
)
#: The wearer's arm segments: payload body name -> exo link it is fixed to.
HUMAN_BODIES: dict[str, str] = {
    "human_upper_arm": "upper_arm_link",
    "human_forearm": "forearm_link",
    "human_hand": "handle_link",
}
HANDLE_SITE = "handle"


def resolve_xml(xml_file: str) -> str:
    """Absolute path of ``xml_file``; a bare file name is looked up in exo_gym/assets first."""
    p = Path(xml_file).expanduser()
    if not p.is_absolute() and not p.exists() and (ASSETS_DIR / p).exists():
        p = ASSETS_DIR / p
    if not p.exists():
        raise ValueError(f"xml_file {xml_file!r} does not exist (bundled models: {EXO_ARM_XML}, {RRR_XML})")
    return str(p.resolve())


def load_model(xml_file: str = EXO_ARM_XML) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(resolve_xml(xml_file))


@dataclass(frozen=True)
class ArmInfo:
    """Names and limits read from a model: joint names, actuator torque limits (N·m), the handle site id."""

    joint_names: tuple[str, ...]
    actuator_names: tuple[str, ...]
    torque_limits: np.ndarray
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    joint_range: np.ndarray
    site_id: int
    site_body_id: int


def arm_info(model: mujoco.MjModel, site: str = HANDLE_SITE) -> ArmInfo:
    """Read the arm's joints, symmetric torque limits (from actuator ctrlrange × gear) and the end-effector site."""
    joint_names = tuple(model.joint(j).name for j in range(model.njnt))
    actuator_names = tuple(model.actuator(a).name for a in range(model.nu))
    # the env writes joint torques straight into ctrl: actuator i must be a gear-1 motor on joint i
    for a in range(model.nu):
        trn, joint, gear = int(model.actuator_trntype[a]), int(model.actuator_trnid[a, 0]), model.actuator_gear[a]
        if trn != int(mujoco.mjtTrn.mjTRN_JOINT) or joint != a or gear[0] != 1.0 or np.any(gear[1:] != 0.0):
            raise ValueError(
                f"actuator {a} ({actuator_names[a]!r}) must be a joint motor with gear 1 on joint {a}; got "
                f"transmission {mujoco.mjtTrn(trn).name} on joint {joint} with gear {gear[0]:g}"
            )
        if not model.actuator_ctrllimited[a]:
            raise ValueError(f"actuator {a} ({actuator_names[a]!r}) needs a ctrlrange (the torque limit)")
    lo, hi = model.actuator_ctrlrange.T * model.actuator_gear[:, 0]
    if not np.allclose(-lo, hi):
        raise ValueError(f"actuator ctrlrange must be symmetric, got {model.actuator_ctrlrange}")
    site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    if site_id < 0:
        raise ValueError(f"model has no site named {site!r}")
    return ArmInfo(
        joint_names=joint_names,
        actuator_names=actuator_names,
        torque_limits=np.abs(hi).astype(float),
        qpos_adr=model.jnt_qposadr.copy(),
        dof_adr=model.jnt_dofadr.copy(),
        joint_range=model.jnt_range.copy(),
        site_id=int(site_id),
        site_body_id=int(model.site_bodyid[site_id]),
    )
