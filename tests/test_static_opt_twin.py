"""The muscled wearer's numba twins (exo_gym.myoarm.static_opt_kernel) against their Python references: the
active-set solver against ``static_opt.solve_activations`` (same iterations, activations to ``TWIN_ATOL``) and
scipy's ``lsq_linear`` reference, on synthetic problems and on problems recorded from the wearer; MuJoCo's muscle
curves against ``mju_muscleGain``/``mju_muscleBias``; the moments and the couplings against ``moment_matrix`` and
``apply_couplings``; a whole episode with the twins against one with the references."""

import mujoco
import numpy as np
import pytest

from exo_gym.myoarm.static_opt import (
    MAX_ITERATIONS,
    PENALTY,
    solve_activations,
    solve_activations_reference,
)
from exo_gym.myoarm.static_opt_kernel import (
    TWIN_ATOL,
    TWIN_ATOL_SATURATED,
    muscle_bias,
    muscle_gain,
    solve_activations_into,
)


def _arm_like(rng: np.random.Generator, k: int = 7, m: int = 63) -> np.ndarray:
    """(k, m) torques per unit activation of an arm's muscles: each crosses 1–3 coordinates, 0.5–30 N·m, every
    coordinate with muscles both ways (as tests/test_static_opt.py's)."""
    A = np.zeros((k, m))
    for j in range(m):
        rows = rng.choice(k, size=rng.integers(1, 4), replace=False)
        A[rows, j] = rng.uniform(0.5, 30.0, size=len(rows)) * rng.choice([-1.0, 1.0], size=len(rows))
    for r in range(k):
        A[r, r] = abs(A[r, r]) + 5.0
        A[r, k + r] = -abs(A[r, k + r]) - 5.0
    return A


def _compiled(A: np.ndarray, b: np.ndarray, start: np.ndarray | None = None) -> tuple[np.ndarray, int, bool]:
    a = np.empty(A.shape[1])
    s = np.zeros(A.shape[1]) if start is None else start
    it, ok = solve_activations_into(A, b, PENALTY, s, start is not None, MAX_ITERATIONS, a)
    return a, it, ok


def _objective(A: np.ndarray, b: np.ndarray, a: np.ndarray) -> float:
    return 0.5 * float(a @ a) + 0.5 * PENALTY * float(np.sum((A @ a - b) ** 2))


def _assert_twin(A: np.ndarray, b: np.ndarray, start: np.ndarray | None = None, atol: float = TWIN_ATOL) -> float:
    """The compiled solver takes the Python solver's path (same iteration count) to the same activations within
    ``atol`` and the same objective (1e-10 relative); returns the largest difference of the activations."""
    py = solve_activations(A, b, start=start)
    a, it, ok = _compiled(A, b, start)
    assert ok == py.converged and it == py.iterations
    diff = float(np.max(np.abs(a - py.a)))
    assert diff <= atol
    assert np.all((a >= 0.0) & (a <= 1.0))
    assert _objective(A, b, a) == pytest.approx(_objective(A, b, py.a), rel=1e-10, abs=1e-14)
    return diff


@pytest.mark.parametrize("seed", range(12))
def test_solver_twin_on_feasible_torques_matches_python_and_scipy(seed):
    rng = np.random.default_rng(seed)
    A = _arm_like(rng)
    b = A @ rng.uniform(0.0, 0.3, size=A.shape[1])
    _assert_twin(A, b)
    a = _compiled(A, b)[0]
    # scipy's optimum: the active set (the Python solver's and the twin's alike) stops once no held muscle's
    # multiplier exceeds its round-off bound, which leaves the objective within 1e-6 of it and an activation up to
    # ~1e-3 away on a 63-muscle problem (observed on 100 random ones: 3.6e-7 and 2.6e-4)
    ref = solve_activations_reference(A, b)
    assert _objective(A, b, a) <= _objective(A, b, ref.a) * (1 + 1e-6)
    np.testing.assert_allclose(a, ref.a, atol=1e-3)
    assert np.max(np.abs(A @ a - b)) < 1e-5


