"""The muscled wearer (human_options={"wearer": "myoarm"}): MyoSuite's arm composed with the exo, strapped in, its
muscles driven by static optimisation. Skipped without the optional package myo-sim (pip install -e ".[myo]")."""

import copy

import gymnasium as gym
import mujoco
import numpy as np
import pytest

pytest.importorskip("myo_sim")

import exo_gym  # noqa: E402,F401
from exo_gym.model import _equality_problems  # noqa: E402
from exo_gym.myoarm.compose import MYO_COORDINATES, compose_myoarm  # noqa: E402
from exo_gym.myoarm.static_opt import moment_matrix, muscle_gain_bias  # noqa: E402
from exo_gym.myoarm.wearer import MYOARM_PYTHON_PATH  # noqa: E402


@pytest.fixture(scope="module")
def composed():
    return compose_myoarm("exo_arm.xml")


@pytest.fixture(scope="module")
def env():
    e = gym.make("ExoArm-v1", human_options={"wearer": "myoarm", "intent": "follow", "gravity_support": (1.0, 1.0)})
    yield e
    e.close()


def test_composition_keeps_the_exo_first_and_the_muscles(composed):
    sm, chain = composed
    m, idx = sm.model, sm.index
    assert list(idx.exo_qpos) == list(range(7)) and list(idx.exo_actuators) == list(range(7))
    assert len(chain.muscles) == 63 and m.nu == 7 + 63
    assert m.neq == 11  # MyoSuite's shoulder-girdle rhythm, kept
    assert [m.joint(int(j)).name for j in idx.human_joints] == list(MYO_COORDINATES)
    assert m.nq == 7 + 18  # the fingers rigid: 20 joints gone
    # no contact can happen: every geom is non-colliding and there is no explicit pair
    assert m.npair == 0 and not np.any((m.geom_contype != 0) | (m.geom_conaffinity != 0))
    # the exo's model check refuses equality constraints on the exo's own joints; the person's are not the exo's
    assert _equality_problems(m, list(idx.exo_link_bodies)) == []


def test_chain_satisfies_the_equalities_and_its_map_is_the_derivative(composed):
    sm, chain = composed
    m = sm.model
    d = mujoco.MjData(m)
    q7 = chain.neutral + np.array([0.7, 0.9, 0.3, 1.1, -0.2, 0.2, 0.1])
    d.qpos[chain.qpos] = chain.full(q7)
    mujoco.mj_forward(m, d)
    eq_rows = d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    assert eq_rows.sum() == 11
    np.testing.assert_allclose(d.efc_pos[eq_rows], 0.0, atol=1e-12)
    h = 1e-6
    T = chain.map_matrix(q7)
    num = np.stack([(chain.full(q7 + h * e) - chain.full(q7 - h * e)) / (2 * h) for e in np.eye(7)], axis=1)
    np.testing.assert_allclose(T, num, atol=1e-8)


def test_muscle_force_is_affine_in_activation_as_mujoco_computes_it(composed):
    sm, chain = composed
    m = sm.model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    q7 = chain.neutral + np.array([0.5, 0.6, 0.1, 0.8, 0.1, 0.0, 0.0])
    d.qpos[chain.qpos] = chain.full(q7)
    d.qvel[chain.dofs] = chain.map_matrix(q7) @ rng.normal(0.0, 0.5, 7)
    d.act[:] = rng.uniform(0.0, 1.0, m.na)
    mujoco.mj_forward(m, d)
    g, p = muscle_gain_bias(m, d, chain.muscles)
    a = d.act[m.actuator_actadr[chain.muscles]]
    np.testing.assert_allclose(g * a + p, d.actuator_force[chain.muscles], rtol=1e-12, atol=1e-9)
    # the coordinates' torque: Tᵀ of the generalized force = Tᵀ Mᵀ f
    R = chain.map_matrix(q7).T @ moment_matrix(m, d, chain.muscles, chain.dofs).T
    tau = chain.map_matrix(q7).T @ d.qfrc_actuator[chain.dofs]
    np.testing.assert_allclose(R @ d.actuator_force[chain.muscles], tau, atol=1e-9)


