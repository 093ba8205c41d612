"""The simulated wearer: payload from de Leva, intent wrench statistics, modes, the intent registry, and the
pre-refactor values of the draws, the wrench and an episode, held within round-off budgets."""

import json
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from roundoff import assert_within, kernel_rtol, loop_rtol

import exo_gym  # noqa: F401
from controllers.trajectory import PoseTrajectory
from exo_gym.human import DE_LEVA, INTENTS, FollowIntent, Human, HumanConfig, Intent, LeadIntent, RandomIntent
from exo_gym.model import load_model


def _make(**kw):
    return gym.make("ExoArm-v0", **kw).unwrapped


def test_payload_follows_drawn_body_mass():
    env = _make()
    m = env.model
    sexes = set()
    for seed in range(12):
        env.reset(seed=seed)
        p = env.human.params
        sexes.add(p.sex)
        assert 47.0 <= p.body_mass <= 100.0
        table = DE_LEVA[p.sex]
        masses = m.body_mass[env.human.body_ids]
        np.testing.assert_allclose(masses, table["mass_fraction"] * p.body_mass, rtol=1e-12)
        lengths = p.segment_length / table["length"]
        assert np.all((lengths >= 0.9) & (lengths <= 1.1))
        np.testing.assert_allclose(m.body_ipos[env.human.body_ids][:, 2], table["com_fraction"] * p.segment_length)
        assert np.all(m.body_inertia[env.human.body_ids] > 0)
    assert sexes == {"male", "female"}
    # 75 kg male: docs/design.md §5's 2.03 / 1.22 / 0.46 kg
    np.testing.assert_allclose(DE_LEVA["male"]["mass_fraction"] * 75.0, [2.03, 1.22, 0.46], atol=0.01)
    env.close()


def test_payload_changes_the_dynamics():
    env = _make(human="passive")
    env.reset(seed=0)
    heavy = env.model.body_subtreemass[1]
    env.human.restore_model()
    env.model.body_mass[env.human.body_ids] = 0.0
    mujoco.mj_setConst(env.model, mujoco.MjData(env.model))
    assert heavy > env.model.body_subtreemass[1] + 1.0
    env.close()


def _rollout_wrenches(env, seed, n):
    env.reset(seed=seed)
    a = np.zeros(7, dtype=np.float32)
    return np.array([env.step(a)[4]["human_wrench"] for _ in range(n)])


@pytest.mark.parametrize("mode", ["none", "passive"])
def test_no_wrench_without_intent(mode):
    env = _make(human=mode)
    w = _rollout_wrenches(env, 3, 50)
    assert np.all(w == 0.0)
    assert np.all(env.data.qfrc_applied == 0.0)
    masses = env.model.body_mass[env.human.body_ids]
    assert np.all(masses == 0.0) if mode == "none" else np.all(masses > 0.2)
    env.close()


def test_intent_wrench_bounded_and_nonzero():
    env = _make()
    for seed in (0, 1):
        w = _rollout_wrenches(env, seed, 300)
        f, n = np.linalg.norm(w[:, :3], axis=1), np.linalg.norm(w[:, 3:], axis=1)
        assert f.max() <= 50.0 + 1e-9 and n.max() <= 3.0 + 1e-9
        assert f.mean() > 0.1
    env.close()
    env = _make(human_options={"max_force": 2.0, "max_torque": 0.1, "stiffness_range": (1000.0, 1000.0)})
    w = _rollout_wrenches(env, 0, 200)
    assert np.linalg.norm(w[:, :3], axis=1).max() <= 2.0 + 1e-9
    assert np.linalg.norm(w[:, 3:], axis=1).max() <= 0.1 + 1e-9
    assert np.linalg.norm(w[:, :3], axis=1).max() > 1.9
    env.close()


@dataclass
class StillTask:
    """A task whose desired motion is to hold the handle at the origin (what the intents read of a task)."""

    trajectory: PoseTrajectory = PoseTrajectory(
        np.zeros((2, 3)), np.array([[1.0, 0, 0, 0]] * 2), np.array([1.0]), np.array([20.0])
    )
    episode_duration: float = 20.0

    def draw_waypoints(self, rng, q0, duration):
        return self.trajectory, np.zeros((2, len(q0)))