@pytest.mark.parametrize("seed", range(8))
def test_solver_twin_on_infeasible_torques_matches_python_and_scipy(seed):
    rng = np.random.default_rng(200 + seed)
    A = _arm_like(rng)
    b = np.asarray(rng.normal(0.0, 400.0, size=(A.shape[0],)))  # beyond the arm: many muscles at a bound
    _assert_twin(A, b, atol=TWIN_ATOL_SATURATED)
    a = _compiled(A, b)[0]
    ref = solve_activations_reference(A, b)
    assert _objective(A, b, a) <= _objective(A, b, ref.a) * (1 + 1e-9)
    np.testing.assert_allclose(A @ a, A @ ref.a, atol=1e-4)


def test_solver_twin_beyond_strength_reaches_the_same_objective():
    """Many torques beyond the arm: where the minimiser is not unique the two solvers may part at a round-off tie
    (TWIN_ATOL_SATURATED; then one may even cycle to MAX_ITERATIONS where the other converges, and the wearer
    answers with the reference solver, as it does where both cycle), but where both converge they reach the same
    objective."""
    parted, both = 0, 0
    for seed in range(40):
        rng = np.random.default_rng(500 + seed)
        A = _arm_like(rng)
        b = np.asarray(rng.normal(0.0, 400.0, size=(A.shape[0],)))
        py = solve_activations(A, b)
        a, it, ok = _compiled(A, b)
        if ok and py.converged:
            both += 1
            assert _objective(A, b, a) == pytest.approx(_objective(A, b, py.a), rel=1e-12)
        if ok != py.converged:
            parted += 1
        elif ok:
            parted += it != py.iterations or float(np.max(np.abs(a - py.a))) > TWIN_ATOL_SATURATED
    assert both >= 35 and parted <= 2  # the ties are rare: the twin follows the Python solver's path


@pytest.mark.parametrize("seed", range(8))
def test_solver_twin_warm_started(seed):
    """Warm starts: the last solution with the torque changed slowly (the wearer's), any point of the box and
    beyond (clipped: muscles held at their bounds from the start), all at 1."""
    rng = np.random.default_rng(300 + seed)
    A = _arm_like(rng)
    b = A @ rng.uniform(0.0, 0.5, size=A.shape[1])
    prev = solve_activations(A, b).a
    _assert_twin(A, 1.02 * b, start=prev)
    _assert_twin(A, b, start=np.asarray(rng.uniform(-0.2, 1.2, size=(A.shape[1],))))
    _assert_twin(A, b, start=np.ones(A.shape[1]))


def test_solver_twin_edge_cases():
    A = _arm_like(np.random.default_rng(1))
    a, it, ok = _compiled(A, np.zeros(A.shape[0]))
    assert ok and np.array_equal(a, np.zeros(A.shape[1]))
    # one coordinate asked for 10× its strength: the pulling muscles at 1, the others at 0, as the Python solver
    rng = np.random.default_rng(3)
    A1 = np.concatenate([rng.uniform(1.0, 20.0, 12), -rng.uniform(1.0, 20.0, 9)])[None, :]
    b1 = np.array([10 * A1[0, A1[0] > 0].sum()])
    _assert_twin(A1, b1)
    a1 = _compiled(A1, b1)[0]
    np.testing.assert_array_equal(a1[A1[0] > 0], 1.0)
    np.testing.assert_array_equal(a1[A1[0] < 0], 0.0)


def _random_muscle_prm(rng: np.random.Generator) -> tuple[np.ndarray, float, float, float]:
    """A muscle's gain/bias parameters (range, force, scale, lmin, lmax, vmax, fpmax, fvmax) and length range."""
    prm = np.zeros(9)
    prm[0] = rng.uniform(0.5, 0.9)
    prm[1] = rng.uniform(1.05, 1.6)
    prm[2] = rng.choice([-1.0, rng.uniform(10.0, 2000.0)])  # −1: F₀ = scale / acc0
    prm[3] = rng.uniform(100.0, 300.0)
    prm[4] = rng.uniform(0.3, 0.7)
    prm[5] = rng.uniform(1.3, 1.9)
    prm[6] = rng.uniform(0.5, 2.0)
    prm[7] = rng.uniform(0.5, 1.5)
    prm[8] = rng.uniform(1.1, 1.6)
    lr0 = rng.uniform(0.05, 0.3)
    return prm, lr0, lr0 + rng.uniform(0.01, 0.1), rng.uniform(0.1, 50.0)