def test_reset_straps_in_at_rest_and_the_activations_make_the_wanted_torque(env):
    obs, info = env.reset(seed=3)
    u = env.unwrapped
    w, d, idx = u.human, u.data, u.human.index
    assert info["human"]["wearer"] == "myoarm" and info["human"]["muscles"] == 63
    # every coupling at rest: the person's sites on the exo's
    np.testing.assert_allclose(d.site_xpos[idx.human_sites], d.site_xpos[idx.exo_sites], atol=1e-9)
    # the first static optimisation: R (g a + p) = τ_desired (a voluntary intent cancels the passive force)
    a = w.last.a
    assert np.all((a >= 0.0) & (a <= 1.0))
    q7 = d.qpos[idx.human_qpos]
    R = w.chain.map_matrix(q7).T @ moment_matrix(u.model, d, w.chain.muscles, w.chain.dofs).T
    g, p = muscle_gain_bias(u.model, d, w.chain.muscles)
    np.testing.assert_allclose(R @ (g * a + p), w.tau_desired, atol=1e-4)
    assert np.max(np.abs(w.tau_desired)) > 1.0  # σ = 1: the arm's weight is held, a real torque


def test_steps_report_activations_and_stay_stable(env):
    env.reset(seed=4)
    u = env.unwrapped
    assert not u.compiled and u.compiled_reason == MYOARM_PYTHON_PATH
    for _ in range(30):
        obs, _, term, trunc, info = env.step(np.zeros(7))
        assert not term
    act = info["muscle_activation"]
    assert act.shape == (63,) and np.all((act >= 0.0) & (act <= 1.0)) and act.sum() > 0.1
    assert info["muscle_residual"].shape == (7,) and info["human_torque"].shape == (7,)
    # a person holding their arm and following: every step's wanted torque within their strength, made exactly
    assert np.max(np.abs(info["muscle_residual"])) < 1e-5
    assert set(info["interaction_wrench"]) == {"upper_arm_cuff", "forearm_cuff", "handle"}
    assert np.all(np.isfinite(obs))


def test_same_seed_same_episode(env):
    def run():
        env.reset(seed=11)
        return np.concatenate([env.step(np.full(7, 0.1))[0] for _ in range(5)])

    np.testing.assert_array_equal(run(), run())


def test_deepcopy_steps_on_identically(env):
    env.reset(seed=5)
    for _ in range(3):
        env.step(np.zeros(7))
    twin = copy.deepcopy(env.unwrapped)
    a = [env.unwrapped.step(np.full(7, 0.05))[0] for _ in range(3)]
    b = [twin.step(np.full(7, 0.05))[0] for _ in range(3)]
    np.testing.assert_array_equal(np.array(a), np.array(b))


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"wearer": "muscles"}, "wearer must be one of .*'strapped', 'myoarm'"),
        ({"wearer": "myoarm", "body_mass_range": (60, 70)}, "do not apply to the myoarm wearer"),
        ({"wearer": "myoarm", "intent": "dance"}, "intent must be one of"),
    ],
)
def test_bad_options_are_clear_errors(options, match):
    with pytest.raises(ValueError, match=match):
        gym.make("ExoArm-v1", human_options=options)


def test_rollout_records_the_effort(env):
    from exo_gym.experiments.rollout import run_episode

    log = run_episode(env, lambda obs: np.zeros(7), seed=2, max_steps=5)
    assert log.muscle_activation.shape == (5, 63)
    m = log.metrics()
    assert m["summed_activation"] == pytest.approx(float(np.mean(log.muscle_activation.sum(axis=1))))
    assert 0.0 < m["rms_activation"] <= 1.0