def _standalone_human(seed, **options):
    m = load_model()
    h = Human(m, "intent", HumanConfig(intent="follow", **options))
    h.reset(np.random.default_rng(seed), StillTask())
    return h


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_tremor_and_noise_spectrum(seed):
    h = _standalone_human(seed)
    fs, T = 1000.0, 20.0
    t = np.arange(int(fs * T)) / fs
    w = h.disturbance(t)
    freqs = np.fft.rfftfreq(t.size, 1 / fs)
    power = (np.abs(np.fft.rfft(w[:, :3], axis=0)) ** 2).sum(axis=1)
    hi = freqs > 6.0
    peak = freqs[hi][np.argmax(power[hi])]
    assert 8.0 <= peak <= 12.0
    assert abs(peak - h.params.tremor_freq) <= 2 / T
    # the rest of the force power lies in the 1–5 Hz band
    band = (freqs >= 0.9) & (freqs <= 5.1)
    tremor = np.abs(freqs - h.params.tremor_freq) < 0.2
    assert power[band | tremor].sum() > 0.99 * power.sum()
    # vector RMS of the noise matches the drawn value (tremor adds amp²/2)
    rms = np.sqrt((w[:, :3] ** 2).sum(axis=1).mean())
    expected = np.sqrt(h.params.noise_rms**2 + h.params.tremor_amp**2 / 2)
    assert abs(rms - expected) < 0.25 * expected
    # deterministic given the draw
    np.testing.assert_array_equal(w, _standalone_human(seed).disturbance(t))


def test_wrench_is_applied_at_the_handle_point():
    """The joint forces the env applied in the last substep are J_handleᵀ [f; n] of the reported wrench, with the
    Jacobian of the handle point at the state the substep started from (world frame, moment about the handle)."""
    env = _make(frame_skip=1)
    env.reset(seed=4)
    for _ in range(50):
        env.step(np.zeros(7, dtype=np.float32))
    m = env.model
    q_before = env.data.qpos.copy()
    _, _, _, _, info = env.step(np.zeros(7, dtype=np.float32))
    w = info["human_wrench"]
    assert np.linalg.norm(w[:3]) > 0.1  # the person is pushing
    scratch = mujoco.MjData(m)
    scratch.qpos[:] = q_before
    mujoco.mj_forward(m, scratch)
    jp, jr = np.zeros((3, 7)), np.zeros((3, 7))
    mujoco.mj_jacSite(m, scratch, jp, jr, env.arm.site_id)
    np.testing.assert_allclose(env.data.qfrc_applied, jp.T @ w[:3] + jr.T @ w[3:], rtol=1e-9, atol=1e-9)
    env.close()


def test_bad_human_options():
    with pytest.raises(ValueError, match="human must be one of"):
        _make(human="ghost")
    with pytest.raises(ValueError, match="intent"):
        _make(human_options={"intent": "telepathy"})
    with pytest.raises(ValueError, match="stiffness_range"):
        _make(human_options={"stiffness_range": (10.0, -1.0)})
    with pytest.raises(ValueError, match="unknown"):
        _make(human_options={"not_an_option": 1})


# --- the refactor into parts changed nothing ---------------------------------------------------------------
# tests/data/pre_refactor_human.npz holds, per "mode/intent/seed", what the PRE-REFACTOR code produced
# (exo_gym/human.py as one module, commit 5d3f2be, where Human.reset took closures `desired` / `plan_own_reach`):
# the drawn HumanParams, the env's np_random state after reset, human.wrench at fixed inputs, qpos after each of
# 300 steps of ExoArm-v0 under a fixed action sequence and info["human_wrench"] of each step. They were first
# stored as SHA-256 prefixes of the float bytes, which held one machine's round-off (OpenBLAS's kernel choice:
# 10 of 18 failed on an AVX-512 Xeon, issue 26). The values were re-recorded by `_record` below on main e565fb3
# with OPENBLAS_CORETYPE=Haswell, where the values hashed to all 18 recorded prefixes of 5d3f2be (so they are that
# commit's bits), every 5th step kept. They are compared within round-off budgets (tests/roundoff.py):
# - the rng state exactly (integers: the same draws in the same order);
# - the drawn parameters within a kernel of 64 operations (a draw scaled by de Leva's tables, a few products);
# - the wrench at fixed inputs within 512 operations (the intent's path sampled, a 6-vector of spring-damper and
#   disturbance terms, 11 noise sines);
# - qpos and the wrench along the episode within the closed loop's budget of 300 steps × 10 substeps.
REFERENCE = Path(__file__).parent / "data" / "pre_refactor_human.npz"
CASES = [
    f"{m}/{i}/{s}"
    for m, i in [("intent", x) for x in ("follow", "lead", "reach", "random")]
    + [("passive", "follow"), ("none", "follow")]
    for s in range(3)
]
_PARAM_FIELDS = (  # HumanParams' fields at commit 5d3f2be
    "body_mass",
    "damping",
    "intent",
    "mode",
    "noise_amps",
    "noise_freqs",
    "noise_phases",
    "noise_rms",
    "noise_torque_rms",
    "segment_com",
    "segment_inertia",
    "segment_length",
    "segment_mass",
    "sex",
    "stiffness",
    "time_shift",
    "tremor_amp",
    "tremor_dir",
    "tremor_freq",
    "tremor_phase",
    "wrist_damping",
    "wrist_stiffness",
)
_STEPS, _KEEP = 300, 5