def test_muscle_curves_equal_mujoco():
    """The twins of mju_muscleGain / mju_muscleBias on lengths and velocities through every branch of FL, FV, FP
    (normalised length below lmin to past lmax, velocity below −1 to past fvmax − 1)."""
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(200):
        prm, lr0, lr1, acc0 = _random_muscle_prm(rng)
        L0 = (lr1 - lr0) / (prm[1] - prm[0])
        for _ in range(20):
            length = lr0 + L0 * (rng.uniform(prm[4] - 0.2, prm[5] + 0.4) - prm[0])
            vel = L0 * prm[6] * rng.uniform(-1.5, prm[8] + 0.5)
            lr = np.array([lr0, lr1])
            g_ref = mujoco.mju_muscleGain(length, vel, lr, acc0, prm)
            p_ref = mujoco.mju_muscleBias(length, lr, acc0, prm)
            g, p = muscle_gain(length, vel, lr0, lr1, acc0, prm), muscle_bias(length, lr0, lr1, acc0, prm)
            scale = max(abs(g_ref), abs(p_ref), 1.0)
            worst = max(worst, abs(g - g_ref) / scale, abs(p - p_ref) / scale)
    assert worst <= 1e-14


# -- on the wearer (needs myo-sim) ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def myo_env():
    pytest.importorskip("myo_sim")
    import gymnasium as gym

    import exo_gym  # noqa: F401

    env = gym.make("ExoArmResidual-v1", human_options={"wearer": "myoarm"})
    yield env
    env.close()


def _recorded_states(env, seed: int, n: int):
    """n states of an episode (random actions from ``seed``), each after an env step: the kinematics, moments and
    muscle lengths/velocities of mj_step1 are current, as at the wearer's static optimisation."""
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(n):
        env.step(rng.uniform(-0.5, 0.5, size=env.action_space.shape))
        yield env.unwrapped


def test_moments_and_muscles_equal_the_python_references(myo_env):
    from exo_gym.myoarm.static_opt import moment_matrix, muscle_gain_bias
    from exo_gym.myoarm.static_opt_kernel import coordinate_moments_into, muscle_gain_bias_into

    for u in _recorded_states(myo_env, 21, 15):
        w, m, d = u.wearer, u.model, u.data
        T = w.chain.map_matrix(d.qpos[w.index.human_qpos])
        R_ref = T.T @ moment_matrix(m, d, w.chain.muscles, w.chain.dofs).T
        R = np.empty_like(R_ref)
        coordinate_moments_into(
            d.actuator_moment, d.moment_rownnz, d.moment_rowadr, d.moment_colind, w._muscles, w._dof_pos, T, R
        )
        np.testing.assert_allclose(R, R_ref, rtol=1e-13, atol=1e-15)
        g_ref, p_ref = muscle_gain_bias(m, d, w.chain.muscles)
        g, p = np.empty_like(g_ref), np.empty_like(p_ref)
        muscle_gain_bias_into(
            d.actuator_length,
            d.actuator_velocity,
            m.actuator_lengthrange,
            m.actuator_acc0,
            m.actuator_gainprm,
            m.actuator_biasprm,
            w._muscles,
            g,
            p,
        )
        np.testing.assert_allclose(g, g_ref, rtol=1e-14, atol=1e-12)
        np.testing.assert_allclose(p, p_ref, rtol=1e-14, atol=1e-12)
        assert np.any(p != 0.0) and np.all(g <= 0.0)  # some muscle stretched past its optimum; gains pull


def test_solver_twin_on_recorded_problems(myo_env):
    """The wearer's own static optimisations (its A = R diag(g), b, warm start) solved by both, and by scipy."""
    from exo_gym.myoarm.static_opt import moment_matrix, muscle_gain_bias

    worst = 0.0
    for u in _recorded_states(myo_env, 22, 25):
        w, m, d = u.wearer, u.model, u.data
        T = w.chain.map_matrix(d.qpos[w.index.human_qpos])
        tau = w.desired_torque(0, d, T)
        R = T.T @ moment_matrix(m, d, w.chain.muscles, w.chain.dofs).T
        g, p = muscle_gain_bias(m, d, w.chain.muscles)
        A, b = R * g, tau - R @ p
        worst = max(worst, _assert_twin(A, b, start=w.last.a), _assert_twin(A, b))
        a = _compiled(A, b, w.last.a)[0]
        ref = solve_activations_reference(A, b)
        assert _objective(A, b, a) <= _objective(A, b, ref.a) * (1 + 1e-9) + 1e-12
        np.testing.assert_allclose(a, ref.a, atol=1e-5)
        # the wearer's compiled step equals its Python step from the same state and warm start
        got, want = w._static_optimisation_compiled(d, T, tau), w._static_optimisation(d, T, tau)
        assert got.iterations == want.iterations and got.converged
        np.testing.assert_allclose(got.a, want.a, rtol=0.0, atol=TWIN_ATOL)
        np.testing.assert_allclose(got.residual, want.residual, rtol=0.0, atol=1e-9)
    assert worst <= TWIN_ATOL


