"""The wearer's metrics report what acts: the exo's mechanical energy is Σ|τᵀq̇|dt of the torque applied and the
speed it met (equal on both paths), the person's cap is reached when their strength or force bound is, and the
episode metrics (interaction force, jerk, power) follow from the recorded signals."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import exo_gym  # noqa: F401
from exo_gym.experiments.metrics import EpisodeLog
from exo_gym.experiments.rollout import make_env, run_episode


@pytest.mark.parametrize("env_id", ["ExoArmResidual-v1", "ExoArmResidual-v0"])
def test_energy_is_equal_on_both_paths(env_id: str) -> None:
    totals = []
    for compiled in (True, False):
        env = gym.make(env_id, compiled=compiled, episode_duration=0.5).unwrapped
        env.reset(seed=11)
        assert (env.compiled_reason == "") == compiled  # really the two paths
        rng = np.random.default_rng(3)
        e = [env.step(rng.uniform(-1, 1, 7))[4]["energy"] for _ in range(20)]
        totals.append(np.array(e))
    np.testing.assert_allclose(totals[0], totals[1], rtol=1e-9, atol=1e-12)
    assert np.all(totals[0] > 0.0)


def test_energy_at_one_substep_per_step_is_the_applied_torque_times_the_speed_it_met() -> None:
    env = gym.make("ExoArm-v1", frame_skip=1, episode_duration=0.1).unwrapped
    obs, _ = env.reset(seed=4)
    L = env.obs_layout
    rng = np.random.default_rng(0)
    for _ in range(30):
        qd = obs[L.qvel].copy()
        obs, _, _, _, info = env.step(rng.uniform(-0.5, 0.5, 7))
        expected = abs(float(info["torque"] @ qd)) * env.model.opt.timestep
        assert info["energy"] == pytest.approx(expected, rel=1e-12, abs=1e-15)


def test_a_person_weaker_than_their_own_arm_is_at_their_cap() -> None:
    weak = gym.make("ExoArm-v1", human_options={"strength_scale": (1e-3, 1e-3), "intent": "follow"}).unwrapped
    weak.reset(seed=2)
    caps = [weak.step(np.zeros(7))[4]["human_at_cap"] for _ in range(20)]
    assert all(caps)
    normal = gym.make("ExoArm-v1", human_options={"intent": "relaxed"}).unwrapped
    normal.reset(seed=2)
    assert not any(normal.step(np.zeros(7))[4]["human_at_cap"] for _ in range(20))


def test_the_payload_wearer_is_at_their_cap_when_the_force_bound_is_tiny() -> None:
    env = gym.make("ExoArm-v0", human_options={"max_force": 1e-3, "max_torque": 1e-4}).unwrapped
    env.reset(seed=2)
    caps = [env.step(np.zeros(7))[4]["human_at_cap"] for _ in range(10)]
    assert all(caps)


def test_episode_metrics_follow_from_the_recorded_signals() -> None:
    env, ctrl = make_env("vdc-nal", episode_duration=0.6)
    zero = np.zeros(7)
    log = run_episode(env, lambda o: zero, 3, min_eig=lambda: ctrl.min_eig_L)
    m = log.metrics()
    assert m["energy_j"] == pytest.approx(float(np.sum(log.energy)))
    assert m["mech_power_w"] == pytest.approx(m["energy_j"] / 0.6, rel=1e-9)
    ms = log.interaction_ms[:, :, :3].sum(axis=(1, 2))
    assert m["rms_interaction_force"] == pytest.approx(float(np.sqrt(ms.mean())))
    per = [m[f"rms_force_{c}"] ** 2 for c in log.couplings]  # all couplings together: their squares add
    assert m["rms_interaction_force"] ** 2 == pytest.approx(sum(per), rel=1e-12)
    assert m["peak_interaction_force"] == pytest.approx(max(m[f"peak_force_{c}"] for c in log.couplings))
    assert 0.0 <= m["human_at_cap"] <= 1.0


def test_jerk_of_a_cubic_path_is_its_constant_third_derivative() -> None:
    T, h = 50, 0.01
    t = h * np.arange(1, T + 1)
    p = np.stack([2.0 * t**3, -0.5 * t**3, 0.1 * t], axis=1)  # d³p/dt³ = (12, −3, 0)
    z = np.zeros(T)
    log = EpisodeLog(
        seed=0,
        t=t,
        step_time=z,
        pos_error=z,
        ori_error=z,
        pos_error_xyz=np.zeros((T, 3)),
        desired_pos=p,
        actual_pos=p,
        torque=np.zeros((T, 7)),
        human_wrench=np.zeros((T, 6)),
        min_eig_L=z,
        energy=np.full(T, 0.5),
    )
    m = log.metrics()
    assert m["rms_jerk"] == pytest.approx(np.hypot(12.0, 3.0), rel=1e-6)
    assert m["energy_j"] == pytest.approx(25.0)
    assert m["mech_power_w"] == pytest.approx(50.0)
    assert np.isnan(m["human_at_cap"])  # not reported by this log
