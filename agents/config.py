"""What a training run is asked to do: ``TrainConfig`` and the zoo-style YAML hyperparameters, validated up front.

``load_hyperparams`` reads ``agents/hyperparams/<env>.yml`` (or a user file); a YAML syntax error names the file
and line. ``validate_hyperparams`` checks the whole section (algorithm names, keys, types, ranges, e.g.
``buffer_size > 0`` and ``learning_starts < timesteps``) before anything is built and raises one ``ValueError``
listing every problem.
"""

from __future__ import annotations

import inspect
import json
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from agents.algorithms import ALGOS
from agents.base_gains import as_json
from agents.convergence import FLAT_EVALS, FLAT_PCT, FlatCriterion
from exo_gym.control import CONTROLLER_NAMES, check_controller_kwargs

BASES = (*CONTROLLER_NAMES, "none")
"""What a run trains on: a controller name is the residual agent's low-level controller (ExoArmResidual-v0 with
``controller=<base>``; ``vdc-nal-robust`` is that env's default, ``vdc-nal`` the paper's law), ``none`` RL from
scratch (ExoArm-v0). The name given is the controller that runs: it is written into ``env_kwargs["controller"]``,
config.json and the TensorBoard folder (``tb/<algo>_<base>_1``)."""
DEFAULT_BASE = "vdc-nal-robust"
ENV_IDS = {**{name: "ExoArmResidual-v0" for name in CONTROLLER_NAMES}, "none": "ExoArm-v0"}
"""The env of a base, in its v0 spelling (``TrainConfig.env_id`` puts the run's version on it)."""
VERSIONS = ("v1", "v0", "v2")
"""v1: the strapped wearer (the default of a new run); v0: the payload wearer of the paper's setting."""


def env_id_of(base: str, version: str) -> str:
    """The env a run of ``base`` trains on, in ``version`` (``ExoArmResidual-v1``, ``ExoArm-v0``, …)."""
    return ENV_IDS[base][: -len("v0")] + version


TRAIN_SEED_OFFSET = 1000
EVAL_CALLBACK_SEED_OFFSET = 10_000
RESUME_SEED_OFFSET = 100_000

# keys of a YAML section that are not SB3 constructor arguments
SPECIAL_KEYS = ("n_timesteps", "policy", "normalize", "n_envs")