def test_couplings_twin_equals_apply_couplings(myo_env):
    from exo_gym.stepping import SubstepRecord
    from exo_gym.strapped.coupling import apply_couplings

    for u in _recorded_states(myo_env, 23, 8):
        w, m, d = u.wearer, u.model, u.data
        if w._apply_ft is None:
            pytest.skip("MuJoCo's C API is not usable here: the wearer's couplings run in Python")
        nc = len(w.couplings)
        d.qfrc_applied[:] = 0.0
        want = apply_couplings(m, d, w.index, w.K, w.D)
        want_qfrc = d.qfrc_applied.copy()
        d.qfrc_applied[:] = 0.0
        rec = SubstepRecord(n=7, n_couplings=nc)
        rec.interaction_sq[:] = 1.0
        handle = w.substep(1, d, np.zeros(3), np.zeros(4), rec)  # k = 1: no static optimisation, the couplings
        np.testing.assert_allclose(rec.interaction, want, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(d.qfrc_applied, want_qfrc, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(rec.interaction_sq, 1.0 + want * want, rtol=1e-12)
        np.testing.assert_allclose(rec.interaction_peak, np.linalg.norm(want[:, :3], axis=1), rtol=1e-12)
        np.testing.assert_array_equal(handle, rec.interaction[w.handle_coupling])
        assert rec.interaction_substeps == 1 and np.max(np.abs(want)) > 0.1


def test_episode_with_twins_equals_episode_with_references(myo_env):
    """The same episode (seed, actions) with the numba twins and with the Python references: the observations and
    activations agree to round-off, and every static optimisation takes the same number of iterations."""

    def run(use_kernels: bool):
        u = myo_env.unwrapped
        u.wearer.use_kernels = use_kernels
        try:
            myo_env.reset(seed=24)
            rng = np.random.default_rng(24)
            out = []
            for _ in range(40):
                obs, *_ = myo_env.step(rng.uniform(-0.5, 0.5, size=myo_env.action_space.shape))
                out.append((obs, u.wearer.activation(u.data), u.wearer.last.iterations))
            return out
        finally:
            u.wearer.use_kernels = True

    for (o1, a1, i1), (o2, a2, i2) in zip(run(True), run(False), strict=True):
        assert i1 == i2
        np.testing.assert_allclose(o1, o2, rtol=0.0, atol=1e-9)
        np.testing.assert_allclose(a1, a2, rtol=0.0, atol=1e-9)


@pytest.mark.parametrize("intent", ["follow", "lead", "reach", "random", "relaxed", "spastic"])
def test_every_intent_with_twins_equals_the_references(intent: str) -> None:
    """Over every motor intent of the muscled wearer (exo_gym.strapped.motor.MOTOR_INTENTS), 25 steps of one episode
    with the numba twins and with the Python references: the same observations and activations within 1e-9 (the
    twin's budget, ``TWIN_ATOL``), the same iterations of every static optimisation."""
    pytest.importorskip("myo_sim")
    import gymnasium as gym

    import exo_gym  # noqa: F401

    env = gym.make("ExoArmResidual-v1", human_options={"wearer": "myoarm", "intent": intent})
    u = env.unwrapped

    def run(use_kernels: bool) -> list:
        u.wearer.use_kernels = use_kernels
        env.reset(seed=7)
        rng = np.random.default_rng(7)
        out = []
        for _ in range(25):
            obs, *_ = env.step(rng.uniform(-0.5, 0.5, size=env.action_space.shape))
            out.append((obs, u.wearer.activation(u.data), u.wearer.last.iterations))
        return out

    try:
        for (o1, a1, i1), (o2, a2, i2) in zip(run(True), run(False), strict=True):
            assert i1 == i2
            np.testing.assert_allclose(o1, o2, rtol=0.0, atol=1e-9)
            np.testing.assert_allclose(a1, a2, rtol=0.0, atol=1e-9)
    finally:
        env.close()
