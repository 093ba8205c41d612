"""The leading envs (exo_gym.leading): ids, the observation (no target, no intent), the reward terms, the leading
controllers behind ``controller=``, and the free arm reproducing the person's intent."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import exo_gym  # noqa: F401
import exo_gym.leading  # noqa: F401  (registers the ids; exo_gym imports it too once wired in)
from exo_gym.leading import LEADING_ENV_IDS
from exo_gym.leading.rewards import TASK_TERMS

SHORT = {"human_options": {"n_movements": 2}, "episode_duration": 2.0}


def make(env_id: str = "ExoArmTransparency-v1", **kwargs: object) -> Any:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # gymnasium: "-v1 is out of date" (v2 exists)
        return gym.make(env_id, **{**SHORT, **kwargs}).unwrapped  # type: ignore[arg-type]


@pytest.mark.parametrize("env_id", list(LEADING_ENV_IDS))
def test_ids_and_observation_hold_no_target_and_no_intent(env_id: str) -> None:
    """Every id makes an env whose observation is exactly [q, q̇, the sensor reading of every coupling's wrench in
    its exo site's frame]: 2n + 18 = 32 numbers, nothing else (no target, no intent), at reset and after steps."""
    env = make(env_id)
    n, nc = env.n_joints, len(env.coupling_names)
    assert env.observation_space.shape == (2 * n + 6 * nc,) == (32,)
    assert env.observation_structure == {"qpos": n, "qvel": n, "interaction": 6 * nc}
    obs, _ = env.reset(seed=1)
    for _ in range(3):
        q, qd = env.exo_hardware.joints(env.data)
        w = env.wearer.interaction(env.record)
        R = [env.data.site_xmat[s].reshape(3, 3) for s in env.coupling_sites]
        want = np.concatenate([q, qd, *[np.concatenate([r.T @ f[:3], r.T @ f[3:]]) for r, f in zip(R, w, strict=True)]])
        np.testing.assert_array_equal(obs, want)
        obs, *_ = env.step(np.zeros(n))
    assert np.any(obs[2 * n :] != 0.0)  # the couplings carry load once the person moves


def test_observation_does_not_depend_on_the_persons_plan() -> None:
    """Two persons identical but for where they will go (other targets): the same observation at reset (the exo is
    not told the plan), different ones once they move."""
    a = make(human_options={"n_movements": 2, "movements": ["front"]})
    b = make(human_options={"n_movements": 2, "movements": ["shelf"]})
    oa, _ = a.reset(seed=4)
    ob, _ = b.reset(seed=4)
    np.testing.assert_array_equal(oa, ob)
    for _ in range(int(a.wearer.plan.starts[0] / a.dt) + 40):
        oa, *_ = a.step(np.zeros(7))
        ob, *_ = b.step(np.zeros(7))
    assert np.abs(oa[:7] - ob[:7]).max() > 0.01


@pytest.mark.parametrize("task", list(TASK_TERMS))
def test_reward_terms_in_info_and_their_sum(task: str) -> None:
    """Every declared term is in info as reward_<name>, the reward is their sum, and the transparency terms are
    what they say: (force − floor)/10 N and the hand's deviation from the free arm / 10 mm."""
    env = make(f"ExoArm{task.capitalize()}-v1")
    env.reset(seed=2)
    for _ in range(20):
        _, r, *_, info = env.step(np.zeros(7))
        terms = [info[f"reward_{t.name}"] for t in TASK_TERMS[task]]
        assert r == pytest.approx(sum(terms), abs=1e-12)
        s = info["leading"]
        if task == "transparency":
            assert terms[0] == pytest.approx(-(s["force"] - s["floor_force"]) / 10.0)
            assert terms[1] == pytest.approx(-s["hand_deviation"] / 0.01)
        else:
            assert terms[0] == pytest.approx(-abs(s["effort"] - 0.5 * s["free_effort"]))


def test_leading_controllers_run_behind_the_adapter() -> None:
    """controller=<name> builds controllers.leading's controller on the env's coupling chains and runs it at every
    substep (zero action = the controller alone): the zero-torque one commands 0, gravity-friction the exo's own
    nominal gravity at rest."""
    pytest.importorskip("controllers.leading")
    from controllers.leading import LEADING_CONTROLLERS

    for name in LEADING_CONTROLLERS:
        env = make(controller=name)
        env.reset(seed=0)
        for _ in range(3):
            _, _, term, _, info = env.step(np.zeros(7))
            assert not term, info.get("failure")
        if name == "zero-torque":
            assert np.all(info["low_level_torque"] == 0.0)
    env = make(controller="gravity-friction")
    env.reset(seed=0)
    tau = env.controller.exo_gravity(env.data.qpos[:7])
    assert np.linalg.norm(tau) > 1.0  # the exo's links weigh on its joints
    env = make(controller="zero-torque")  # the action is a residual of 0.1 × the torque limits
    env.reset(seed=0)
    a = np.linspace(-1.0, 1.0, 7)
    _, _, _, _, info = env.step(a)
    np.testing.assert_allclose(info["torque"], a * 0.1 * env.torque_limits)


def test_the_python_path_says_why() -> None:
    """The leading wearer has no compiled twin: with compiled=True the env says so and runs on the Python path."""
    from exo_gym.leading.wearer import LEADING_PYTHON_ONLY

    env = make(compiled=True)
    env.reset(seed=0)
    env.step(np.zeros(7))
    assert env.wearer.compiled_tables() is None
    assert env.compiled_reason == LEADING_PYTHON_ONLY


def test_free_arm_reproduces_the_intent() -> None:
    """The free arm (the person alone, their adaptive torque law) follows their intended joint path q_int within a
    few degrees. Measured over seeds 0–3 (3 s episodes): max |q_free − q_int| per joint 1.05, 0.59, 0.46, 0.97,
    0.88, 0.95, 0.50° (the share ŝ drifts just below 1, toward ηc/(ηc + γ), so feedback carries the rest, and the
    tremor and noise act), and the hand 5.0–8.8 mm from the target at the end of each completed movement's pause.
    Asserted: < 2°, < 15 mm."""
    worst = np.zeros(7)
    checked = 0
    for seed in range(4):
        env = make(episode_duration=3.0, human_options={"n_movements": 2, "floor": False})
        env.reset(seed=seed)
        w = env.wearer
        worst = np.maximum(worst, np.degrees(np.abs(w.free.q[:-1] - w.q_int).max(axis=0)))
        for i, x in enumerate(w.plan.hand_targets):
            t_end = min(w.plan.starts[i + 1] if i + 1 < len(w.plan.starts) else 3.0, 3.0)
            if w.plan.starts[i] + w.plan.durations[i] + 0.2 > t_end:
                continue  # still moving when the episode ends
            k = int(t_end / w.dt) - 1
            assert np.linalg.norm(w.free.hand[k] - x) < 0.015
            checked += 1
    assert checked >= 4
    assert np.all(worst < 2.0), f"max deviation per joint (deg): {worst.round(2)}"


@pytest.mark.parametrize(
    "kwargs",
    [
        {"human_options": {"wearer": "myoarm"}},
        {"wearer": "strapped"},
        {"task": "tracking"},
        {"residual_scale": 0.1},
        {"human_options": {"bogus": 1}},
        {"human_options": {"condition": "tired"}},
        {"human_options": {"movements": ["moon"]}},
        {"assistance_level": 1.5},
    ],
)
def test_bad_options_are_value_errors(kwargs: dict[str, Any]) -> None:
    with pytest.raises(ValueError):
        make(**kwargs)
