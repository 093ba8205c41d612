"""The classical answer to the v2 drives' friction (issue 28): VDC-NAL at the paper's gains with the feed-forward of
the identified friction model tracks better than without it, on the same episodes."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import exo_gym  # noqa: F401
from controllers.friction import FrictionCompensated, FrictionModel
from exo_gym.control import ControllerAdapter, make_controller
from exo_gym.drives.hardware import HardwareConfig


def _pos_rmse_mm(env, seed: int) -> float:
    env.reset(seed=seed)
    errors = []
    while True:
        _, _, term, trunc, info = env.step(np.zeros(7, np.float32))
        errors.append(info["pos_error"])
        if term or trunc:
            assert not term, info.get("failure")
            return float(np.sqrt(np.mean(np.square(errors))) * 1e3)


def test_the_feed_forward_is_its_formula_and_counts_in_the_clip() -> None:
    f = FrictionModel(np.array([2.0, 0.5]), np.array([1.0, 0.2]), epsilon=0.01)
    np.testing.assert_allclose(f.torque(np.array([0.5, -0.001])), [2 * np.tanh(50) + 0.5, -0.5 * np.tanh(0.1) - 2e-4])
    with pytest.raises(ValueError):
        FrictionModel(np.array([-1.0]), np.array([0.0]))


def test_friction_compensation_lowers_the_tracking_error_on_the_v2_drives() -> None:
    """Seeds 0–2, 3 s: the same person, task and drives; the compensated controller's position RMSE is lower on
    every episode (measured: see the assertion's message)."""
    probe = gym.make("ExoArm-v2").unwrapped  # the exo alone, as the controllers see it
    p = HardwareConfig().draw(np.random.default_rng(0), 7)  # the nominal values: what the bench identified
    plain, compensated = [], []
    for label, out in (("plain", plain), ("fc", compensated)):
        ctl = make_controller("vdc-nal", probe.controller_model, spec=probe.arm)
        if label == "fc":
            ctl = FrictionCompensated(ctl, FrictionModel(p.coulomb, p.viscous))
        env = gym.make(
            "ExoArm-v2", episode_duration=3.0, residual_scale=0.1, low_level_controller=ControllerAdapter(ctl)
        ).unwrapped
        out += [_pos_rmse_mm(env, seed) for seed in range(3)]
        env.close()
    probe.close()
    assert all(c < q for c, q in zip(compensated, plain, strict=True)), (plain, compensated)
