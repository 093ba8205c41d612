"""Issue 29's "done when" for the strapped wearer: the oracle exo leaves only the misalignment floor, a zero-torque
exo deviates the hand, the person's effort responds to assistance and resistance, and a weak and a spastic person
differ from the default one (exo_gym.leading, ExoArmTransparency-v1; figures measured by these tests' runs)."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import exo_gym  # noqa: F401
import exo_gym.leading  # noqa: F401
from exo_gym.leading.free_arm import exo_path
from exo_gym.strapped.wearer import hermite

DURATION = 3.0
OPTIONS = {"n_movements": 2}


class OracleExo:
    """Tests only: the exo driven along a joint path by exact inverse dynamics of the composed model,

        τ = M_ee (q̈_r + k_p (q_r − q) + k_d (q̇_r − q̇)) + h_e − τ_passive − τ_couplings − τ_constraint,

    M_ee the exo's block of the composed mass matrix (the person's chain is separate), h_e its bias, and the
    couplings' and the joints' friction forces of the last substep (what the exo's own sensors and model give an
    oracle). ``path="floor"``: the floor postures q_e*(t) of the free arm (``exo_gym.leading.floor``);
    ``path="joints"``: the person's free-arm joint angles copied to the exo's joints."""

    def __init__(self, path: str = "floor", kp: float = 2500.0, kd: float = 100.0) -> None:
        self.env: Any = None
        self.path, self.kp, self.kd = path, kp, kd

    def reset(self) -> None:
        w = self.env.wearer
        t = np.arange(len(w.free.q)) * w.dt
        if self.path == "floor":
            self.q, self.qd = hermite(w.floor.times, w.floor.q_exo, t)
        else:
            self.q = exo_path(w.index, w.free.q, np.zeros(w.index.n_exo))
            self.qd = exo_path(w.index, w.free.qd, np.zeros(w.index.n_exo))
        self.qdd = np.gradient(self.qd, w.dt, axis=0)
        self.M = np.zeros((self.env.model.nv, self.env.model.nv))

    def torque(self, obs: np.ndarray) -> np.ndarray:
        m, d, n = self.env.model, self.env.data, self.env.n_joints
        k = min(self.env.record.nsub, len(self.q) - 1)
        a = self.qdd[k] + self.kp * (self.q[k] - d.qpos[:n]) + self.kd * (self.qd[k] - d.qvel[:n])
        mujoco.mj_fullM(m, d, self.M)
        return self.M[:n, :n] @ a + d.qfrc_bias[:n] - d.qfrc_passive[:n] - d.qfrc_applied[:n] - d.qfrc_constraint[:n]


class ZeroExo:
    def reset(self) -> None:
        return None

    def torque(self, obs: np.ndarray) -> np.ndarray:
        return np.zeros(7)


def episode(seed: int, human: dict[str, Any] | None = None, duration: float = DURATION, **kwargs: Any) -> dict:
    """The episode metrics (``ExoArmLeadingEnv.episode_metrics``) of one ExoArmTransparency-v1 episode at zero
    action."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        env: Any = gym.make(
            "ExoArmTransparency-v1", human_options={**OPTIONS, **(human or {})}, episode_duration=duration, **kwargs
        ).unwrapped
    ll = kwargs.get("low_level_controller")
    if ll is not None and hasattr(ll, "env"):
        ll.env = env
    env.reset(seed=seed)
    while True:
        _, _, term, trunc, info = env.step(np.zeros(7))
        assert not term, info.get("failure")
        if trunc:
            break
    out = info["episode_metrics"]
    out["share_end"] = env.wearer.person_exo.share.copy()
    out["free_share_end"] = env.wearer.free.share[-1].copy()
    return out


@pytest.mark.parametrize(
    ("seed", "measured"),
    [(0, "14.18 N vs floor 14.20 N; hand 0.14 mm RMS, 0.54 mm max"), (1, "36.26 vs 36.86 N; 0.49 / 0.71 mm")],
)
def test_oracle_exo_leaves_only_the_floor(seed: int, measured: str) -> None:
    """The exo driven by exact inverse dynamics along the free arm's floor postures: RMS interaction force within
    1 N of the episode's misalignment floor and the hand within 1 mm RMS of the free arm's (2 mm at worst).
    Measured: seed 0 {14.18 N vs floor 14.20 N; 0.14 mm RMS, 0.54 mm max}, seed 1 {36.26 vs 36.86 N; 0.49, 0.71
    mm}, seed 2 {15.10 vs 15.10 N; 0.59, 1.32 mm}."""
    m = episode(seed, low_level_controller=OracleExo("floor"))
    msg = f"seed {seed}: {m} (measured {measured})"
    assert abs(m["force_above_floor_n"]) < 1.0, msg
    assert m["hand_deviation_mm"] <= 1.0 and m["hand_deviation_max_mm"] <= 2.0, msg
    assert abs(m["effort_ratio"] - 1.0) < 0.02, msg


