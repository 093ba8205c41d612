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


def test_vdc_nal_fc_is_vdc_nal_plus_the_identified_friction_of_its_exo() -> None:
    """The controller name builds VDC-NAL with the feed-forward: on v2 of the drives' nominal friction (the middle
    of a randomised range), on v1 of the model's own frictionloss and damping; its gains are VDC-NAL's."""
    from exo_gym.control import controller_gains

    assert controller_gains("vdc-nal-fc") == controller_gains("vdc-nal")
    v2 = gym.make("ExoArmResidual-v2", controller="vdc-nal-fc", hardware_options={"coulomb_nm": (1.0, 3.0)})
    fc = v2.unwrapped.controller
    assert isinstance(fc, FrictionCompensated)
    nominal = HardwareConfig().nominal(7)
    np.testing.assert_array_equal(fc.friction.coulomb, nominal.coulomb)  # 2.0 = the range's middle
    np.testing.assert_array_equal(fc.friction.viscous, nominal.viscous)
    assert fc.friction.coulomb[0] == 2.0 and fc.friction.coulomb[6] == pytest.approx(0.4)
    v1 = gym.make("ExoArmResidual-v1", controller="vdc-nal-fc").unwrapped
    np.testing.assert_array_equal(v1.controller.friction.coulomb, v1.model.dof_frictionloss[:7])
    np.testing.assert_array_equal(v1.controller.friction.viscous, v1.model.dof_damping[:7])
    with pytest.raises(ValueError, match="takes no friction model"):
        make_controller("vdc-nal", v1.controller_model, friction=fc.friction)


def test_the_feed_forward_is_reset_with_the_controller() -> None:
    env = gym.make("ExoArmResidual-v2", controller="vdc-nal-fc").unwrapped
    env.reset(seed=0)
    for _ in range(20):
        env.step(np.zeros(7, np.float32))
    assert np.max(np.abs(env.controller.feed_forward)) > 0.0
    env.reset(seed=1)
    np.testing.assert_array_equal(env.controller.feed_forward, 0.0)
