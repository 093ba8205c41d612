"""Training residual (or from-scratch) RL agents with stable-baselines3 on the exo_gym envs.

``train(TrainConfig(...))`` builds the vectorised env, the algorithm from a zoo-style YAML file, an
``EvalCallback`` on held-out episodes and a ``CheckpointCallback`` (model, replay buffer and VecNormalize
statistics together), learns with a progress bar and saves ``model.zip`` + ``vecnormalize.pkl`` +
``config.json`` in the output directory. ``resume=True`` continues from the newest checkpoint in that
directory without losing steps (``reset_num_timesteps=False``) or replay data.

Seeds: the training envs start from ``TRAIN_SEED_OFFSET + 100·seed + i`` (env i; later episodes continue
each env's ``np_random`` stream), a resumed run from ``RESUME_SEED_OFFSET + 100·seed + steps + i`` (so it
does not replay the episodes it has seen); every periodic evaluation runs the same episodes, from
``EVAL_CALLBACK_SEED_OFFSET + seed``; the final comparison (``exo_gym.experiments.evaluation``) uses the baseline
evaluation's seeds 0, 1, … — none of which any training or evaluation-callback episode starts from. (SB3
seeds the VecEnv with the model's own ``seed`` when it builds or loads a model; ``train`` re-seeds it
afterwards, which is what makes the training episodes disjoint from the held-out ones.)
"""

from __future__ import annotations

import json
import re
from dataclasses import asdict, dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

import exo_gym  # noqa: F401  (registers the envs)
from agents.algorithms import ALGOS

BASES = ("vdc-nal", "none")
TRAIN_SEED_OFFSET = 1000
EVAL_CALLBACK_SEED_OFFSET = 10_000
RESUME_SEED_OFFSET = 100_000
ENV_IDS = {"vdc-nal": "ExoArmResidual-v0", "none": "ExoArm-v0"}