def test_residual_env_runs_vdc_under_the_myoarm_wearer():
    env = gym.make("ExoArmResidual-v1", human_options={"wearer": "myoarm", "intent": "reach"}, episode_duration=0.3)
    env.reset(seed=1)
    rng = np.random.default_rng(0)
    for _ in range(30):
        _, _, term, trunc, info = env.step(rng.choice([-1.0, 1.0], 7))
        assert not term, info.get("failure")
        if trunc:
            break
    assert trunc and info["min_eig_L"] > 0.0
    env.close()


@pytest.mark.slow
def test_short_soak_every_intent_and_residual():
    """The soak's cells, 1 s each: no unstable episode, no exception escaping env.step (the full soak: 10 s
    episodes, `exo-gym soak --wearer myoarm`)."""
    from exo_gym.experiments.soak import ACTIONS, INTENTS, soak_cell

    for i, intent in enumerate(INTENTS):
        for j, actions in enumerate(ACTIONS):
            r = soak_cell("nal-robust", intent, actions, 1, 40_000 + 10 * i + j, 1.0, wearer="myoarm")
            what = (intent, actions, r["failures"], r["exceptions"])
            assert r["unstable"] == 0 and r["escaped_exceptions"] == 0, what
            assert r["steps"] == 100


def test_fitted_to_the_exo_strapped_in_without_a_gap_on_twenty_seeds():
    """Issue 29's "the muscled wearer's strap gap < 5 mm at reset on 20 seeds", with the option ``fit_to_exo`` and
    the default misalignment (0–20 mm): MoBL scaled to the exo's links (upper arm × 1.032, forearm × 1.066), the exo
    fitted at the person's glenohumeral centre in the start posture, the cuffs strapped where the exo's land along
    the segments (≤ 5 cm) and the bar up to 1 cm deeper or shallower in the hand. Measured on seeds 0–19
    (``python -m pytest -s``): 0.0–1.1 mm, mean 0.2 mm (the default, MoBL as built: 10.8–47.0 mm, mean 27.2 mm,
    ``test_default_keeps_mobl_as_built_and_its_strap_gap``). The sites the strap-in moved onto the exo's sit within
    their slide limits of their places on the bones, plus the gap."""
    e = gym.make("ExoArm-v1", human_options={"wearer": "myoarm", "fit_to_exo": True}).unwrapped
    w = e.wearer
    ch, idx, m = w.chain, w.index, w.model
    assert w.fit_to_exo
    assert ch.scale["upper_arm"] == pytest.approx(1.032, abs=1e-3) and ch.scale["forearm"] == pytest.approx(
        1.066, abs=1e-3
    )
    gaps = []
    for seed in range(20):
        _, info = e.reset(seed=seed)
        gap = info["human"]["strap_gap_mm"]
        gaps.append(gap)
        d = e.data
        np.testing.assert_allclose(d.site_xpos[idx.human_sites], d.site_xpos[idx.exo_sites], atol=1e-9)
        moved = m.site_pos[idx.human_sites] - w._sites.pos  # in each site's body frame
        along = np.einsum("ci,ci->c", moved, ch.slide_axes)
        across = np.linalg.norm(moved - along[:, None] * ch.slide_axes, axis=1)
        assert np.all(np.abs(along) <= ch.slide_limits + 1e-3 * gap + 1e-9), (seed, along)
        assert np.all(across <= 1e-3 * gap + 1e-6), (seed, across)
        gh = d.xpos[idx.human_bodies["upper_arm"]]  # fitted: the shoulder centre at the exo's plus the drawn offset
        np.testing.assert_allclose(gh, d.xanchor[0] + w.params.shoulder_offset, atol=2e-4)
    print("fit_to_exo strap gaps (mm), seeds 0-19:", np.round(gaps, 1).tolist())
    assert max(gaps) < 5.0, gaps
    e.close()