@dataclass
class TrainConfig:
    """One training run (``scripts/train_residual.py`` builds it from the command line)."""

    algo: str = "sac"
    base: str = DEFAULT_BASE  # the residual env's low-level controller (BASES); "none": RL from scratch
    version: str | None = None  # the env's version (VERSIONS); None: v1 for a new run, the run's own on a resume
    timesteps: int | None = None  # None: n_timesteps of the YAML file
    seed: int = 0
    n_envs: int | None = None  # None: the YAML's n_envs or 1
    out: str = "runs/residual"  # a run, a new run (missing) or a folder for a numbered run (agents.rundir)
    resume: bool = False
    force: bool = False  # start the run in ``out`` over (only the files it wrote are deleted)
    numbered: bool = True  # an existing ``out`` that is not a run gets a new numbered run inside (False: refused)
    trust: bool = False  # resume from checkpoint files whose SHA-256 differs from their manifest
    learning_starts: int | None = None  # None: the YAML's (off-policy algorithms)
    allow_partial_resume: bool = False  # resume even if the VecNormalize statistics or the replay buffer are missing
    keep_checkpoints: int = 2  # newest checkpoint models kept (the replay buffer only with the newest)
    hyperparams: str | None = None  # YAML path; None: the bundled file for the env
    hyperparams_overrides: dict[str, Any] = field(default_factory=dict)  # replace the YAML's (e.g. tuned values)
    eval_freq: int = 5000  # env steps between evaluations (total over all envs)
    eval_episodes: int = 3
    checkpoint_freq: int = 10000
    env_kwargs: dict[str, Any] = field(default_factory=dict)  # controller_kwargs: the base's gains (agents.base_gains)
    stop_when_flat: bool = False  # stop once the learning curve is flat (agents.convergence; recorded either way)
    flat_pct: float = FLAT_PCT  # X of the flattening criterion (%)
    flat_evals: int = FLAT_EVALS  # K of the flattening criterion (evaluations)
    progress_bar: bool = True
    verbose: int = 0
    device: str = "cpu"

    def __post_init__(self) -> None:
        if self.algo not in ALGOS:
            raise ValueError(f"algo must be one of {tuple(ALGOS)}, got {self.algo!r}")
        if self.base not in BASES:
            raise ValueError(f"base must be one of {BASES}, got {self.base!r}")
        self._bind_base()
        FlatCriterion(self.flat_pct, self.flat_evals)  # checks them
        self._resolve_version()
        self._check_numbers()

    def _bind_base(self) -> None:
        """``env_kwargs["controller"]`` set to the base (a contradicting one refused), its gains checked."""
        self.env_kwargs = dict(self.env_kwargs)
        given = self.env_kwargs.get("controller")
        if self.base == "none":
            if given is not None:
                raise ValueError(
                    f"base 'none' (ExoArm-v0, RL from scratch) has no low-level controller, got "
                    f"env_kwargs controller={given!r}"
                )
        elif given is not None and given != self.base:
            raise ValueError(
                f"env_kwargs controller={given!r} contradicts base={self.base!r} (the base is the controller that runs)"
            )
        else:
            self.env_kwargs["controller"] = self.base
        if "controller_kwargs" in self.env_kwargs:
            if self.base == "none":
                raise ValueError("base 'none' (RL from scratch) has no controller to take controller_kwargs (gains)")
            check_controller_kwargs(self.base, self.env_kwargs["controller_kwargs"])

    def _resolve_version(self) -> None:
        """The env version: the one given, a resumed run's own (with its seed, env options and overrides), or v1."""
        if self.version is not None and self.version not in VERSIONS:
            raise ValueError(f"version must be one of {VERSIONS}, got {self.version!r}")
        if self.resume:
            check_resumable_base(self)
            before = recorded_version(self)
            if self.version is not None and before != self.version:
                raise ValueError(
                    f"--resume: the run in {self.out} trains on {env_id_of(self.base, before)}; it cannot continue on "
                    f"{env_id_of(self.base, self.version)} (start a new run for that env)"
                )
            self.version = before
            check_resumed_seed(self)
            self.env_kwargs = resumed_env_kwargs(self)
            self.hyperparams_overrides = resumed_overrides(self)
        if self.version is None:
            self.version = "v1"

    def _check_numbers(self) -> None:
        """The counts, frequencies, ``out`` and ``learning_starts``."""
        if self.timesteps is not None and self.timesteps < 1:
            raise ValueError(f"timesteps must be >= 1, got {self.timesteps}")
        if self.n_envs is not None and self.n_envs < 1:
            raise ValueError(f"n_envs must be >= 1, got {self.n_envs}")
        for name in ("eval_freq", "eval_episodes", "checkpoint_freq", "keep_checkpoints"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if not str(self.out).strip():
            raise ValueError("out must be a directory path, got an empty string")
        if self.learning_starts is not None and (not _is_int(self.learning_starts) or self.learning_starts < 0):
            raise ValueError(f"learning_starts must be an integer >= 0, got {self.learning_starts!r}")

    @property
    def env_id(self) -> str:
        return env_id_of(self.base, self.version or "v1")

    @property
    def criterion(self) -> FlatCriterion:
        """The learning-curve flattening criterion of the run (``agents.convergence``)."""
        return FlatCriterion(self.flat_pct, self.flat_evals)


def read_run_config(out: str | Path) -> dict[str, Any] | None:
    """The config.json of the run in ``out`` (the trainer's summary: a JSON object whose ``config`` is an object,
    the run's ``TrainConfig``), or None if it has none yet; a ValueError naming the file if it cannot be read or is
    not of that shape. Every reader of a run's config.json on a resume goes through here."""
    path = Path(str(out)) / "config.json"
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f"--resume: {path} is unreadable ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("config"), dict):
        if not isinstance(data, dict):
            shape = f"it is a JSON {_json_kind(data)}"
        else:
            shape = f"its 'config' is a JSON {_json_kind(data['config'])}" if "config" in data else "it has no 'config'"
        raise ValueError(
            f"--resume: {path} is not a run's config.json (a JSON object with the run's settings under 'config'; "
            f"{shape}); restore it, or start a new run"
        )
    return data


def check_resumed_seed(cfg: TrainConfig) -> None:
    """A resume continues the run's own seed (config.json's ``config.seed``; its training episodes and the
    model's randomness follow it): another one is refused (a ValueError naming both), so that the run's record
    stays true."""
    data = read_run_config(cfg.out)
    before = None if data is None else data["config"].get("seed")
    if before is not None and before != cfg.seed:
        raise ValueError(
            f"--resume: the run in {cfg.out} trains with seed {before!r}; it cannot continue with seed {cfg.seed!r} "
            "(leave --seed out to keep the run's, or start a new run)"
        )


def _json_kind(value: Any) -> str:
    """The JSON name of a parsed value's kind (object, array, string, number, boolean, null)."""
    kinds = ((bool, "boolean"), (dict, "object"), (list, "array"), (str, "string"), (int | float, "number"))
    return next((name for kind, name in kinds if isinstance(value, kind)), "null")


def resumed_env_kwargs(cfg: TrainConfig) -> dict[str, Any]:
    """A resume continues on the run's own env: the env kwargs in its config.json (e.g. the base's gains,
    ``controller_kwargs``, or a reward weight) that ``cfg`` does not give are the run's; one that ``cfg`` gives
    with another value is refused (a ValueError naming it); ``cfg``'s others are added."""
    path = Path(str(cfg.out)) / "config.json"
    try:
        before = json.loads(path.read_text())["config"].get("env_kwargs") or {}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return cfg.env_kwargs  # no run yet (agents.training names an unreadable config.json)
    merged = dict(before)
    for key, value in cfg.env_kwargs.items():
        if key in RESUME_FIXED and key not in before:
            raise ValueError(
                f"--resume: the run in {cfg.out} trains at the env's default {key}; it cannot continue with "
                f"{key}={as_json(value)!r:.200} (leave the option out, or start a new run)"
            )
        if key in before and as_json(value) != as_json(before[key]):
            raise ValueError(
                f"--resume: the run in {cfg.out} trains with {key}={as_json(before[key])!r:.200}; it cannot continue "
                f"with {key}={as_json(value)!r:.200} (leave the option out to keep the run's, or start a new run)"
            )
        merged[key] = value
    return merged


RESUME_FIXED = ("residual_scale",)
"""Env kwargs a resume may not add to a run made without them (the policy was trained at the default)."""


def resumed_overrides(cfg: TrainConfig) -> dict[str, Any]:
    """A resume keeps the run's hyperparameter overrides (config.json's; the saved model holds their values): none
    given takes the run's; other ones are refused (a ValueError naming them)."""
    path = Path(str(cfg.out)) / "config.json"
    try:
        before = json.loads(path.read_text())["config"].get("hyperparams_overrides") or {}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return cfg.hyperparams_overrides
    if cfg.hyperparams_overrides and as_json(cfg.hyperparams_overrides) != as_json(before):
        raise ValueError(
            f"--resume: the run in {cfg.out} trains with the hyperparameters {as_json(before)!r:.200} over its YAML; "
            f"it cannot continue with {as_json(cfg.hyperparams_overrides)!r:.200} (the saved model keeps its own: "
            "leave --agent-tuning out, or start a new run)"
        )
    return dict(before)


def recorded_version(cfg: TrainConfig) -> str:
    """The env version of the run in ``cfg.out``: its config.json's (a run made before versions trained on v0)."""
    data = read_run_config(cfg.out)
    if data is None:
        return "v1"  # no run yet
    env_id = str(data.get("env_id", ""))
    return "v1" if env_id.endswith("-v1") else "v0"


def check_resumable_base(cfg: TrainConfig) -> None:
    """A run made before ``base`` named its controller has base "vdc-nal" and no controller in its env_kwargs, and
    ran the residual env's default, vdc-nal-robust: resuming it under today's names would switch the law (or be
    refused as another base), so it is refused here with the reason."""
    data = read_run_config(cfg.out)  # a ValueError naming the file if it is not a run's config.json
    if data is None:
        return
    before = data["config"]
    if before.get("base") == "vdc-nal" and "controller" not in (before.get("env_kwargs") or {}):
        raise ValueError(
            f"--resume: the run in {cfg.out} was made when --base vdc-nal meant the residual env with its default "
            "controller, vdc-nal-robust (its config.json names no controller); it cannot be resumed under the "
            "names of this version: start a new run (--base vdc-nal-robust is what it trained on)"
        )


def read_hyperparams_file(env_id: str, path: str | None = None) -> tuple[dict[str, Any], str]:
    """The parsed YAML file (bundled one for ``env_id`` if ``path`` is None) and the name to cite it by."""
    if path is None:
        file_id = env_id  # one file per registered id (the v1 and v2 files hold v0's values: the same spaces)
        where = f"agents/hyperparams/{file_id}.yml"
        try:
            text = resources.files("agents").joinpath("hyperparams", f"{file_id}.yml").read_text()
        except FileNotFoundError:
            raise ValueError(f"no bundled hyperparameters for {env_id} ({where}); pass a YAML file") from None
    else:
        where = str(path)
        try:
            text = Path(path).read_text()
        except OSError as exc:
            raise ValueError(f"hyperparameter file {where}: cannot be read ({exc.strerror or exc})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ValueError(f"hyperparameter file {where}:{at}: YAML syntax error: {problem}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ValueError(
            f"hyperparameter file {where}: the top level must be a mapping of algorithm names "
            f"{tuple(ALGOS)} to hyperparameters, got {type(data).__name__} {data!r}"
        )
    return data, where


def load_hyperparams(env_id: str, algo: str, path: str | None = None) -> dict[str, Any]:
    """The ``algo`` section of the zoo-style YAML file for ``env_id`` (a copy; structure checked, values not)."""
    data, where = read_hyperparams_file(env_id, path)
    if algo not in data:
        raise ValueError(f"{where} has no section {algo!r}; it has {sorted(map(str, data))}")
    section = data[algo]
    if not isinstance(section, dict):
        raise ValueError(
            f"{where}: section {algo!r} must be a mapping of hyperparameter names to values, "
            f"got {type(section).__name__} {section!r}"
        )
    return dict(section)


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_num(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


# key -> (check, what is allowed); checks of the values SB3 takes as plain numbers
_RANGES: dict[str, tuple[Any, str]] = {
    "n_timesteps": (lambda v: _is_int(v) and v >= 1, "an integer >= 1"),
    "n_envs": (lambda v: _is_int(v) and v >= 1, "an integer >= 1"),
    "normalize": (lambda v: isinstance(v, bool), "true or false"),
    "buffer_size": (lambda v: _is_int(v) and v > 0, "an integer > 0"),
    "batch_size": (lambda v: _is_int(v) and v > 0, "an integer > 0"),
    "learning_starts": (lambda v: _is_int(v) and v >= 0, "an integer >= 0"),
    "learning_rate": (lambda v: _is_num(v) and v > 0, "a number > 0"),
    "gamma": (lambda v: _is_num(v) and 0 < v <= 1, "a number in (0, 1]"),
    "tau": (lambda v: _is_num(v) and 0 < v <= 1, "a number in (0, 1]"),
    "gae_lambda": (lambda v: _is_num(v) and 0 <= v <= 1, "a number in [0, 1]"),
    "train_freq": (lambda v: _is_int(v) and v >= 1, "an integer >= 1"),
    "gradient_steps": (lambda v: _is_int(v) and (v >= 1 or v == -1), "an integer >= 1 (or -1)"),
    "n_steps": (lambda v: _is_int(v) and v >= 1, "an integer >= 1"),
    "n_epochs": (lambda v: _is_int(v) and v >= 1, "an integer >= 1"),
    "clip_range": (lambda v: _is_num(v) and v > 0, "a number > 0"),
    "max_grad_norm": (lambda v: _is_num(v) and v > 0, "a number > 0"),
    "vf_coef": (lambda v: _is_num(v) and v >= 0, "a number >= 0"),
    "policy_delay": (lambda v: _is_int(v) and v >= 1, "an integer >= 1"),
    "target_noise_clip": (lambda v: _is_num(v) and v >= 0, "a number >= 0"),
    "target_policy_noise": (lambda v: _is_num(v) and v >= 0, "a number >= 0"),
    "use_sde": (lambda v: isinstance(v, bool), "true or false"),
    "policy_kwargs": (lambda v: isinstance(v, dict), "a mapping"),
    "ent_coef": (
        lambda v: (_is_num(v) and v >= 0) or (isinstance(v, str) and (v == "auto" or v.startswith("auto_"))),
        "a number >= 0, 'auto' or 'auto_<initial value>'",
    ),
    "action_noise": (
        lambda v: (
            isinstance(v, dict)
            and v.get("type", "normal") in ("normal", "ornstein-uhlenbeck")
            and _is_num(v.get("sigma", 0.1))
            and v.get("sigma", 0.1) > 0
            and set(v) <= {"type", "sigma"}
        ),
        "a mapping {type: normal | ornstein-uhlenbeck, sigma: number > 0}",
    ),
}


def constructor_arguments(algo: str) -> set[str]:
    """The keyword arguments the SB3 class of ``algo`` accepts."""
    return set(inspect.signature(ALGOS[algo].__init__).parameters) - {"self", "env", "policy", "args", "kwargs"}


def validate_hyperparams(
    hp: dict[str, Any], algo: str, where: str, timesteps: int | None = None, n_envs: int | None = None
) -> None:
    """Raise one ValueError listing every problem of the ``algo`` section ``hp`` of the file ``where``.

    ``timesteps``/``n_envs``: the values the run will use when they override the file's.
    """
    problems: list[str] = []
    allowed = constructor_arguments(algo) | set(SPECIAL_KEYS)
    for key, value in hp.items():
        if not isinstance(key, str) or key not in allowed:
            problems.append(f"{key!r}: not a {ALGOS[algo].__name__} hyperparameter (allowed: {sorted(allowed)})")
            continue
        if key in ("seed", "device", "tensorboard_log", "verbose", "_init_setup_model"):
            problems.append(f"{key!r}: set by the training script, not by the YAML file")
            continue
        if key == "policy":
            names = sorted(getattr(ALGOS[algo], "policy_aliases", {}))
            if value not in names:
                problems.append(f"policy: must be one of {names}, got {value!r}")
        elif key in _RANGES:
            check, what = _RANGES[key]
            if not check(value):
                problems.append(f"{key}: must be {what}, got {value!r}")
    total = timesteps if timesteps is not None else hp.get("n_timesteps", 100_000)
    starts = hp.get("learning_starts")
    if _is_int(starts) and _is_int(total) and "learning_starts" in constructor_arguments(algo) and starts >= total:
        problems.append(
            f"learning_starts: {starts} must be < the run's timesteps ({total}); the run would save an untrained "
            f"model: give more timesteps (--timesteps), or fewer learning_starts (train_residual.py "
            f"--learning-starts N, or learning_starts in {where})"
        )
    n = n_envs if n_envs is not None else hp.get("n_envs", 1)
    bs, steps = hp.get("batch_size"), hp.get("n_steps")
    if algo == "ppo" and _is_int(bs) and _is_int(steps) and _is_int(n) and bs > steps * n:
        problems.append(f"batch_size: {bs} must be <= n_steps·n_envs ({steps}·{n})")
    if problems:
        raise ValueError(f"{where}, section {algo!r}: " + "; ".join(problems))


def check_hyperparams_file(
    env_id: str,
    algo: str,
    path: str | None,
    timesteps: int | None,
    n_envs: int | None,
    overrides: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Load and validate: every top-level key is an algorithm name, and the ``algo`` section (with ``overrides``,
    the command line's values, replacing the file's) is valid."""
    data, where = read_hyperparams_file(env_id, path)
    unknown = [k for k in data if k not in ALGOS]
    if unknown:
        raise ValueError(f"{where}: unknown algorithm section(s) {unknown}; allowed: {tuple(ALGOS)}")
    hp = {**load_hyperparams(env_id, algo, path), **(overrides or {})}
    validate_hyperparams(hp, algo, where, timesteps, n_envs)
    return hp
