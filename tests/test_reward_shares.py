"""The return an episode log reports is the env's: each reward term's part, summed over the steps, adds up to the
return the env paid step by step, and the shares of the terms add up to one; the headline's absolute comparison
judges an interval of differences against its margin of practical equivalence."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import exo_gym  # noqa: F401
from agents.headline_seeds import EQUIVALENCE_MARGINS, absolute_comparison, equivalence
from exo_gym.experiments.metrics import summarize
from exo_gym.experiments.rollout import run_episode
from exo_gym.reward import REWARD_TERMS


def test_the_logged_return_is_the_env_s_and_its_shares_add_up_to_one() -> None:
    env = gym.make("ExoArmResidual-v2", episode_duration=0.5, interaction_force_weight=0.01).unwrapped
    paid: list[float] = []
    rng = np.random.default_rng(3)

    def act(obs: np.ndarray) -> np.ndarray:
        return rng.uniform(-0.5, 0.5, 7).astype(np.float32)

    step = env.step

    def counting_step(a):
        out = step(a)
        paid.append(float(out[1]))
        return out

    env.step = counting_step  # type: ignore[method-assign]
    log = run_episode(env, act, seed=4)
    m = log.metrics()
    assert m["return"] == pytest.approx(sum(paid), rel=1e-12, abs=1e-12)
    parts = [m[f"return_{t.name}"] for t in REWARD_TERMS]
    assert sum(parts) == pytest.approx(m["return"], rel=1e-12)
    assert all(p <= 0.0 for p in parts) and m["return_interaction"] < 0.0  # penalties; the weight acts
    assert sum(m[f"share_{t.name}"] for t in REWARD_TERMS) == pytest.approx(1.0)
    s = summarize([log, log])
    assert s["return_mean"] == pytest.approx(m["return"]) and sum(s["reward_shares"].values()) == pytest.approx(1.0)


def test_equivalence_verdicts_against_the_margin() -> None:
    assert equivalence({"ci95": [-0.3, -0.2]}, 0.1) == "better"
    assert equivalence({"ci95": [0.2, 0.3]}, 0.1) == "worse"
    assert equivalence({"ci95": [-0.05, 0.08]}, 0.1) == "equivalent"
    assert equivalence({"ci95": [-0.2, 0.05]}, 0.1) == "inconclusive"
    assert equivalence({"ci95": [None, None]}, 0.1) == "inconclusive"


def test_absolute_comparison_is_the_difference_in_the_metric_s_unit() -> None:
    """Agents 0.01 mm below the reference on every episode: the difference is −0.01 mm, inside the encoder's
    29 µm at the handle (equivalent); 0.1 mm below is beyond it (better)."""
    ref = {"per_episode": [{"pos_rmse_mm": 1.0 + 0.1 * e} for e in range(8)]}
    margin = EQUIVALENCE_MARGINS["pos_rmse_mm"][0]
    assert 0.028 < margin < 0.03
    for delta, verdict in ((-0.01, "equivalent"), (-0.1, "better"), (0.1, "worse")):
        agents = {s: {"per_episode": [{"pos_rmse_mm": 1.0 + 0.1 * e + delta} for e in range(8)]} for s in range(3)}
        c = absolute_comparison(agents, ref)["pos_rmse_mm"]
        assert c["iqm"] == pytest.approx(delta) and c["verdict"] == verdict, c


def test_the_headline_page_shows_the_absolute_differences_and_the_reward_shares() -> None:
    from exo_gym.experiments.readme_tables import absolute_lines, reward_share_lines

    agents = {s: {"per_episode": [{"pos_rmse_mm": 0.5 + 0.01 * e - 0.1, "rms_interaction_force": 20.0 + e}
                                  for e in range(6)]} for s in range(3)}  # fmt: skip
    ref = {"per_episode": [{"pos_rmse_mm": 0.5 + 0.01 * e, "rms_interaction_force": 20.0 + e} for e in range(6)]}
    data = {
        "absolute_vs": {"ref": absolute_comparison(agents, ref)},
        "reward_shares": {"ref": {"return_mean": -6.0, "shares": {"pos": 0.5, "ori": 0.5}}, "gone": None},
        "config": {"interaction_weight": 0.0},
    }
    text = "\n".join(absolute_lines(data, "ref") + reward_share_lines(data))
    assert "-0.1000 [-0.1000, -0.1000] mm" in text and "| better |" in text  # 0.1 mm below, beyond 29 µm
    assert "+0.00 [+0.00, +0.00] N" in text and "| equivalent |" in text  # the same force, inside ±0.5 N
    assert "**In absolute units the residual agents are better than `ref` on position and equivalent" in text
    assert "| ref | -6.00 | 50.0 % | 50.0 % |" in text
    assert absolute_lines({}, "ref") == [] and reward_share_lines({"reward_shares": {}}) == []
