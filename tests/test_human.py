"""The simulated wearer: payload from de Leva, intent wrench statistics, modes."""

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import exo_gym  # noqa: F401
from controllers.trajectory import CartesianTarget
from exo_gym.human import DE_LEVA, Human, HumanConfig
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
    # 75 kg male: DESIGN.md's 2.03 / 1.22 / 0.46 kg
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


def _standalone_human(seed, **options):
    m = load_model()
    h = Human(m, "intent", HumanConfig(intent="follow", **options))
    still = CartesianTarget(np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(6), np.zeros(6))
    h.reset(np.random.default_rng(seed), desired=lambda t: still)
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