def test_default_keeps_mobl_as_built_and_its_strap_gap(composed):
    """Without ``fit_to_exo`` (the ExoArm ids' muscled wearer) MoBL is composed as myo-sim builds it: every segment
    factor 1.0, its segment lengths and its muscles' length ranges exactly myo-sim's, no sliding sites; the
    strap-in is the plain IK, which leaves MoBL's misfit to the exo as the strap gap: 10.8–47.0 mm (mean 27.2) on
    seeds 0–19, measured (``python -m pytest -s``), against ``fit_to_exo``'s 0.0–1.1 mm. The sites the strap-in
    moved onto the exo's moved by exactly the gap at most (no slide)."""
    from exo_gym.myoarm.compose import SEGMENT_ENDS, myoarm_spec

    sm, chain = composed
    assert chain.scale == {"upper_arm": 1.0, "forearm": 1.0}
    assert chain.slide_axes is None and chain.slide_limits is None
    ref = myoarm_spec().compile()
    d, dr = mujoco.MjData(sm.model), mujoco.MjData(ref)
    mujoco.mj_forward(sm.model, d)
    mujoco.mj_forward(ref, dr)
    for a, b in SEGMENT_ENDS.values():
        length = np.linalg.norm(d.xpos[sm.model.body("human_" + b).id] - d.xpos[sm.model.body("human_" + a).id])
        ref_length = np.linalg.norm(dr.xpos[ref.body(b).id] - dr.xpos[ref.body(a).id])
        assert length == pytest.approx(ref_length, abs=1e-12)
    np.testing.assert_array_equal(sm.model.actuator_lengthrange[chain.muscles], ref.actuator_lengthrange)
    np.testing.assert_allclose(d.actuator_length[chain.muscles], dr.actuator_length, rtol=1e-12)

    e = gym.make("ExoArm-v1", human_options={"wearer": "myoarm"}).unwrapped
    w, idx, m = e.wearer, e.wearer.index, e.wearer.model
    assert not w.fit_to_exo
    gaps = []
    for seed in range(20):
        _, info = e.reset(seed=seed)
        assert "fit_shift_mm" not in info["human"]
        gaps.append(info["human"]["strap_gap_mm"])
        np.testing.assert_allclose(e.data.site_xpos[idx.human_sites], e.data.site_xpos[idx.exo_sites], atol=1e-9)
        moved = np.linalg.norm(m.site_pos[idx.human_sites] - w._sites.pos, axis=1)
        assert np.max(moved) <= 1e-3 * gaps[-1] + 1e-9, (seed, moved)
    print("default strap gaps (mm), seeds 0-19:", np.round(gaps, 1).tolist())
    assert min(gaps) > 10.0 and max(gaps) > 40.0, gaps
    e.close()


def test_fit_to_exo_must_be_a_bool():
    with pytest.raises(ValueError, match="'fit_to_exo' must be True or False"):
        gym.make("ExoArm-v1", human_options={"wearer": "myoarm", "fit_to_exo": "scaled"})


def test_scaled_muscles_work_at_the_unscaled_normalised_lengths():
    """With ``fit_to_exo`` the scaled segments' muscles keep MoBL's normalised lengths at qpos0 (their length ranges
    × the ratio of their path lengths, ``_rescale_length_ranges``)."""
    from exo_gym.myoarm.compose import myoarm_spec

    sm, chain = compose_myoarm("exo_arm.xml", fit_to_exo=True)
    ref = myoarm_spec().compile()
    d, dr = mujoco.MjData(sm.model), mujoco.MjData(ref)
    mujoco.mj_forward(sm.model, d)
    mujoco.mj_forward(ref, dr)
    mus = chain.muscles
    lr, lr0 = sm.model.actuator_lengthrange[mus], ref.actuator_lengthrange
    norm = (d.actuator_length[mus] - lr[:, 0]) / (lr[:, 1] - lr[:, 0])
    norm0 = (dr.actuator_length - lr0[:, 0]) / (lr0[:, 1] - lr0[:, 0])
    np.testing.assert_allclose(norm, norm0, atol=1e-9)
    assert np.max(np.abs(d.actuator_length[mus] / dr.actuator_length - 1.0)) > 0.01  # the paths did lengthen