def test_the_floor_is_below_the_joint_copy() -> None:
    """An exo that copies the person's free-arm joint angles exactly (the same oracle, the naive mapping) strains
    the misaligned straps more than the floor: measured on seed 0 22.4 N against the floor's 14.2 N, the hand
    7.1 mm RMS off the free arm's (seeds 1, 2: 4.65 and 1.23 N above the floor). The floor is what no exo posture
    removes; the joint copy is not."""
    m = episode(0, low_level_controller=OracleExo("joints"))
    assert m["force_above_floor_n"] > 3.0, m
    assert m["hand_deviation_mm"] > 2.0, m


def test_zero_torque_exo_deviates_the_hand() -> None:
    """The unpowered exo (the person carries its weight and inertia) pulls the hand off the free arm's path and
    doubles the effort: measured on seed 0 95.7 mm RMS (171 mm max), effort ratio 2.14, 13.5 N above the floor
    (seeds 1, 2: 88.4 and 317.6 mm, 1.91 and 1.95)."""
    m = episode(0, low_level_controller=ZeroExo())
    assert m["hand_deviation_mm"] > 30.0, m
    assert m["effort_ratio"] > 1.5, m
    assert m["force_above_floor_n"] > 5.0, m


def test_effort_responds_to_assistance_and_resistance() -> None:
    """50 % gravity assistance (controllers.leading.GravityAssistance, fraction 0.5 of a nominal arm's weight on
    top of the exo's own gravity and friction) lowers the person's effort against the free arm, a resisting exo
    (fraction −0.5) raises it, and the person's adapted share ŝ of their own gravity follows (below / above the
    free arm's at the episode's end, shoulder and elbow). Measured on seed 0: effort ratio 0.42 and 1.59
    (gravity-friction alone 1.00); seed 1: 0.51 and 1.47; seed 2: 0.55 and 1.74."""
    pytest.importorskip("controllers.leading")
    help_ = episode(0, controller="gravity-assistance", controller_options={"fraction": 0.5})
    resist = episode(0, controller="gravity-assistance", controller_options={"fraction": -0.5})
    assert help_["effort_ratio"] < 0.8, help_
    assert resist["effort_ratio"] > 1.2, resist
    for j in (0, 3):  # shoulder flexion, elbow
        assert help_["share_end"][j] < help_["free_share_end"][j] - 0.1, help_
        assert resist["share_end"][j] > resist["free_share_end"][j] + 0.1, resist


def _free_metrics(seed: int, condition: str) -> dict[str, float]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        env: Any = gym.make(
            "ExoArmTransparency-v1",
            human_options={**OPTIONS, "condition": condition, "floor": False},
            episode_duration=5.0,
        ).unwrapped
    env.reset(seed=seed)
    w = env.wearer
    hand = w.free.hand[:: env.frame_skip]
    return {
        "movement_time": float(w.movement_times(hand, env.dt)[0]),
        "intent_deviation_mm": 1e3 * w.intent_deviation(hand, env.dt),
    }


@pytest.mark.parametrize("seed", [0, 1])
def test_weak_and_spastic_persons_differ_from_the_default(seed: int) -> None:
    """The same draws with another condition: the weak person's first movement lasts ≥ 1.4× the default's (their
    movement times × 1.5–2.5 on strength × 0.52–0.73), and the spastic person lags their own intended hand path by
    more (the elbow flexors' stretch resistance of ≈ 2 N·m·s/rad slows every extension), > 1 mm RMS more, on the
    free arm over 5 s. Measured (first movement time s, intent deviation mm): seed 0 default 1.13, 3.70; weak 2.67,
    4.43; spastic 1.35, 9.49 — seed 1 default 1.28, 6.41; weak 2.66, 7.85; spastic 1.86, 11.11 (seed 2: default
    0.84, 8.54; weak 1.79, 7.99; spastic 1.32, 27.93)."""
    d = _free_metrics(seed, "healthy")
    weak = _free_metrics(seed, "weak")
    spastic = _free_metrics(seed, "spastic")
    msg = f"seed {seed}: default {d}, weak {weak}, spastic {spastic}"
    assert weak["movement_time"] > 1.4 * d["movement_time"], msg
    assert spastic["intent_deviation_mm"] > d["intent_deviation_mm"] + 1.0, msg
