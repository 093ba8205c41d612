"""Smoke training of SAC, TD3 and PPO on the residual env: train, save, load, resume, evaluate."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from agents.loading import load_agent
from agents.training import TRAIN_SEED_OFFSET, TrainConfig, latest_checkpoint, load_hyperparams, train
from exo_gym.experiments.evaluation import evaluate_policy

ENV_KWARGS = {"episode_duration": 0.5}  # 50 agent steps per episode


def tiny_hyperparams(tmp_path: Path) -> str:
    data = {}
    for algo in ("sac", "td3", "ppo"):
        hp = load_hyperparams("ExoArmResidual-v0", algo)
        hp["policy_kwargs"] = {"net_arch": [32, 32]}
        if algo == "ppo":
            hp.update(n_steps=64, batch_size=32, n_epochs=2, n_envs=1)
        else:
            hp.update(learning_starts=50, buffer_size=5000, batch_size=32)
        data[algo] = hp
    path = tmp_path / "hp.yml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


@pytest.mark.parametrize("algo", ["sac", "td3", "ppo"])
def test_train_save_resume_evaluate(tmp_path: Path, algo: str) -> None:
    hp = tiny_hyperparams(tmp_path)
    out = tmp_path / algo
    common = dict(
        algo=algo,
        out=str(out),
        hyperparams=hp,
        eval_freq=100,
        eval_episodes=1,
        checkpoint_freq=64,
        env_kwargs=ENV_KWARGS,
        progress_bar=False,
    )
    first = train(TrainConfig(timesteps=128, **common))
    assert first["num_timesteps"] >= 128
    # training episodes start from their own seeds, never from the held-out evaluation seeds 0, 1, …
    assert first["training_reset_seeds"] and min(first["training_reset_seeds"]) >= TRAIN_SEED_OFFSET
    steps, ckpt = latest_checkpoint(out)
    assert ckpt.exists() and (out / "model.zip").exists() and (out / "vecnormalize.pkl").exists()
    model = load_agent(out).model
    if algo != "ppo":
        model.load_replay_buffer(str(out / "checkpoints" / f"rl_model_replay_buffer_{steps}_steps.pkl"))
        assert model.replay_buffer.size() == steps  # every counted step is in the saved buffer
    second = train(TrainConfig(timesteps=256, resume=True, **common))
    assert second["resumed_from"] == steps
    assert min(second["training_reset_seeds"]) >= TRAIN_SEED_OFFSET
    assert not set(second["training_reset_seeds"]) & set(first["training_reset_seeds"])  # no replay on resume
    assert second["num_timesteps"] >= 256
    model2 = load_agent(out).model
    assert model2.num_timesteps == second["num_timesteps"]
    if algo != "ppo":
        s2, _ = latest_checkpoint(out)
        model2.load_replay_buffer(str(out / "checkpoints" / f"rl_model_replay_buffer_{s2}_steps.pkl"))
        assert model2.replay_buffer.size() == s2  # nothing lost across the resume
    evals = np.load(out / "eval" / "evaluations.npz")
    assert len(evals["timesteps"]) >= 1
    pos = np.load(out / "eval" / "pos_rmse.npz")
    assert len(pos["timesteps"]) >= 1 and np.all(np.isfinite(pos["pos_rmse_mm"])) and np.all(pos["pos_rmse_mm"] > 0)
    result = evaluate_policy(load_agent(out), episodes=1, episode_duration=0.3)
    assert np.isfinite(result["pos_rmse_mm_mean"]) and result["episodes"] == 1
    assert json.loads((out / "config.json").read_text())["env_id"] == "ExoArmResidual-v0"


def test_from_scratch_uses_exo_arm_env(tmp_path: Path) -> None:
    out = tmp_path / "scratch"
    summary = train(
        TrainConfig(
            algo="sac",
            base="none",
            timesteps=64,
            out=str(out),
            hyperparams=tiny_hyperparams(tmp_path),
            eval_freq=1000,
            checkpoint_freq=1000,
            env_kwargs=ENV_KWARGS,
            progress_bar=False,
        )
    )
    assert summary["env_id"] == "ExoArm-v0"


def test_bad_config_is_rejected(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="algo must be one of"):
        TrainConfig(algo="dqn")
    with pytest.raises(ValueError, match="base must be one of"):
        TrainConfig(base="pid")
    with pytest.raises(ValueError, match="no checkpoint"):
        train(TrainConfig(out=str(tmp_path / "empty"), resume=True, timesteps=10, progress_bar=False))
