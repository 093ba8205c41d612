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


# ---- the strapped wearer (ExoArm-v1) ---------------------------------------------------------------------------


def _v1_people(label: str, seeds=range(4)) -> list[tuple[dict, object]]:
    from exo_gym.experiments.generalisation import V1_CONDITIONS

    c = V1_CONDITIONS[label]
    env = gym.make("ExoArmResidual-v1", human=c["human"], human_options=c["human_options"])
    out = []
    for s in seeds:
        info = env.reset(seed=s)[1]["human"]
        out.append((info, env.unwrapped.human.motor))
    env.close()
    return out


def test_v1_conditions_draw_people_outside_the_strapped_wearers_training_ranges():
    from exo_gym.strapped.motor import FEMALE_STRENGTH, STIFFNESS_BASE, STRENGTH_MALE, MotorRanges
    from exo_gym.strapped.params import StrappedRanges

    trained_motor, trained = MotorRanges(), StrappedRanges()
    for info, _ in _v1_people("heavy person (100–130 kg)"):
        assert 100.0 <= info["body_mass_kg"] <= 130.0 and info["body_mass_kg"] > trained.body_mass_range[1]
    for info, _ in _v1_people("misaligned cuffs (20–40 mm)"):
        assert trained.misalignment_mm[1] <= info["shoulder_misalignment_mm"] <= 40.0
    for _, motor in _v1_people("stiff arm (stiffness × 4–8)"):
        scale = motor.stiffness / STIFFNESS_BASE
        assert np.allclose(scale, scale[0]) and trained_motor.stiffness_scale[1] <= scale[0] <= 8.0
    for info, motor in _v1_people("weak person (strength × 0.3–0.75)"):
        scale = motor.strength / (STRENGTH_MALE * (1.0 if info["sex"] == "male" else FEMALE_STRENGTH))
        assert np.allclose(scale, scale[0]) and 0.3 <= scale[0] <= trained_motor.strength_scale[0]
    assert {i["intent"] for i, _ in _v1_people("relaxed arm (hangs in its cuffs)")} == {"relaxed"}


class TunedZero:
    """A zero residual over VDC-NAL at given gains on ExoArmResidual-v1: it must equal that point alone."""

    env_id = "ExoArmResidual-v1"
    info = {"agent": "zero"}

    def __init__(self, gains: dict):
        self.env_kwargs = {"controller": "vdc-nal", "controller_kwargs": gains}

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.zeros(7, dtype=np.float32), state


def test_tuned_rows_the_agents_base_and_the_improvement_intervals(tmp_path):
    """A wearable point folder gives a row per point; the agents' base at those gains is that row (no copy); the
    improvement of a zero residual over its own base is 0 on every episode, and over another row it is the
    per-episode improvement_pct."""
    import json

    from exo_gym.experiments.generalisation import V1_CONDITIONS, base_rows, improvements, tuned_rows
    from exo_gym.experiments.statistics import improvement_pct

    gains = {"K_B": 5.0, "k_a": 0.2}
    points = tmp_path / "points"
    points.mkdir()
    (points / "vdc-nal.json").write_text(
        json.dumps({"wearable_point": {"controller": "vdc-nal", "controller_kwargs": gains}})
    )
    (points / "pd-gravity.json").write_text(
        json.dumps({"wearable_point": {"controller": "pd-gravity", "controller_kwargs": {"kp": 200.0}}})
    )
    tuned = tuned_rows(str(points))
    assert sorted(tuned) == ["pd-gravity (tuned)", "vdc-nal (tuned)"]
    agents = {"zero (seed0)": TunedZero(gains), "zero (seed1)": TunedZero(gains)}
    extra, base = base_rows(agents, tuned)
    assert extra == {} and base == "vdc-nal (tuned)"
    conds = {k: V1_CONDITIONS[k] for k in ("default (follow, trained on)", "relaxed arm (hangs in its cuffs)")}
    out = evaluate_conditions(agents, ("vdc-nal",), conds, episodes=2, episode_duration=0.2, tuned=tuned)
    imp = improvements(out, list(agents))
    for cond, rows in out.items():
        assert sorted(rows) == sorted(["vdc-nal", "pd-gravity (tuned)", "vdc-nal (tuned)", *agents])
        for metric in ("pos", "ori", "force"):
            assert imp[cond]["vdc-nal (tuned)"][metric]["iqm"] == pytest.approx(0.0, abs=1e-6)
        ref = np.array([m["pos_rmse_mm"] for m in rows["vdc-nal"]["per_episode"]])
        mine = np.array([m["pos_rmse_mm"] for m in rows["zero (seed0)"]["per_episode"]])
        assert imp[cond]["vdc-nal"]["pos"]["mean"] == pytest.approx(np.mean(improvement_pct(mine, ref)))
    (points / "bad.json").write_text("{}")
    with pytest.raises(ValueError, match="not a wearable point"):
        tuned_rows(str(points))
    with pytest.raises(ValueError, match="not a folder"):
        tuned_rows(str(tmp_path / "missing"))
