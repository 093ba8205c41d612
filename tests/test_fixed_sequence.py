"""v0 and v1 are unchanged by the v2 hardware, the step contract and the option checks (issues 28 and 30): the
return and the last observation of a fixed action sequence (2 s, seed 7, both paths) equal what main e565fb3 gave,
within the closed loop's round-off budget of its 2000 substeps (tests/roundoff.py). Recorded by running the
sequence below on a worktree of e565fb3, where it also equalled this code bit for bit on the recording machine."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from roundoff import assert_within, isclose_within, loop_rtol

import exo_gym  # noqa: F401

REFERENCE = json.loads((Path(__file__).parent / "data" / "fixed_sequence_e565fb3.json").read_text())


@pytest.mark.parametrize("key", sorted(REFERENCE))
def test_a_fixed_action_sequence_returns_what_it_did_before(key: str) -> None:
    env_id, path = key.split("/")
    env = gym.make(env_id, episode_duration=2.0, compiled=path == "compiled").unwrapped
    env.reset(seed=7)
    rng = np.random.default_rng(3)
    ret, k = 0.0, 0
    for k in range(200):
        a = (0.3 * np.sin(0.05 * k + np.arange(7)) + 0.1 * rng.uniform(-1, 1, 7)).astype(np.float32)
        obs, r, term, trunc, _ = env.step(a)
        ret += r
        if term or trunc:
            break
    env.close()
    want = REFERENCE[key]
    assert k + 1 == want["steps"]
    rtol = loop_rtol(10 * want["steps"])
    assert isclose_within(ret, want["return"], rtol, floor=abs(want["return"])), (ret, want["return"])
    assert_within(obs, np.array(want["obs"]), rtol, err_msg=key)
