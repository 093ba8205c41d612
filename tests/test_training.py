"""Smoke training of SAC, TD3 and PPO on the residual env: train, save, load, resume, evaluate; bounded disk."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np
import pytest

from agents import load_agent
from agents.checkpoints import expand_buffer
from agents.config import TRAIN_SEED_OFFSET, TrainConfig
from agents.state_io import read_npz
from agents.training import latest_checkpoint, train
from exo_gym.experiments.evaluation import evaluate_policy
from tests.training_helpers import ENV_KWARGS, tensorboard_steps, tiny_hyperparams


def _common(tmp_path: Path, algo: str, **kw) -> dict:
    return dict(
        algo=algo,
        out=str(tmp_path / algo),
        hyperparams=tiny_hyperparams(tmp_path),
        eval_freq=100,
        eval_episodes=1,
        checkpoint_freq=64,
        env_kwargs=ENV_KWARGS,
        progress_bar=False,
        **kw,
    )


def _buffer(ckpt) -> tuple[dict[str, np.ndarray], dict]:
    """The arrays and metadata of a checkpoint's replay buffer (``replay_buffer.npz``, no pickle)."""
    return read_npz(ckpt.files["replay_buffer_state"].read_bytes(), str(ckpt.path), "replay_buffer")


def _buffer_size(ckpt) -> int:
    _, meta = _buffer(ckpt)
    return meta["size"] if meta["full"] else meta["pos"]


@pytest.mark.parametrize("algo", ["sac", "td3", "ppo"])
def test_train_save_resume_evaluate(tmp_path: Path, algo: str) -> None:
    common = _common(tmp_path, algo)
    out = Path(common["out"])
    first = train(TrainConfig(timesteps=128, **common))
    assert first["num_timesteps"] >= 128
    # training episodes start from their own seeds, never from the held-out evaluation seeds 0, 1, …
    assert first["training_reset_seeds"] and min(first["training_reset_seeds"]) >= TRAIN_SEED_OFFSET
    ckpt = latest_checkpoint(out)
    assert ckpt.steps == first["num_timesteps"]  # the final state is always a complete checkpoint
    assert (out / "model.zip").exists() and (out / "vecnormalize.pkl").exists()  # SB3's files, for SAC.load
    assert (out / "model.npz").exists() and (out / "vecnormalize.npz").exists()  # what exo-gym loads
    assert not list(out.rglob("replay_buffer.pkl"))  # the buffer is saved as arrays only
    if algo != "ppo":
        assert _buffer_size(ckpt) == ckpt.steps  # every counted step is in the saved buffer
    second = train(TrainConfig(timesteps=256, resume=True, **common))
    assert second["resumed_from"] == ckpt.steps
    assert min(second["training_reset_seeds"]) >= TRAIN_SEED_OFFSET
    assert not set(second["training_reset_seeds"]) & set(first["training_reset_seeds"])  # no replay on resume
    assert second["num_timesteps"] >= 256
    # the run's training time is over both sessions
    assert second["train_wall_s_total"] == pytest.approx(first["train_wall_s"] + second["train_wall_s"])
    agent = load_agent(out)
    assert agent.model.num_timesteps == second["num_timesteps"]
    if algo != "ppo":
        c2 = latest_checkpoint(out)
        assert _buffer_size(c2) == c2.steps  # nothing lost across the resume
        assert len(list(out.rglob("replay_buffer.npz"))) == 1  # only the newest checkpoint keeps its buffer
    # the history of both processes on one step axis: evaluations, position RMSE, TensorBoard
    evals = np.load(out / "eval" / "evaluations.npz")["timesteps"].tolist()
    assert evals[0] <= first["num_timesteps"] < evals[-1] and evals == sorted(set(evals))
    pos = np.load(out / "eval" / "pos_rmse.npz")
    assert pos["timesteps"].tolist() == evals
    assert np.all(np.isfinite(pos["pos_rmse_mm"])) and np.all(pos["pos_rmse_mm"] > 0)
    assert tensorboard_steps(out, "eval/mean_reward") == evals
    result = evaluate_policy(agent, episodes=1, episode_duration=0.3)
    assert np.isfinite(result["pos_rmse_mm_mean"]) and result["episodes"] == 1
    assert json.loads((out / "config.json").read_text())["env_id"] == "ExoArmResidual-v1"


def test_from_scratch_uses_exo_arm_env(tmp_path: Path) -> None:
    summary = train(
        TrainConfig(
            **{**_common(tmp_path, "sac"), "base": "none", "timesteps": 64, "checkpoint_freq": 1000, "eval_freq": 1000}
        )
    )
    assert summary["env_id"] == "ExoArm-v1"


def test_disk_is_bounded_and_reported(tmp_path: Path) -> None:
    """One replay buffer on disk (the newest checkpoint's), saved without its unfilled rows; ``keep`` models."""
    common = _common(tmp_path, "sac", keep_checkpoints=2)
    common["checkpoint_freq"] = 50
    summary = train(TrainConfig(timesteps=300, **common))
    out = Path(common["out"])
    sets = sorted((out / "checkpoints").iterdir())
    assert [s.name for s in sets] == ["step_0000000250", "step_0000000300"]
    (saved,) = out.rglob("replay_buffer.npz")
    assert saved.parent.name == "step_0000000300"
    arrays, meta = _buffer(latest_checkpoint(out))
    filled = int(sum(a.nbytes // len(a) for a in arrays.values()) * meta["size"])  # 5000 rows preallocated, 300 used
    assert saved.stat().st_size < 0.1 * filled
    disk = summary["disk"]
    assert disk["filled_replay_buffer_bytes"] == filled and disk["saved_replay_buffer_bytes"] == saved.stat().st_size
    on_disk = sum(f.stat().st_size for f in out.rglob("*") if f.is_file() and f.name != "config.json")
    assert on_disk <= disk["run_dir_bytes"] <= on_disk + (out / "config.json").stat().st_size


def test_trimmed_replay_buffer_round_trip_is_exact() -> None:
    from gymnasium import spaces
    from stable_baselines3.common.buffers import ReplayBuffer

    from agents.checkpoints import trimmed_buffer_bytes

    rng = np.random.default_rng(0)
    for n_add in (7, 250):  # part-filled, and wrapped around (full)
        rb = ReplayBuffer(200, spaces.Box(-1, 1, (3,)), spaces.Box(-1, 1, (2,)), device="cpu", n_envs=1)
        for _ in range(n_add):
            o, a = rng.standard_normal((1, 3)).astype(np.float32), rng.standard_normal((1, 2)).astype(np.float32)
            rb.add(o, o + 1, a, rng.standard_normal(1), np.array([False]), [{}])
        back = pickle.loads(expand_buffer(trimmed_buffer_bytes(rb)).getvalue())
        assert (back.pos, back.full, back.buffer_size) == (rb.pos, rb.full, rb.buffer_size)
        for name in ("observations", "next_observations", "actions", "rewards", "dones", "timeouts"):
            assert np.array_equal(getattr(back, name), getattr(rb, name)), name
        if n_add < 200:
            assert len(trimmed_buffer_bytes(rb)) < len(pickle.dumps(rb)) / 2
