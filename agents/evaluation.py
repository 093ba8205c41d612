"""Evaluate saved SB3 agents with the baseline evaluation's episode runner, seeds and metrics.

An agent trained by ``agents.training`` lives in a directory with ``model.zip``, ``config.json`` and (if
observations were normalised) ``vecnormalize.pkl``. ``evaluate_agent`` rebuilds its env (ExoArmResidual-v0
or ExoArm-v0, with the training env kwargs), runs ``exo_gym.evaluation.run_episode`` on the held-out seeds
seed, seed+1, … with the deterministic policy, and summarises with ``exo_gym.evaluation.summarize``, so its
row is comparable with the classical controllers' rows of one table.
"""

from __future__ import annotations

import json
import pickle
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import exo_gym  # noqa: F401  (registers the envs)
from exo_gym.control import min_eig_L
from exo_gym.evaluation import EpisodeLog, run_episode, summarize


def load_agent(run_dir: str | Path) -> tuple[Any, Any, dict[str, Any]]:
    """(model, VecNormalize statistics or None, config) of a training run directory (or a model .zip next to
    config.json)."""
    from stable_baselines3 import PPO, SAC, TD3

    path = Path(run_dir)
    run = path.parent if path.suffix == ".zip" else path
    model_path = path if path.suffix == ".zip" else run / "model.zip"
    cfg_path = run / "config.json"
    if not model_path.exists() or not cfg_path.exists():
        raise ValueError(f"{run} is not a training run: it needs model.zip and config.json (agents.training)")
    config = json.loads(cfg_path.read_text())
    algo = config["config"]["algo"]
    model = {"sac": SAC, "td3": TD3, "ppo": PPO}[algo].load(str(model_path), device="cpu")
    normalizer = None
    vn = run / "vecnormalize.pkl"
    if config.get("normalize") and vn.exists():
        with vn.open("rb") as f:
            normalizer = pickle.load(f)  # a VecNormalize without its venv: normalize_obs() works on its own
        normalizer.training = False
    return model, normalizer, config


def agent_policy(model: Any, normalizer: Any):
    """act(obs) -> action of the deterministic policy, normalising the observation as in training."""

    def act(obs: np.ndarray) -> np.ndarray:
        o = np.asarray(obs, dtype=np.float64)
        if normalizer is not None:
            o = normalizer.normalize_obs(o)
        action, _ = model.predict(o.astype(np.float32), deterministic=True)
        return action

    return act


def evaluate_agent(
    run_dir: str | Path,
    episodes: int = 6,
    seed: int = 0,
    human: str | None = None,
    episode_duration: float | None = None,
    logs_out: list[EpisodeLog] | None = None,
) -> dict[str, Any]:
    """Summary metrics of a saved agent over the held-out seeds (same keys as the classical controllers')."""
    model, normalizer, config = load_agent(run_dir)
    env_kwargs = dict(config["config"].get("env_kwargs") or {})
    if human is not None:
        env_kwargs["human"] = human
    if episode_duration is not None:
        env_kwargs["episode_duration"] = episode_duration
    env = gym.make(config["env_id"], **env_kwargs).unwrapped
    controller = getattr(env, "controller", None)
    act = agent_policy(model, normalizer)
    logs = [
        run_episode(env, act, seed + k, min_eig=(lambda: min_eig_L(controller)) if controller is not None else None)
        for k in range(episodes)
    ]
    env.close()
    if logs_out is not None:
        logs_out.extend(logs)
    out = summarize(logs)
    out["agent"] = str(run_dir)
    out["algo"] = config["config"]["algo"]
    out["base"] = config["config"]["base"]
    out["num_timesteps"] = config["num_timesteps"]
    return out


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """The baseline evaluation with ``--agent RUN_DIR`` support (``scripts/evaluate_baseline.py``,
    ``exo-gym-evaluate``)."""
    from exo_gym.evaluation import main as evaluation_main

    return evaluation_main(argv, agent_evaluator=evaluate_agent)
