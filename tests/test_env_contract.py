"""Gymnasium's step contract on every wearer, and one checker for every range option (issue 30, items 4–5)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import exo_gym  # noqa: F401

WEARERS = {
    "payload": ("ExoArm-v0", {}),
    "strapped": ("ExoArm-v1", {}),
    "myoarm": ("ExoArm-v1", {"human_options": {"wearer": "myoarm"}}),
    "residual-strapped": ("ExoArmResidual-v1", {}),
}


def _make(name: str, **kw):
    env_id, base = WEARERS[name]
    if name == "myoarm":
        pytest.importorskip("myo_sim", reason="the muscled wearer needs the [myo] extra")
    return gym.make(env_id, **{**base, **kw}).unwrapped


@pytest.mark.parametrize("name", sorted(WEARERS))
def test_step_before_reset_and_after_the_end_is_resetneeded_on_every_wearer(name: str) -> None:
    """The issue's cases: a step before any reset, and after truncated=True (episode_duration=0.03: 3 steps; the
    4th raised IndexError on the strapped wearer, kept stepping on the muscled one) are Gymnasium's ResetNeeded,
    the state untouched; a reset starts over."""
    env = _make(name, episode_duration=0.03)
    a = np.zeros(env.action_space.shape, np.float32)
    with pytest.raises(gym.error.ResetNeeded, match=r"before reset\(\)"):
        env.step(a)
    env.reset(seed=0)
    for k in range(3):
        _, _, term, trunc, _ = env.step(a)
        assert not term and trunc == (k == 2), (k, term, trunc)
    qpos, t = env.data.qpos.copy(), env.time
    with pytest.raises(gym.error.ResetNeeded, match=r"after the episode ended \(truncated at t = 0.03 s\)"):
        env.step(a)
    np.testing.assert_array_equal(env.data.qpos, qpos)
    assert env.time == t
    env.reset(seed=1)
    assert not any(env.step(a)[2:4])
    env.close()


@pytest.mark.parametrize(
    "kw",
    [
        {"frame_skip": 50, "episode_duration": 0.01},
        {"frame_skip": 10**9},
        {"frame_skip": 11, "episode_duration": 0.01},
    ],
)
def test_frame_skip_longer_than_the_episode_is_refused_at_construction(kw: dict) -> None:
    with pytest.raises(ValueError, match=r"frame_skip \d+ is longer than the episode"):
        gym.make("ExoArm-v0", **kw)


def test_frame_skip_equal_to_the_episode_is_one_step() -> None:
    env = gym.make("ExoArm-v0", frame_skip=10, episode_duration=0.01).unwrapped
    env.reset(seed=0)
    assert env.step(np.zeros(7, np.float32))[3]  # truncated after its one step


@pytest.mark.parametrize("options", [{"seed": 3}, {"intent": "lead"}, [1, 2], "x"])
def test_unknown_reset_options_are_refused(options) -> None:
    env = gym.make("ExoArm-v0").unwrapped
    with pytest.raises(ValueError, match="reset (takes no options|options must be a dict)"):
        env.reset(seed=0, options=options)
    env.reset(seed=0, options={})  # what SB3's VecEnvs pass
    env.reset(seed=0, options=None)


@pytest.mark.parametrize(
    ("env_id", "human_options", "name"),
    [
        ("ExoArm-v1", {"misalignment_mm": "05"}, "misalignment_mm"),  # was (0, 5) mm
        ("ExoArm-v1", {"misalignment_mm": (False, True)}, "misalignment_mm"),
        ("ExoArm-v1", {"gravity_support": (True, True)}, "gravity_support"),
        ("ExoArm-v1", {"misalignment_mm": ("0", "1")}, "misalignment_mm"),
        ("ExoArm-v1", {"misalignment_mm": (1 + 2j, 3.0)}, "misalignment_mm"),  # the real part was kept
        ("ExoArm-v1", {"misalignment_mm": (0.0, 5.0, 9.0)}, "misalignment_mm"),
        ("ExoArm-v1", {"misalignment_mm": (float("nan"), 5.0)}, "misalignment_mm"),
        ("ExoArm-v1", {"intent_options": {"lag_range": (False, True)}}, "lag_range"),
        ("ExoArm-v1", {"intent_options": {"lag_range": (1e300, 1e308)}}, "lag_range"),  # reset: OverflowError
        ("ExoArm-v0", {"lag_range": (1e300, 1e308)}, "lag_range"),
        ("ExoArm-v0", {"stiffness_range": "12"}, "stiffness_range"),
        ("ExoArm-v0", {"intent": "lead", "intent_options": {"lead_range": (0.1, 20.0)}}, "lead_range"),
        ("ExoArm-v0", {"body_mass_range": (np.bool_(True), 80.0)}, "body_mass_range"),
    ],
)
def test_every_range_option_is_checked_alike(env_id: str, human_options: dict, name: str) -> None:
    """One checker (exo_gym.options.check_range) for the top-level options and every nested range: two real
    numbers (no str, bool or complex), finite, ordered, within the stated bounds; the error names the option."""
    with pytest.raises(ValueError, match=rf"{name} must be \(lo, hi\), two real numbers"):
        gym.make(env_id, human_options=human_options)


def test_valid_ranges_of_every_form_are_accepted() -> None:
    for r in ((0.0, 5.0), [0, 5], np.array([0.0, 5.0]), (np.float32(1.0), np.int64(4))):
        env = gym.make("ExoArm-v1", human_options={"misalignment_mm": r}).unwrapped
        env.reset(seed=0)
        env.close()
