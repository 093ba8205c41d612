"""ControllerPolicy: SB3's evaluate_policy, batching, per-env state reset, and equality with the low-level layer."""

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

import exo_gym  # noqa: F401  (registers ExoArm-v0)
from exo_gym.control import ControllerAdapter, ControllerPolicy, make_controller
from exo_gym.envs.exo_arm_v0 import ExoArmEnv

N_STEPS = 150  # 0.15 s at 1 kHz


def _make(**kw):
    env = gym.make("ExoArm-v0", frame_skip=1, max_episode_steps=N_STEPS, episode_duration=N_STEPS * 1e-3, **kw)
    return Monitor(env)


def test_evaluate_policy_runs_and_beats_zero_torque():
    env = _make()
    policy = ControllerPolicy.from_env(env, "vdc-nal")
    rewards, lengths = evaluate_policy(policy, env, n_eval_episodes=2, deterministic=True, return_episode_rewards=True)
    assert lengths == [N_STEPS, N_STEPS]
    assert np.all(np.isfinite(rewards))

    class Zero:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.zeros((len(obs), 7), np.float32), state

    zero_rewards, _ = evaluate_policy(Zero(), env, n_eval_episodes=2, return_episode_rewards=True)
    # with zero torque the arm sags under gravity; the controller must track far better
    assert np.mean(rewards) > np.mean(zero_rewards) + 1.0
    env.close()


def test_batched_predict_equals_single_calls():
    venv = DummyVecEnv([lambda: _make(), lambda: _make()])
    venv.seed(3)
    base = venv.envs[0]
    batch = ControllerPolicy.from_env(base, "vdc-nal")
    singles = [ControllerPolicy.from_env(base, "vdc-nal") for _ in range(2)]
    obs = venv.reset()
    assert not np.allclose(obs[0], obs[1])  # two different episodes
    start = np.ones(2, bool)
    for _ in range(40):
        a_batch, _ = batch.predict(obs, episode_start=start)
        a_single = np.stack([singles[i].predict(obs[i], episode_start=start[i])[0] for i in range(2)])
        np.testing.assert_array_equal(a_batch, a_single)
        obs, _, dones, _ = venv.step(a_batch)
        start = dones
    venv.close()


def test_state_resets_on_episode_start():
    env = _make()
    policy = ControllerPolicy.from_env(env, "vdc-nal")
    obs0, _ = env.reset(seed=1)
    a0, _ = policy.predict(obs0, episode_start=np.array([True]))
    obs = obs0
    for _ in range(60):
        a, _ = policy.predict(obs)
        obs, *_ = env.step(a)
    # adaptation has moved the estimates: the same observation now gives another action ...
    a_kept, _ = policy.predict(obs0, episode_start=np.array([False]))
    assert not np.allclose(a_kept, a0, rtol=0, atol=1e-7)
    # ... and episode_start restores the initial estimates exactly
    policy2 = ControllerPolicy.from_env(env, "vdc-nal")
    for _ in range(3):
        policy2.predict(obs)
    a_reset, _ = policy2.predict(obs0, episode_start=np.array([True]))
    np.testing.assert_array_equal(a_reset, a0)
    env.close()


@pytest.mark.parametrize("name", ["vdc-nal", "pd-gravity"])
def test_policy_and_low_level_adapter_give_the_same_trajectory(name):
    """frame_skip=1: policy torque as the action == the same controller as the low-level layer, zero residual.

    The policy's action is float32 (SB3 convention), so the torques agree to ~1e-7 relative, not bitwise.
    """
    env_p = ExoArmEnv(frame_skip=1, episode_duration=0.2)
    policy = ControllerPolicy.from_env(env_p, name)
    ctrl = make_controller(name, env_p.model)
    env_l = ExoArmEnv(
        frame_skip=1, episode_duration=0.2, low_level_controller=ControllerAdapter(ctrl), residual_scale=0.1
    )
    op, _ = env_p.reset(seed=5)
    ol, _ = env_l.reset(seed=5)
    np.testing.assert_array_equal(op, ol)
    start = True
    for _ in range(200):
        a, _ = policy.predict(op, episode_start=np.array([start]))
        start = False
        op, _, tp, up, ip = env_p.step(a)
        ol, _, tl, ul, il = env_l.step(np.zeros(7))
        assert not (tp or tl)
    np.testing.assert_allclose(op, ol, rtol=0, atol=1e-6)
    np.testing.assert_allclose(ip["torque"], il["torque"], rtol=0, atol=1e-4)
    assert np.linalg.norm(op[33:36]) < 0.05  # and it actually tracked
