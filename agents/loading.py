"""Load a trained agent: ``load_agent(run_dir)`` gives an SB3-style policy bound to the env it was trained on.

An agent trained by ``agents.training`` lives in a directory with ``model.zip``, ``config.json`` and (if
observations were normalised) ``vecnormalize.pkl``. ``LoadedAgent.predict`` normalises the observation as in
training and returns the deterministic action; ``env_id``/``env_kwargs`` rebuild its env.

**Loading executes nothing it read.** ``model.zip`` holds pickled entries and ``vecnormalize.pkl`` is a pickle:
loading either could run code written into it, and a SHA-256 record in the same folder does not stop a crafted
run. So ``load_agent`` reads the arrays the trainer writes beside them (``model.npz``, ``vecnormalize.npz``:
``agents.state_io``, numpy's format read with ``allow_pickle=False``), rebuilds the model from ``config.json``
and sets its state from them; each file is also checked against its SHA-256 in ``exo-gym-run.json`` (a file
changed since it was written is refused unless ``trust=True``). The pickles are opened only with ``trust=True``,
and only for runs of an older exo-gym that have no arrays. The experiments
(``exo_gym.experiments.evaluation.evaluate_policy``) take such an object, so the evaluation never imports
``agents``: the script loads, the experiments evaluate.
"""

from __future__ import annotations

import io
import json
import pickle
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from agents.algorithms import ALGOS
from agents.rundir import verified_bytes


@dataclass
class LoadedAgent:
    """A trained SB3 model with its observation normaliser and training configuration."""

    model: Any
    normalizer: Any
    config: dict[str, Any]
    run_dir: Path
    env_id: str = ""
    env_kwargs: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.env_id = self.config["env_id"]
        self.env_kwargs = dict(self.config["config"].get("env_kwargs") or {})

    @property
    def info(self) -> dict[str, Any]:
        """What the evaluation records about the agent beside its metrics."""
        c = self.config
        return {
            "agent": str(self.run_dir),
            "algo": c["config"]["algo"],
            "base": c["config"]["base"],
            "num_timesteps": c["num_timesteps"],
        }

    def predict(
        self, observation: np.ndarray, state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[np.ndarray, Any]:
        """SB3's policy protocol on raw env observations (normalised here as in training)."""
        o = np.asarray(observation, dtype=np.float64)
        if self.normalizer is not None:
            o = self.normalizer.normalize_obs(o)
        return self.model.predict(o.astype(np.float32), state, episode_start, deterministic)


def _rebuilt_model(config: dict[str, Any], algo: str, data: bytes, where: str) -> Any:
    """The run's model rebuilt from its config.json (algorithm, hyperparameters, the env's spaces) with its state
    set from ``model.npz``'s arrays: nothing read is unpickled."""
    import gymnasium as gym

    import exo_gym  # noqa: F401  (registers the env ids)
    from agents.state_io import restore_model_state
    from agents.training import build_model, split_hyperparams

    hp = config.get("hyperparams")
    c = config["config"]
    if not isinstance(hp, dict):
        raise ValueError(f"{where}: the run's config.json records no hyperparameters to rebuild the model from")
    kwargs, policy, _, _, _ = split_hyperparams(hp)
    env = gym.make(config["env_id"], **dict(c.get("env_kwargs") or {}))
    try:
        model = build_model(algo, policy, kwargs, env, int(c.get("seed", 0)), device="cpu")
        restore_model_state(model, data, where)
    finally:
        env.close()
    return model


def load_agent(run_dir: str | Path, trust: bool = False) -> LoadedAgent:
    """The agent of a training run directory (or of a model .zip inside it, e.g. ``best/best_model.zip``).

    Loads nothing that can run code (``agents.state_io``): the model is rebuilt from ``config.json`` and set from
    ``model.npz`` (``best_model.npz``), the normaliser from ``vecnormalize.npz``. SB3's ``model.zip`` and
    ``vecnormalize.pkl`` are opened only with ``trust`` and only for a run of an older exo-gym without the arrays.
    Raises ValueError naming the file when the run is incomplete, a file is damaged or differs from the SHA-256
    recorded when it was written (unless ``trust``).
    """
    path = Path(run_dir)
    run = path.parent if path.suffix == ".zip" else path
    if path.suffix == ".zip" and not (run / "config.json").exists() and (run.parent / "config.json").exists():
        run = run.parent  # best/best_model.zip
    model_path = path if path.suffix == ".zip" else run / "model.zip"
    state_path = model_path.with_suffix(".npz")
    cfg_path = run / "config.json"
    if not (model_path.exists() or state_path.exists()) or not cfg_path.exists():
        raise ValueError(f"{run} is not a training run: it needs model.npz and config.json (agents.training)")
    try:
        config = json.loads(cfg_path.read_text())
        algo = config["config"]["algo"]
        if not isinstance(config["env_id"], str) or not isinstance(config["config"].get("env_kwargs") or {}, dict):
            raise TypeError("env_id or env_kwargs of the wrong type")
    except (ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"{cfg_path}: not a training run's config.json ({type(exc).__name__}: {exc})") from None
    if not isinstance(algo, str) or algo not in ALGOS:
        raise ValueError(f"{cfg_path}: algo {algo!r} is not one of {tuple(ALGOS)}")
    if state_path.exists():
        data = verified_bytes(run, state_path.relative_to(run).as_posix(), trust)
        model = _rebuilt_model(config, algo, data, str(state_path))
    elif trust:
        model_data = verified_bytes(run, model_path.relative_to(run).as_posix(), trust)
        try:
            model = ALGOS[algo].load(io.BytesIO(model_data), device="cpu")
        except Exception as exc:  # noqa: BLE001  (a truncated or foreign zip: say which file)
            raise ValueError(f"{model_path}: cannot load the {algo} model ({type(exc).__name__}: {exc})") from None
    else:
        raise ValueError(
            f"{state_path}: missing (a run of an older exo-gym holds only SB3's {model_path.name}, whose pickled "
            "entries could run code when loaded); load only runs you trust: pass trust=True (--trust) to open it"
        )
    normalizer = None
    if config.get("normalize"):
        vn, vn_state = run / "vecnormalize.pkl", run / "vecnormalize.npz"
        if vn_state.exists():
            from agents.state_io import ObservationNormalizer

            normalizer = ObservationNormalizer(verified_bytes(run, "vecnormalize.npz", trust), str(vn_state))
        elif trust and vn.exists():
            vn_data = verified_bytes(run, "vecnormalize.pkl", trust)
            try:
                normalizer = pickle.loads(vn_data)  # a VecNormalize without its venv: normalize_obs() works
                if not callable(getattr(normalizer, "normalize_obs", None)):
                    raise TypeError(f"a {type(normalizer).__name__}, not a VecNormalize")
                normalizer.training = False
            except Exception as exc:  # noqa: BLE001
                raise ValueError(
                    f"{vn}: cannot load the VecNormalize statistics ({type(exc).__name__}: {exc})"
                ) from None
        else:
            raise ValueError(f"{vn_state}: missing; the agent was trained on normalised observations")
    return LoadedAgent(model, normalizer, config, run)
