"""ExoArmResidual-v0: zero residual = VDC-NAL alone, action scaling and clipping, bad actions, options."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import exo_gym  # noqa: F401
from exo_gym.control import ControllerPolicy

SHORT = {"episode_duration": 0.3}


@pytest.mark.parametrize("controller", ["vdc-nal", "vdc-nal-robust"])
def test_zero_residual_is_the_controller_alone(controller: str) -> None:
    """300 substeps: the residual env with a zero action and ExoArm-v0 driven at 1 kHz by the same controller as a
    policy (float64 actions) follow the same trajectory to round-off, human intent force included."""
    res = gym.make("ExoArmResidual-v0", controller=controller, **SHORT).unwrapped
    raw = gym.make("ExoArm-v0", frame_skip=1, max_episode_steps=10_000, **SHORT).unwrapped
    policy = ControllerPolicy.from_env(raw, controller, dtype=np.float64)
    obs_r, _ = res.reset(seed=3)
    obs_p, _ = raw.reset(seed=3)
    np.testing.assert_array_equal(obs_r, obs_p)
    zero = np.zeros(7, dtype=np.float32)
    for k in range(30):
        obs_r, _, term_r, trunc_r, info_r = res.step(zero)
        for j in range(10):
            action, _ = policy.predict(obs_p, episode_start=np.array([k == 0 and j == 0]))
            obs_p, _, term_p, trunc_p, info_p = raw.step(action)
        np.testing.assert_allclose(obs_r, obs_p, rtol=0, atol=1e-10)
        np.testing.assert_allclose(info_r["human_wrench"], info_p["human_wrench"], rtol=0, atol=1e-9)
        assert (term_r, trunc_r) == (term_p, trunc_p)
    assert trunc_r  # the short episode ended
    assert np.linalg.norm(info_r["human_wrench"][:3]) > 0.0  # the human was pushing


def test_residual_scaling_and_clipping() -> None:
    env = gym.make("ExoArmResidual-v0", residual_scale=0.2, **SHORT).unwrapped
    env.reset(seed=0)
    lim = env.torque_limits
    a = np.array([0.5, -0.5, 1.0, -1.0, 0.25, 3.0, -7.0], dtype=np.float32)  # the last two are out of range
    _, _, _, _, info = env.step(a)
    np.testing.assert_allclose(info["residual_torque"], np.clip(a, -1, 1) * 0.2 * lim, rtol=1e-6)
    np.testing.assert_allclose(info["torque"], np.clip(info["vdc_torque"] + info["residual_torque"], -lim, lim))
    assert info["min_eig_L"] > 0.0
    # a full-scale residual pushing the same way as the VDC torque saturates: the sum is clipped to the limits
    env = gym.make("ExoArmResidual-v0", residual_scale=1.0, **SHORT).unwrapped
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(7, dtype=np.float32))
    _, _, _, _, info = env.step(np.sign(info["vdc_torque"]).astype(np.float32))
    np.testing.assert_allclose(info["torque"], np.clip(info["vdc_torque"] + info["residual_torque"], -lim, lim))
    saturated = np.abs(info["vdc_torque"] + info["residual_torque"]) > lim
    assert saturated.any()
    np.testing.assert_allclose(np.abs(info["torque"][saturated]), lim[saturated])


def test_bad_actions_and_kwargs() -> None:
    env = gym.make("ExoArmResidual-v0", **SHORT)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"indices \[2\]"):
        env.step(np.array([0, 0, np.nan, 0, 0, 0, 0], dtype=np.float32))
    with pytest.raises(ValueError, match="residual_scale"):
        gym.make("ExoArmResidual-v0", residual_scale=0.0)
    with pytest.raises(ValueError, match="unknown controller .lqr.; choose one of"):
        gym.make("ExoArmResidual-v0", controller="lqr")
    with pytest.raises(ValueError, match="builds its own"):
        gym.make("ExoArmResidual-v0", low_level_controller=object())


def test_observe_vdc_torque_and_reset_restores_adaptation() -> None:
    env = gym.make("ExoArmResidual-v0", observe_vdc_torque=True, **SHORT).unwrapped
    obs, _ = env.reset(seed=1)
    assert obs.shape == (46,) and env.observation_space.shape == (46,)
    phi0 = env.controller.phi_hat.copy()
    for _ in range(10):
        obs, _, _, _, info = env.step(np.zeros(7, dtype=np.float32))
    np.testing.assert_allclose(obs[39:], info["vdc_torque"] / env.torque_limits)
    assert np.abs(env.controller.phi_hat - phi0).max() > 0.0  # adapted during the episode
    env.reset(seed=1)
    np.testing.assert_array_equal(env.controller.phi_hat, phi0)  # and reset with it
