"""The ``Wearer`` interface (issue 27, item 1): a toy wearer registered here, and nowhere else, runs through
``gym.make``, the baseline evaluation and the soak; the env modules hold no branch on a wearer's kind; every id is
registered with the episode length the env's own truncation gives (item 4)."""

from __future__ import annotations

import ast
import inspect
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import exo_gym
from exo_gym.wearers import WEARERS, Wearer, register_wearer
from exo_gym.wearers.coupled import CoupledWearer

ENV_DIR = Path(exo_gym.__file__).parent / "envs"


class ToyWearer(Wearer):
    """A person who pushes the handle with a constant force of a random direction (drawn at reset) and ``force``
    newtons (``human_options={"force": ...}``; ``intent`` is accepted and ignored, as the soak passes it)."""

    def __init__(self, human: str = "intent", options: dict[str, Any] | None = None) -> None:
        super().__init__(human, options)
        unknown = sorted(set(self.options) - {"intent", "force"})
        if unknown:
            raise ValueError(f"unknown human_options {unknown} for the toy wearer")
        self.force = float(self.options.get("force", 2.0))
        self.direction = np.array([1.0, 0.0, 0.0])

    def attach(self, env: Any) -> None:
        self._model, self._body = env.model, env.arm.site_body_id

    def reset(self, rng, task, data, noise, n_substeps):
        m = self._model
        lo, hi = m.jnt_range.T
        qpos = np.clip(task.sample_qpos(rng) + rng.uniform(-noise, noise, size=m.nq), lo, hi)
        task.reset(rng, qpos)
        d = rng.normal(size=3)
        self.direction = d / np.linalg.norm(d)
        return qpos, np.zeros(m.nv)

    def substep(self, k, data, pos, quat, rec):
        f = self.force * self.direction
        mujoco.mj_applyFT(self._model, data, f, np.zeros(3), pos, self._body, data.qfrc_applied)
        return np.concatenate([f, np.zeros(3)])

    def summary(self) -> dict[str, Any]:
        return {"wearer": self.name, "force_n": self.force, "direction": self.direction.tolist()}


@pytest.fixture
def toy() -> Iterator[type[ToyWearer]]:
    register_wearer("toy", ToyWearer)
    yield ToyWearer
    del WEARERS["toy"]


def test_a_toy_wearer_registered_here_runs_in_gym_make(toy) -> None:
    for kwargs in ({"wearer": "toy"}, {"human_options": {"wearer": "toy", "force": 3.0}}):
        env = gym.make("ExoArm-v1", episode_duration=0.05, **kwargs)
        obs, info = env.reset(seed=0)
        u = env.unwrapped
        assert isinstance(u.wearer, toy) and u.human is u.wearer and info["human"]["wearer"] == "toy"
        assert env.action_space.shape == (7,) and obs.shape == (39,)
        steps = 0
        while True:
            obs, _, terminated, truncated, info = env.step(np.zeros(7, np.float32))
            steps += 1
            assert not terminated and np.all(np.isfinite(obs))
            if truncated:
                break
        assert steps == 5
        np.testing.assert_allclose(info["human_wrench"][:3], u.wearer.force * u.wearer.direction)
        assert "interaction_rms" not in info and info["human_at_cap"] is False
        assert not u.compiled and u.compiled_reason == Wearer.python_only_reason  # no twin: the Python path
        env.close()


def test_the_toy_wearer_runs_in_the_baseline_evaluation_and_the_soak(toy) -> None:
    from exo_gym.experiments.evaluation import evaluate_controllers
    from exo_gym.experiments.soak import soak_cell

    logs: dict[str, list] = {}
    out = evaluate_controllers(
        ["vdc-nal"], 1, 0, human_options={"wearer": "toy"}, episode_duration=0.2, progress=False, logs_out=logs
    )
    assert set(out) == {"vdc-nal"} and logs["vdc-nal"][0].info["human"]["wearer"] == "toy"
    assert not logs["vdc-nal"][0].unstable and len(logs["vdc-nal"][0].t) == 20
    cell = soak_cell("nal", "follow", "uniform", 1, 0, 0.2, "ExoArm-v1", "toy")
    assert cell["wearer"] == "toy" and cell["steps"] == 20
    assert cell["unstable"] == 0 and cell["escaped_exceptions"] == 0, cell["failures"] + cell["exceptions"]


def test_registering_checks_its_arguments_and_an_unknown_wearer_is_named() -> None:
    with pytest.raises(TypeError, match="subclass of exo_gym.wearers.Wearer"):
        register_wearer("bad", dict)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="wearer must be one of .*'payload', 'strapped', 'myoarm'"):
        gym.make("ExoArm-v1", wearer="nobody")
    assert {"payload", "strapped", "myoarm"} <= set(WEARERS)


