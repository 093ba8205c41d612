"""The reward terms are declared once (``exo_gym.reward.REWARD_TERMS``): every term has its constructor weight,
is in ``info`` as ``reward_<name>``, equals −weight × its quantity on both paths, and the reward is their sum."""

from __future__ import annotations

import inspect
import math

import gymnasium as gym
import numpy as np
import pytest

import exo_gym  # noqa: F401
from exo_gym.envs.exo_arm_v0 import ExoArmEnv
from exo_gym.reward import REWARD_TERMS


def test_every_term_has_its_weight_kwarg_with_the_declared_default() -> None:
    params = inspect.signature(ExoArmEnv.__init__).parameters
    for term in REWARD_TERMS:
        assert term.weight_kwarg in params, term.name
        assert params[term.weight_kwarg].default == term.default_weight, term.name


@pytest.mark.parametrize("compiled", [False, True])
def test_terms_are_minus_weight_times_their_quantity_and_sum_to_the_reward(compiled: bool) -> None:
    weights = {
        "pos_error_weight": 3.0,
        "ori_error_weight": 0.7,
        "ctrl_cost_weight": 0.2,
        "interaction_force_weight": 0.4,
    }
    env = gym.make("ExoArm-v0", compiled=compiled, episode_duration=0.2, **weights).unwrapped
    env.reset(seed=5)
    rng = np.random.default_rng(0)
    for _ in range(5):
        a = rng.uniform(-1.5, 1.5, 7)  # partly outside [-1, 1]: the clipped action is penalised
        obs, reward, _, _, info = env.step(a)
        e = obs[env.obs_layout.pose_error]
        clipped = np.clip(a, -1, 1)
        assert info["reward_pos"] == pytest.approx(-3.0 * np.linalg.norm(e[:3]), rel=1e-14)
        assert info["reward_ori"] == pytest.approx(-0.7 * np.linalg.norm(e[3:]), rel=1e-14)
        assert info["reward_ctrl"] == pytest.approx(-0.2 * float(clipped @ clipped), rel=1e-14)
        f = info["human_wrench"][:3]  # v0: the person's force at the handle in the last substep, in (10 N)²
        assert info["reward_interaction"] == pytest.approx(-0.4 * float(f @ f) / 100.0, rel=1e-14)
        assert reward == pytest.approx(sum(info[f"reward_{t.name}"] for t in REWARD_TERMS), rel=1e-15)
        assert info["ori_error"] == pytest.approx(2 * math.asin(min(1.0, np.linalg.norm(e[3:]))), rel=1e-14)


def _strapped_steps(compiled: bool, weight: float, steps: int = 6) -> list[tuple[float, dict]]:
    env = gym.make("ExoArmResidual-v1", compiled=compiled, episode_duration=0.2, interaction_force_weight=weight)
    env.reset(seed=3)
    rng = np.random.default_rng(1)
    out = [env.step(rng.uniform(-1, 1, 7))[1:5:3] for _ in range(steps)]
    env.close()
    return out


@pytest.mark.parametrize("compiled", [False, True])
def test_interaction_term_is_the_mean_square_coupling_force_of_the_strapped_wearer(compiled: bool) -> None:
    """v1: reward_interaction = −w × Σ_c RMS_c(‖f_c‖)² / (10 N)² over the step's substeps, the forces of the two
    cuffs and the handle (moments left out), a real force (> 0); weight 0 (the default) leaves the reward as it was."""
    weighted, off = _strapped_steps(compiled, 0.3), _strapped_steps(compiled, 0.0)
    for (reward, info), (reward0, info0) in zip(weighted, off, strict=True):
        rms = info["interaction_rms"]
        assert set(rms) == {"upper_arm_cuff", "forearm_cuff", "handle"}
        mean_sq = sum(float(r[:3] @ r[:3]) for r in rms.values())
        assert mean_sq > 0.1  # N²: the person is strapped in and pushes
        assert info["reward_interaction"] == pytest.approx(-0.3 * mean_sq / 100.0, rel=1e-12)
        assert reward == pytest.approx(sum(info[f"reward_{t.name}"] for t in REWARD_TERMS), rel=1e-15)
        assert info0["reward_interaction"] == 0.0
        assert reward0 == info0["reward_pos"] + info0["reward_ori"] + info0["reward_ctrl"]
        assert reward - reward0 == pytest.approx(info["reward_interaction"], rel=1e-9)  # the same trajectory


def test_interaction_term_is_equal_on_both_paths() -> None:
    ref, fast = _strapped_steps(False, 0.3), _strapped_steps(True, 0.3)
    for (r_ref, i_ref), (r_fast, i_fast) in zip(ref, fast, strict=True):
        assert i_fast["reward_interaction"] == pytest.approx(i_ref["reward_interaction"], rel=1e-10)
        assert r_fast == pytest.approx(r_ref, rel=1e-10)


def test_interaction_weight_is_checked() -> None:
    with pytest.raises(ValueError, match="interaction_force_weight"):
        gym.make("ExoArm-v1", interaction_force_weight=-1.0)