def _values(mode: str, intent: str, seed: int) -> dict[str, np.ndarray]:
    env = gym.make("ExoArm-v0", human=mode, human_options={"intent": intent}).unwrapped
    env.reset(seed=seed)
    human = env.human
    out = {f"params.{k}": np.asarray(getattr(human.params, k)) for k in _PARAM_FIELDS}
    out["rng_state"] = np.asarray(json.dumps(env.np_random.bit_generator.state, sort_keys=True, default=int))
    quat = np.array([0.9, 0.1, -0.3, 0.2]) / np.linalg.norm([0.9, 0.1, -0.3, 0.2])
    pos, twist = np.array([0.3, -0.1, 1.2]), np.array([0.1, -0.2, 0.05, 0.3, -0.1, 0.2])
    out["fixed_wrench"] = np.array(
        [human.wrench(t, pos, quat, twist) for t in (0.0, 0.001, 0.1234, 1.0, 2.5005, 7.3, 10.5)]
    )
    qs, ws = [], []
    for k in range(_STEPS):
        _, _, term, trunc, info = env.step(0.3 * np.sin(0.05 * k + np.arange(7)))
        qs.append(env.data.qpos.copy())
        ws.append(info["human_wrench"])
        assert not (term or trunc)
    env.close()
    out["qpos"], out["human_wrench"] = np.array(qs), np.array(ws)
    return out


def _record(path: Path = REFERENCE) -> None:  # pragma: no cover - run by hand: python tests/test_human.py
    """Write the reference file from this checkout (only where the code is the reference: see above)."""
    arrays = {}
    for key in CASES:
        mode, intent, seed = key.split("/")
        for name, v in _values(mode, intent, int(seed)).items():
            arrays[f"{key}:{name}"] = v[_KEEP - 1 :: _KEEP] if name in ("qpos", "human_wrench") else v
    np.savez_compressed(path, **arrays)


@pytest.fixture(scope="module")
def reference():
    with np.load(REFERENCE) as z:
        return {k: z[k] for k in z.files}


@pytest.mark.parametrize("key", CASES)
def test_equal_to_the_pre_refactor_human_within_round_off(key, reference):
    mode, intent, seed = key.split("/")
    got = _values(mode, intent, int(seed))
    got["qpos"], got["human_wrench"] = (got[k][_KEEP - 1 :: _KEEP] for k in ("qpos", "human_wrench"))
    for name, value in got.items():
        want = reference[f"{key}:{name}"]
        where = f"{key}: {name}"
        if value.dtype.kind in "USO" or name == "rng_state":
            assert str(value) == str(want), f"{where} changed"
        elif name.startswith("params."):
            assert_within(value, want, kernel_rtol(64), err_msg=where)
        elif name == "fixed_wrench":
            assert_within(value, want, kernel_rtol(512), err_msg=where)
        else:  # along the closed-loop episode: the budget of the substeps up to each kept step
            substeps = 10 * np.arange(_KEEP, _STEPS + 1, _KEEP)
            for row, n, w in zip(value, substeps, want, strict=True):
                assert_within(row, w, loop_rtol(int(n)), err_msg=f"{where} after {n} substeps")