def _code_words(path: Path) -> set[str]:
    """Every identifier, attribute and imported name of a module's code, and every string constant inside a
    condition (``if``, ``while``, a conditional expression, a comparison, ``isinstance``): what a branch on the wearer's
    or the hardware's kind would have to name (the docstrings and the ``wearer="payload"`` default are not code)."""
    tree = ast.parse(path.read_text())
    words: set[str] = set()
    conditions: list[ast.AST] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            words.add(node.id)
        elif isinstance(node, ast.Attribute):
            words.add(node.attr)
        elif isinstance(node, ast.alias):
            words.add(node.name)
        elif isinstance(node, ast.If | ast.While | ast.IfExp):
            conditions.append(node.test)
        elif isinstance(node, ast.Compare | ast.Match):
            conditions.append(node)
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "isinstance":
            conditions.append(node)
    for cond in conditions:
        for node in ast.walk(cond):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                words.add(node.value)
    return words


@pytest.mark.parametrize("module", ["exo_arm", "exo_arm_residual", "python_path", "compiled_path", "interaction"])
def test_the_env_modules_hold_no_branch_on_the_wearer_or_the_hardware(module: str) -> None:
    words = " ".join(sorted(_code_words(ENV_DIR / f"{module}.py"))).lower()
    for kind in ("payload", "strapped", "myo", "muscle", "wearer_model", "drives", "encoders", "exoarm-v2"):
        assert kind not in words, f"{module}.py names {kind!r} in its code"
    source = (ENV_DIR / f"{module}.py").read_text()
    assert "isinstance(self.wearer" not in source and ".mode ==" not in source
    assert "hardware is" not in source and "hardware_params" not in source  # the hardware is a null object or not


def test_the_strapped_and_the_muscled_wearer_share_their_draws_couplings_and_summary() -> None:
    from exo_gym.myoarm.wearer import MyoArmWearer
    from exo_gym.strapped.wearer import StrappedWearer

    for cls in (StrappedWearer, MyoArmWearer):
        assert issubclass(cls, CoupledWearer)
        # the muscled wearer's substep is CoupledWearer.substep's compiled twin (use_kernels; its Python reference is
        # the shared one, and tests/test_static_opt_twin.py holds the two equal over whole episodes)
        shared_here = ("reset", "draw_person", "couple", "summary") + (("substep",) if cls is StrappedWearer else ())
        for shared in shared_here:
            assert shared not in vars(cls), f"{cls.__name__} redefines {shared}"
    assert MyoArmWearer.substep.__doc__ and "CoupledWearer.substep" in MyoArmWearer.substep.__doc__
    assert "mode" not in vars(MyoArmWearer) and not hasattr(MyoArmWearer, "mode")  # no pretending to be strapped


@pytest.mark.parametrize("env_id", sorted(i for i in gym.registry if i.startswith("ExoArm")))
def test_every_id_registers_the_episode_length_the_env_truncates_at(env_id: str) -> None:
    spec = gym.spec(env_id)
    assert spec.max_episode_steps == exo_gym.EPISODE_STEPS == 1000
    u = gym.make(env_id).unwrapped
    assert u.config.n_episode_substeps == spec.max_episode_steps * u.frame_skip  # 10 s at 100 Hz
    u.close()


@pytest.mark.parametrize("env_id", ["ExoArm-v0", "ExoArm-v1"])
def test_an_episode_at_the_defaults_takes_max_episode_steps_and_other_durations_keep_the_env_truncation(
    env_id: str,
) -> None:
    env = gym.make(env_id).unwrapped  # the env's own truncation, without Gymnasium's TimeLimit
    env.reset(seed=1)
    steps, truncated = 0, False
    a = np.zeros(env.action_space.shape, np.float32)
    while not truncated:
        _, _, terminated, truncated, _ = env.step(a)
        steps += 1
        assert not terminated
    assert steps == gym.spec(env_id).max_episode_steps
    short = gym.make(env_id, episode_duration=0.05)
    short.reset(seed=1)
    assert [short.step(a)[3] for _ in range(5)] == [False] * 4 + [True]


def test_the_v0_modules_are_aliases() -> None:
    from exo_gym.envs import exo_arm, exo_arm_residual, exo_arm_residual_v0, exo_arm_v0

    assert exo_arm_v0.ExoArmEnv is exo_arm.ExoArmEnv
    assert exo_arm_residual_v0.ExoArmResidualEnv is exo_arm_residual.ExoArmResidualEnv
    assert len(inspect.getsource(exo_arm).splitlines()) <= 420
