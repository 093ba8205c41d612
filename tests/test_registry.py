"""One registry: a new adaptation law is one class plus one line in ``controllers.registry.LAWS`` and is then a
controller of the envs (on the reference backend through "auto"); unknown names and backends are clear errors."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import exo_gym  # noqa: F401
from controllers.adaptation import NaturalAdaptationLaw
from controllers.fast import FastVDCController
from controllers.registry import LAWS, make_law, resolve_backend
from controllers.vdc import VDCController
from exo_gym.control import CONTROLLER_NAMES, check_controller_name, is_adaptive


class HalfGainNAL(NaturalAdaptationLaw):
    """The NAL with γ doubled: a law the numba kernel does not know (its own class)."""

    name = "half-gain"

    def __init__(self, gamma: float, gamma_a: float | None = None) -> None:
        super().__init__(2.0 * gamma, None if gamma_a is None else 2.0 * gamma_a)


def test_a_new_law_is_one_registry_line(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(LAWS, "half-gain", HalfGainNAL)  # the one line
    assert check_controller_name("vdc-half-gain") == "vdc-half-gain" and is_adaptive("vdc-half-gain")
    env = gym.make("ExoArmResidual-v0", controller="vdc-half-gain", episode_duration=0.05).unwrapped
    assert isinstance(env.controller, VDCController) and env.controller.law.gamma == 20.0  # auto → reference
    env.reset(seed=0)
    for _ in range(5):
        _, _, terminated, _, info = env.step(np.zeros(7, np.float32))
        assert not terminated and info["min_eig_L"] > 0
    with pytest.raises(ValueError, match="FastVDCController supports"):
        gym.make("ExoArmResidual-v0", controller="vdc-half-gain", controller_backend="fast")


def test_backends_and_names() -> None:
    assert resolve_backend("auto", make_law("nal", gamma=10.0)) == "fast"
    assert resolve_backend("auto", make_law("nal-robust", gamma=10.0)) == "fast"
    env = gym.make("ExoArmResidual-v0", episode_duration=0.05).unwrapped
    assert isinstance(env.controller, FastVDCController) and env.controller_name == "vdc-nal-robust"
    with pytest.raises(ValueError, match="backend must be one of"):
        resolve_backend("gpu", make_law("fixed"))
    with pytest.raises(ValueError, match="unknown adaptation law"):
        make_law("rls")
    with pytest.raises(ValueError, match="invalid gains"):
        make_law("nal", gama=10.0)
    assert CONTROLLER_NAMES[:4] == ("vdc-nal", "vdc-nal-robust", "vdc-projection", "vdc-fixed")
    assert not is_adaptive("vdc-fixed") and not is_adaptive("pd-gravity") and is_adaptive("vdc-projection")