@dataclass
class TrainConfig:
    algo: str = "sac"
    base: str = "vdc-nal"  # "vdc-nal": residual on VDC-NAL (ExoArmResidual-v0); "none": RL from scratch
    timesteps: int | None = None  # None: n_timesteps of the YAML file
    seed: int = 0
    n_envs: int | None = None  # None: the YAML's n_envs or 1
    out: str = "runs/residual"
    resume: bool = False
    hyperparams: str | None = None  # YAML path; None: the bundled file for the env
    eval_freq: int = 5000  # env steps between evaluations (total over all envs)
    eval_episodes: int = 3
    checkpoint_freq: int = 10000
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    progress_bar: bool = True
    verbose: int = 0
    device: str = "cpu"

    def __post_init__(self) -> None:
        if self.algo not in ALGOS:
            raise ValueError(f"algo must be one of {tuple(ALGOS)}, got {self.algo!r}")
        if self.base not in BASES:
            raise ValueError(f"base must be one of {BASES}, got {self.base!r}")
        if self.timesteps is not None and self.timesteps < 1:
            raise ValueError(f"timesteps must be >= 1, got {self.timesteps}")
        if self.n_envs is not None and self.n_envs < 1:
            raise ValueError(f"n_envs must be >= 1, got {self.n_envs}")
        for name in ("eval_freq", "eval_episodes", "checkpoint_freq"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")

    @property
    def env_id(self) -> str:
        return ENV_IDS[self.base]


def load_hyperparams(env_id: str, algo: str, path: str | None = None) -> dict[str, Any]:
    """The ``algo`` section of the zoo-style YAML file for ``env_id`` (a copy)."""
    if path is None:
        text = resources.files("agents").joinpath("hyperparams", f"{env_id}.yml").read_text()
        where = f"agents/hyperparams/{env_id}.yml"
    else:
        text = Path(path).read_text()
        where = path
    data = yaml.safe_load(text) or {}
    if algo not in data:
        raise ValueError(f"{where} has no section {algo!r}; it has {sorted(data)}")
    return dict(data[algo])


class ResetSeedLog(gym.Wrapper):
    """Records every explicit seed passed to ``reset`` (``reset_seeds``), to check which episodes an agent saw."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.reset_seeds: list[int] = []

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self.reset_seeds.append(int(seed))
        return self.env.reset(seed=seed, options=options)


def make_env_fn(env_id: str, seed: int, env_kwargs: dict[str, Any], monitor_dir: str | None = None):
    def _init() -> gym.Env:
        from stable_baselines3.common.monitor import Monitor

        env = ResetSeedLog(gym.make(env_id, **env_kwargs))
        env = Monitor(env, filename=None if monitor_dir is None else str(Path(monitor_dir) / f"{seed}"))
        env.action_space.seed(seed)  # the episodes are seeded by ``train`` through VecEnv.seed
        return env

    return _init


def make_vec_env(env_id: str, n_envs: int, seed: int, env_kwargs: dict[str, Any], monitor_dir: str | None = None):
    """DummyVecEnv for one env, SubprocVecEnv (fork) for several."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    fns = [make_env_fn(env_id, seed + i, env_kwargs, monitor_dir) for i in range(n_envs)]
    if n_envs == 1:
        return DummyVecEnv(fns)
    return SubprocVecEnv(fns, start_method="fork")


def _build_action_noise(spec: dict[str, Any] | None, n_actions: int):
    if not spec:
        return None
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

    kind, sigma = spec.get("type", "normal"), float(spec.get("sigma", 0.1))
    cls = {"normal": NormalActionNoise, "ornstein-uhlenbeck": OrnsteinUhlenbeckActionNoise}.get(kind)
    if cls is None:
        raise ValueError(f"action_noise type must be 'normal' or 'ornstein-uhlenbeck', got {kind!r}")
    return cls(mean=np.zeros(n_actions), sigma=sigma * np.ones(n_actions))


_CKPT = re.compile(r"rl_model_(\d+)_steps\.zip$")


def latest_checkpoint(out: Path) -> tuple[int, Path] | None:
    """(steps, path) of the newest checkpoint in ``out/checkpoints``."""
    found = []
    for path in (out / "checkpoints").glob("rl_model_*_steps.zip"):
        if m := _CKPT.search(path.name):
            found.append((int(m.group(1)), path))
    return max(found) if found else None


class FixedEpisodesEvalCallback(EvalCallback):
    """EvalCallback that re-seeds its env before every evaluation, so each point of the learning curve is
    measured on the same episodes (policy change, not episode change), and that also logs the position RMSE of
    each evaluation (``info["pos_error"]`` over all its steps) to ``<log_path>/pos_rmse.npz`` (timesteps,
    pos_rmse_mm): the return mixes tracking with the control cost of the residual."""

    def __init__(self, eval_seed: int, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.eval_seed = int(eval_seed)
        self._pos_errors: list[float] = []
        self.pos_rmse_timesteps: list[int] = []
        self.pos_rmse_mm: list[float] = []

    def _log_success_callback(self, locals_: dict[str, Any], globals_: dict[str, Any]) -> None:
        super()._log_success_callback(locals_, globals_)
        self._pos_errors.append(float(locals_["info"]["pos_error"]))

    def _on_step(self) -> bool:
        evaluating = self.eval_freq > 0 and self.n_calls % self.eval_freq == 0
        if evaluating:
            self.eval_env.seed(self.eval_seed)
            self._pos_errors = []
        keep_going = super()._on_step()
        if evaluating and self._pos_errors:
            self.pos_rmse_timesteps.append(int(self.num_timesteps))
            self.pos_rmse_mm.append(1e3 * float(np.sqrt(np.mean(np.square(self._pos_errors)))))
            if self.log_path is not None:
                np.savez(
                    str(Path(self.log_path).parent / "pos_rmse.npz"),
                    timesteps=np.array(self.pos_rmse_timesteps),
                    pos_rmse_mm=np.array(self.pos_rmse_mm),
                )
        return keep_going


def zero_residual_on_eval_episodes(cfg: TrainConfig) -> dict[str, float]:
    """VDC-NAL alone (a zero residual) on exactly the episodes every periodic evaluation of ``cfg`` runs: the
    reference line of the learning curves (same seeding as ``FixedEpisodesEvalCallback``)."""
    from stable_baselines3.common.evaluation import evaluate_policy

    class ZeroResidual:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.zeros((len(obs), 7), dtype=np.float32), state

    env = make_vec_env(ENV_IDS["vdc-nal"], 1, EVAL_CALLBACK_SEED_OFFSET + cfg.seed, cfg.env_kwargs)
    env.seed(EVAL_CALLBACK_SEED_OFFSET + cfg.seed)
    errors: list[float] = []
    returns, _ = evaluate_policy(
        ZeroResidual(), env, n_eval_episodes=cfg.eval_episodes, return_episode_rewards=True,
        callback=lambda local, _glob: errors.append(float(local["info"]["pos_error"])),
    )  # fmt: skip
    env.close()
    return {"pos_rmse_mm": 1e3 * float(np.sqrt(np.mean(np.square(errors)))), "mean_return": float(np.mean(returns))}


class RolloutCheckpointCallback(BaseCallback):
    """Saves model, replay buffer and VecNormalize statistics at the end of a rollout once ``every`` env steps
    have passed since the last save. Unlike SB3's CheckpointCallback (which fires inside the step, before the
    step's transition is stored) nothing is lost on resume: the buffer holds every counted step."""

    def __init__(self, save_path: Path, every: int) -> None:
        super().__init__()
        self.save_path, self.every, self.last = Path(save_path), int(every), 0

    def _on_training_start(self) -> None:
        self.last = int(self.model.num_timesteps)

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        steps = int(self.model.num_timesteps)
        if steps - self.last < self.every:
            return
        self.last = steps
        self.save_path.mkdir(parents=True, exist_ok=True)
        self.model.save(str(self.save_path / f"rl_model_{steps}_steps.zip"))
        if getattr(self.model, "replay_buffer", None) is not None:
            self.model.save_replay_buffer(str(self.save_path / f"rl_model_replay_buffer_{steps}_steps.pkl"))
        vn = self.model.get_vec_normalize_env()
        if vn is not None:
            vn.save(str(self.save_path / f"rl_model_vecnormalize_{steps}_steps.pkl"))


def train(cfg: TrainConfig) -> dict[str, Any]:
    """Train (or resume) one agent; returns a summary with the paths written."""
    import torch
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.vec_env import VecNormalize

    torch.set_num_threads(1)
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    hp = load_hyperparams(cfg.env_id, cfg.algo, cfg.hyperparams)
    total = int(cfg.timesteps if cfg.timesteps is not None else hp.pop("n_timesteps", 100_000))
    hp.pop("n_timesteps", None)
    n_envs = int(cfg.n_envs if cfg.n_envs is not None else hp.get("n_envs", 1))
    hp.pop("n_envs", None)
    normalize = bool(hp.pop("normalize", False))
    policy = hp.pop("policy", "MlpPolicy")
    algo_cls = ALGOS[cfg.algo]

    (out / "monitor").mkdir(exist_ok=True)
    env = make_vec_env(cfg.env_id, n_envs, TRAIN_SEED_OFFSET + 100 * cfg.seed, cfg.env_kwargs, str(out / "monitor"))
    eval_env = make_vec_env(cfg.env_id, 1, EVAL_CALLBACK_SEED_OFFSET + cfg.seed, cfg.env_kwargs)
    ckpt = latest_checkpoint(out) if cfg.resume else None
    if cfg.resume and ckpt is None:
        raise ValueError(f"--resume: no checkpoint in {out / 'checkpoints'}; train without --resume first")
    if normalize:
        if ckpt is not None and (vn := out / "checkpoints" / f"rl_model_vecnormalize_{ckpt[0]}_steps.pkl").exists():
            env = VecNormalize.load(str(vn), env)
        else:
            env = VecNormalize(env, norm_obs=True, norm_reward=False)
        eval_env = VecNormalize(eval_env, norm_obs=True, norm_reward=False, training=False)

    tb = None
    try:
        import tensorboard  # noqa: F401

        tb = str(out / "tb")
    except ImportError:
        pass
    if ckpt is not None:
        model = algo_cls.load(str(ckpt[1]), env=env, device=cfg.device, tensorboard_log=tb)
        rb = out / "checkpoints" / f"rl_model_replay_buffer_{ckpt[0]}_steps.pkl"
        if hasattr(model, "replay_buffer") and rb.exists():
            model.load_replay_buffer(str(rb))
    else:
        if "action_noise" in hp:
            hp["action_noise"] = _build_action_noise(hp["action_noise"], env.action_space.shape[0])
        try:
            model = algo_cls(
                policy, env, seed=cfg.seed, device=cfg.device, tensorboard_log=tb, verbose=cfg.verbose, **hp
            )
        except TypeError as exc:
            raise ValueError(
                f"hyperparameters {sorted(hp)} are not all accepted by {algo_cls.__name__}: {exc}"
            ) from exc

    # SB3 has just seeded the training envs with the model's seed (= the held-out seeds 0, 1, … for seed 0)
    if ckpt is None:
        env.seed(TRAIN_SEED_OFFSET + 100 * cfg.seed)
    else:
        env.seed(RESUME_SEED_OFFSET + 100 * cfg.seed + int(model.num_timesteps))
    eval_cb = FixedEpisodesEvalCallback(
        EVAL_CALLBACK_SEED_OFFSET + cfg.seed,
        eval_env,
        n_eval_episodes=cfg.eval_episodes,
        eval_freq=max(cfg.eval_freq // n_envs, 1),
        log_path=str(out / "eval"),
        best_model_save_path=str(out / "best"),
        deterministic=True,
        verbose=0,
    )
    ckpt_cb = RolloutCheckpointCallback(out / "checkpoints", cfg.checkpoint_freq)
    remaining = max(total - int(model.num_timesteps), 0)
    if remaining > 0:
        model.learn(
            total_timesteps=remaining,
            callback=CallbackList([ckpt_cb, eval_cb]),
            progress_bar=cfg.progress_bar,
            reset_num_timesteps=ckpt is None,
            tb_log_name=f"{cfg.algo}_{cfg.base}",
        )
    reset_seeds = sorted({s for seeds in env.get_attr("reset_seeds") for s in seeds})
    model.save(str(out / "model.zip"))
    if normalize:
        env.save(str(out / "vecnormalize.pkl"))
    summary = {
        "config": asdict(cfg),
        "env_id": cfg.env_id,
        "hyperparams": load_hyperparams(cfg.env_id, cfg.algo, cfg.hyperparams),
        "num_timesteps": int(model.num_timesteps),
        "resumed_from": None if ckpt is None else int(ckpt[0]),
        "training_reset_seeds": reset_seeds,
        "normalize": normalize,
        "model": str(out / "model.zip"),
        "vecnormalize": str(out / "vecnormalize.pkl") if normalize else None,
    }
    (out / "config.json").write_text(json.dumps(summary, indent=2, default=str))
    env.close()
    eval_env.close()
    return summary