# --- intents as a registry -----------------------------------------------------------------------------------
def test_intent_registry_and_options():
    assert set(INTENTS) == {"follow", "lead", "reach", "random"}
    assert HumanConfig().intent_model() == FollowIntent(lag_range=(0.15, 0.25))
    # the old top-level keys still reach the intent that has them, others are ignored by the rest
    assert HumanConfig(lag_range=(0.1, 0.1)).intent_model() == FollowIntent(lag_range=(0.1, 0.1))
    assert HumanConfig(intent="lead", lag_range=(0.1, 0.1)).intent_model() == LeadIntent()
    rnd = HumanConfig(intent="random", lead_range=(0.2, 0.2)).intent_model()
    assert isinstance(rnd, RandomIntent) and rnd.choices[1] == LeadIntent(lead_range=(0.2, 0.2))
    assert HumanConfig(intent="lead", intent_options={"lead_range": (0.05, 0.05)}).intent_model().lead_range == (
        0.05,
        0.05,
    )
    with pytest.raises(ValueError, match="has no options"):
        HumanConfig(intent="reach", intent_options={"lag_range": (0.1, 0.2)})
    with pytest.raises(ValueError, match="lag_range"):
        HumanConfig(lag_range=(0.3, 0.1))
    with pytest.raises(ValueError, match="choice"):
        HumanConfig(intent="random", intent_options={"choices": ("follow", "telepathy")})


def test_drawn_lag_and_lead_come_from_the_intent_options():
    env = _make(human_options={"intent": "lead", "intent_options": {"lead_range": (0.2, 0.2)}})
    env.reset(seed=0)
    assert env.human.params.intent == "lead" and env.human.params.time_shift == -0.2
    traj = env.task.trajectory
    np.testing.assert_allclose(env.human.intended(1.2345).pos, traj.sample(1.2345 + 0.2).pos, rtol=0, atol=1e-12)
    env.close()
    env = _make(human_options={"intent": "random", "intent_options": {"choices": ("follow",)}})
    for seed in range(3):
        env.reset(seed=seed)
        assert env.human.params.intent == "follow" and 0.15 <= env.human.params.time_shift <= 0.25
    env.close()


@dataclass(frozen=True)
class FrozenIntent(Intent):
    """A person who holds the handle where it was at t = ``at`` of the desired motion (a test intent)."""

    name = "frozen"
    at: float = 0.0

    def motion(self, rng, task, q0, p):
        t = task.trajectory
        start = t.sample(self.at)
        hold = PoseTrajectory(np.stack([start.pos] * 2), np.stack([start.quat] * 2), np.array([1.0]), np.array([60.0]))
        return hold, 0.0


def test_a_new_intent_is_one_class_and_one_registry_line(monkeypatch):
    monkeypatch.setitem(INTENTS, "frozen", FrozenIntent)
    env = _make(human_options={"intent": "frozen", "intent_options": {"at": 0.0}})
    env.reset(seed=1)
    assert env.human.params.intent == "frozen"
    p0 = env.task.target(0.0).pos
    for t in (0.0, 0.5, 3.0):
        np.testing.assert_allclose(env.human.intended(t).pos, p0, atol=1e-12)
    env.close()


def test_payload_off_without_payload_bodies_but_wrench_applied():
    """A model without human_* bodies (the 5-DoF arm with them removed): no payload, the wrench still acts."""
    import re

    from exo_gym.model import EXO_ARM_5DOF_XML

    xml = open(EXO_ARM_5DOF_XML).read()
    xml = re.sub(r'<body name="human_[a-z_]+".*?</body>', "", xml, flags=re.S)
    m = mujoco.MjModel.from_xml_string(xml)
    assert all(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b) < 0 for b in ("human_upper_arm", "human_hand"))
    mass = m.body_mass.copy()
    h = Human(m, "intent", HumanConfig())
    assert h.body_ids.size == 0
    h.reset(np.random.default_rng(0), StillTask())
    np.testing.assert_array_equal(m.body_mass, mass)
    w = h.wrench(0.1, np.array([0.1, 0.0, 0.0]), np.array([1.0, 0, 0, 0]), np.zeros(6))
    assert np.linalg.norm(w[:3]) > 1.0


def test_payload_bodies_given_explicitly():
    m = load_model()
    h = Human(m, "passive", HumanConfig(payload_bodies={"forearm": "human_forearm"}))
    fid = m.body("human_forearm").id
    np.testing.assert_array_equal(h.body_ids, [fid])
    hand_before = m.body_mass[m.body("human_hand").id]
    p = h.reset(np.random.default_rng(2), StillTask())
    assert m.body_mass[fid] == p.segment_mass[1] and m.body_mass[m.body("human_hand").id] == hand_before
    with pytest.raises(ValueError, match="has a joint"):
        Human(m, "passive", HumanConfig(payload_bodies={"hand": "handle_link"}))
    with pytest.raises(ValueError, match="no body named"):
        Human(m, "passive", HumanConfig(payload_bodies={"hand": "nope"}))


if __name__ == "__main__":  # pragma: no cover
    _record()
