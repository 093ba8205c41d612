"""The one narrow interface between an ExoArm env and whatever runs its substeps (the Python path in
``ExoArmEnv._substep`` or the compiled loop of ``exo_gym.compiled``): a frozen ``StepConfig`` both read, and a
``SubstepRecord`` both write. Neither path reads the other's private state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

BAD_WARNINGS = (
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
    int(mujoco.mjtWarning.mjWARN_BADQACC),
)
BAD_WARNING_NAMES = ("BADQPOS", "BADQVEL", "BADQACC")


@dataclass(frozen=True)
class StepConfig:
    """What a step needs to know of the env, fixed at construction.

    ``site``/``site_body``: the handle site and its body; ``frame_skip`` substeps of ``dt`` s per step;
    ``max_joint_velocity`` (rad/s) above which a substep counts as diverged; ``n_episode_substeps``: the
    truncation point; ``reward_weights``: term name → weight (``exo_gym.reward.REWARD_TERMS``);
    ``success_pos_threshold`` (m) and ``success_ori_threshold`` (rad) for ``is_success``.
    """

    n: int
    site: int
    site_body: int
    frame_skip: int
    dt: float
    max_joint_velocity: float
    n_episode_substeps: int
    reward_weights: dict[str, float] = field(hash=False)
    success_pos_threshold: float
    success_ori_threshold: float


@dataclass
class SubstepRecord:
    """What the last substeps did, written by both paths: ``nsub`` (substeps since reset), the last substep's
    ``low_level_torque``, total ``torque`` (clipped), ``saturated`` joints and the person's ``human_wrench``
    ([f; n] at the handle, world), ``saturated_substeps`` of the last step, ``failure`` (why the episode ended
    unstable, "" while it runs) and ``diverged``. A strapped wearer (``n_couplings`` > 0) adds ``interaction``, the
    last substep's wrench of every coupling on the exo (n_couplings, 6), and ``interaction_sq``, the sum of its
    squares over the ``interaction_substeps`` substeps of the step, ``interaction_peak`` the largest force
    magnitude of every coupling over them. ``energy`` (J): the exo's mechanical energy over the step's substeps,
    Σ |τᵀq̇| dt with the substep's total (clipped) torque and the joint speeds at its start (what the actuators put
    in or take out; the metrics' ``energy_j``)."""

    n: int
    nsub: int = 0
    saturated_substeps: int = 0
    failure: str = ""
    diverged: bool = False
    low_level_torque: np.ndarray = field(init=False)
    torque: np.ndarray = field(init=False)
    saturated: np.ndarray = field(init=False)
    human_wrench: np.ndarray = field(init=False)
    n_couplings: int = 0
    interaction: np.ndarray = field(init=False)
    interaction_sq: np.ndarray = field(init=False)
    interaction_peak: np.ndarray = field(init=False)
    interaction_substeps: int = 0
    energy: float = 0.0

    def __post_init__(self) -> None:
        self.low_level_torque = np.zeros(self.n)
        self.torque = np.zeros(self.n)
        self.saturated = np.zeros(self.n, dtype=bool)
        self.human_wrench = np.zeros(6)
        self.interaction = np.zeros((self.n_couplings, 6))
        self.interaction_sq = np.zeros((self.n_couplings, 6))
        self.interaction_peak = np.zeros(self.n_couplings)

    def start_step(self) -> None:
        """Clear what is counted over one env step's substeps."""
        self.saturated_substeps = 0
        self.interaction_sq = np.zeros((self.n_couplings, 6))
        self.interaction_peak = np.zeros(self.n_couplings)
        self.interaction_substeps = 0
        self.energy = 0.0


def state_failure(data: mujoco.MjData, max_joint_velocity: float) -> str:
    """ "" while the state is finite and every joint speed is at most ``max_joint_velocity``, else what is wrong."""
    # A sum is NaN/inf iff some entry is (inf - inf = NaN); one reduction per array is cheap.
    total = float(data.qpos.sum()) + float(data.qacc.sum())
    vmax = float(np.abs(data.qvel).max())
    if math.isfinite(total) and math.isfinite(vmax) and vmax <= max_joint_velocity:
        return ""
    for name, arr in (("qpos", data.qpos), ("qvel", data.qvel), ("qacc", data.qacc)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            return f"simulation diverged: non-finite {name} at joints {(bad + 1).tolist()}"
    j = int(np.argmax(np.abs(data.qvel)))
    return (
        f"simulation diverged: joint {j + 1} speed {data.qvel[j]:.3g} rad/s exceeds max_joint_velocity "
        f"{max_joint_velocity:g}"
    )


def warning_failure(before: tuple[int, ...], after: tuple[int, ...]) -> str:
    """The failure message of MuJoCo's BADQPOS/BADQVEL/BADQACC counts growing from ``before`` to ``after``."""
    names = [nm for nm, a, b in zip(BAD_WARNING_NAMES, after, before, strict=True) if a != b]
    return f"simulation diverged: MuJoCo warning {', '.join(names)}"
