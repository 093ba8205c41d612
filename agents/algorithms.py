"""The RL algorithm registry: one mapping from the names the CLI and YAML files use to the algorithm classes.

A new algorithm is one ``AlgoSpec`` here (plus its hyperparameters in ``agents/hyperparams/<env>.yml``). The
classes are imported when a name is first looked up (``ALGOS[name]``), so that naming the algorithms costs no
import of torch or JAX, and an optional library that is missing fails only the algorithms that need it, with
the command that installs it (``AlgorithmUnavailable``, a ``ValueError``: the CLI prints it as one error line).

- ``sac``, ``td3``, ``ppo``: stable-baselines3 (PyTorch).
- ``sac-lite``: SB3's SAC with fewer gradient steps per env step (its YAML section sets ``train_freq`` and
  ``gradient_steps``; the bundled files: one update of a 256 batch every 4 env steps instead of every step).
- ``sbx-sac``, ``sbx-crossq``, ``sbx-tqc``: SBX (the ``sbx-rl`` package, the SB3 team's JAX port;
  ``pip install 'exo-gym[fast]'``). Same API, ``save``/``load`` and replay buffers as SB3, so they train, save,
  load and resume through the same code. Its first update of a run compiles the networks (XLA, some seconds).
  The XLA CPU backend is limited to one thread (like ``torch.set_num_threads(1)`` for SB3) unless ``XLA_FLAGS``
  is already set when the first SBX algorithm is looked up.
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

SBX_VERSION = "0.28.0"
"""The SBX release the ``fast`` extra pins (pyproject.toml)."""

XLA_SINGLE_THREAD = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
"""``XLA_FLAGS`` set before JAX is first imported for an SBX algorithm (unless the user set their own)."""


class AlgorithmUnavailable(ValueError):
    """An algorithm whose library is not installed: the message names the package and the install command."""


@dataclass(frozen=True)
class AlgoSpec:
    """Where an algorithm's class lives and what installs it."""

    module: str
    cls: str
    library: str  # what the user would call it
    install: str  # the command that installs it
    summary: str


_SB3 = ("stable-baselines3", "pip install stable-baselines3")
_SBX = ("SBX (the sbx-rl package)", f"pip install 'exo-gym[fast]' (or pip install sbx-rl=={SBX_VERSION})")

SPECS: dict[str, AlgoSpec] = {
    "sac": AlgoSpec("stable_baselines3", "SAC", *_SB3, "SB3 SAC, one gradient step per env step"),
    "td3": AlgoSpec("stable_baselines3", "TD3", *_SB3, "SB3 TD3"),
    "ppo": AlgoSpec("stable_baselines3", "PPO", *_SB3, "SB3 PPO"),
    "sac-lite": AlgoSpec("stable_baselines3", "SAC", *_SB3, "SB3 SAC, fewer gradient steps per env step"),
    "sbx-sac": AlgoSpec("sbx", "SAC", *_SBX, "SBX (JAX) SAC"),
    "sbx-crossq": AlgoSpec("sbx", "CrossQ", *_SBX, "SBX (JAX) CrossQ: batch renormalisation, no target networks"),
    "sbx-tqc": AlgoSpec("sbx", "TQC", *_SBX, "SBX (JAX) TQC: truncated quantile critics"),
}
"""Algorithm name → where its class is."""

ALGO_NAMES: tuple[str, ...] = tuple(SPECS)


def _import_class(name: str) -> type:
    spec = SPECS[name]
    if spec.module == "sbx" and "jax" not in sys.modules:
        os.environ.setdefault("XLA_FLAGS", XLA_SINGLE_THREAD)
    try:
        module = importlib.import_module(spec.module)
    except ImportError as exc:
        raise AlgorithmUnavailable(
            f"algorithm {name!r} ({spec.summary}) needs {spec.library}, which cannot be imported ({exc}): "
            f"{spec.install}"
        ) from None
    return getattr(module, spec.cls)


def is_available(name: str) -> bool:
    """Whether ``name``'s library can be imported (imports it)."""
    try:
        ALGOS[name]
    except AlgorithmUnavailable:
        return False
    return True


class _Registry(Mapping[str, type]):
    """Name → class, importing each class at its first lookup; ``in``, ``len`` and iteration import nothing."""

    def __init__(self) -> None:
        self._classes: dict[str, type] = {}

    def __getitem__(self, name: str) -> type:
        if name not in SPECS:
            raise KeyError(name)
        if name not in self._classes:
            self._classes[name] = _import_class(name)
        return self._classes[name]

    def __contains__(self, name: Any) -> bool:
        return name in SPECS

    def __iter__(self) -> Iterator[str]:
        return iter(SPECS)

    def __len__(self) -> int:
        return len(SPECS)

    def __repr__(self) -> str:
        return f"ALGOS({', '.join(SPECS)})"


ALGOS: Mapping[str, type] = _Registry()
"""Algorithm name → class (rl-baselines3-zoo's ``ALGOS``), imported on first lookup."""
