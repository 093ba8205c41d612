"""Generalisation conditions: each reaches the person it names, and every row of a condition runs the same episodes."""

import gymnasium as gym
import numpy as np
import pytest

import exo_gym  # noqa: F401  (registers the envs)
from exo_gym.experiments.generalisation import CONDITIONS, agent_label, evaluate_conditions, improvement_over


def _draws(label: str, seeds=range(4)) -> list[dict]:
    c = CONDITIONS[label]
    env = gym.make("ExoArmResidual-v0", human=c["human"], human_options=c["human_options"])
    out = [env.reset(seed=s)[1]["human"] for s in seeds]
    env.close()
    return out


@pytest.mark.parametrize(
    ("label", "key", "lo", "hi"),
    [
        ("light person (30–47 kg)", "body_mass", 30.0, 47.0),
        ("heavy person (100–130 kg)", "body_mass", 100.0, 130.0),
        ("compliant arm (K_h 30–100 N/m)", "stiffness", 30.0, 100.0),
        ("stiff arm (K_h 1000–2000 N/m)", "stiffness", 1000.0, 2000.0),
    ],
)
def test_out_of_range_people_are_drawn_outside_the_training_ranges(label, key, lo, hi):
    from exo_gym.human.config import HumanConfig

    trained = HumanConfig()
    train_lo, train_hi = trained.body_mass_range if key == "body_mass" else trained.stiffness_range
    for d in _draws(label):
        assert lo <= d[key] <= hi
        assert not (train_lo < d[key] < train_hi)


@pytest.mark.parametrize(
    ("label", "intent"),
    [("lead intent", "lead"), ("reach intent", "reach"), ("default (follow, trained on)", "follow")],
)
def test_intent_conditions_set_the_intent(label, intent):
    assert {d["intent"] for d in _draws(label)} == {intent}


def test_payload_only_has_no_push():
    assert {d["mode"] for d in _draws("payload only (passive)")} == {"passive"}


class ZeroResidual:
    """An 'agent' on ExoArmResidual-v0 that always adds nothing: it must equal its controller alone."""

    env_id = "ExoArmResidual-v0"
    env_kwargs = {"controller": "vdc-nal-robust"}
    info = {"agent": "zero"}

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.zeros(7, dtype=np.float32), state


def test_every_row_of_a_condition_runs_the_same_episodes():
    conds = {k: CONDITIONS[k] for k in ("heavy person (100–130 kg)", "payload only (passive)")}
    out = evaluate_conditions(
        {"zero": ZeroResidual()},
        controllers=("vdc-nal-robust", "vdc-nal"),
        conditions=conds,
        episodes=2,
        seed=0,
        episode_duration=0.1,
    )
    assert list(out) == list(conds)
    for rows in out.values():
        a, b = rows["zero"], rows["vdc-nal-robust"]
        assert a["seeds"] == b["seeds"] == [0, 1]
        for ka, kb in zip(a["per_episode"], b["per_episode"], strict=True):
            assert ka["pos_rmse_mm"] == pytest.approx(kb["pos_rmse_mm"], rel=1e-9)
            assert ka["rms_human_force"] == pytest.approx(kb["rms_human_force"], rel=1e-9)
        assert improvement_over(rows, "zero", "vdc-nal-robust") == pytest.approx(0.0, abs=1e-7)
    assert out["payload only (passive)"]["zero"]["rms_human_force"] == 0.0
    # the conditions differ: the heavy person's episodes are not the passive ones
    assert (
        out["heavy person (100–130 kg)"]["vdc-nal"]["pos_rmse_mm_mean"]
        != out["payload only (passive)"]["vdc-nal"]["pos_rmse_mm_mean"]
    )


def test_labels_and_bad_arguments():
    assert agent_label("results/headline/runs/seed3/sac_residual") == "residual (seed3)"
    assert agent_label("runs/sac_001/") == "residual (sac_001)"
    with pytest.raises(ValueError, match="episodes must be >= 1"):
        evaluate_conditions({}, episodes=0)
