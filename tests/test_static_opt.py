"""Static optimisation of muscle activations (exo_gym.myoarm.static_opt): the active-set solver against scipy's
bounded least squares, torques reproduced where feasible, clean saturation where not. Synthetic moment/force
matrices: no myo-sim needed."""

import numpy as np
import pytest

from exo_gym.myoarm.static_opt import PENALTY, solve_activations, solve_activations_reference


def _arm_like(rng: np.random.Generator, k: int = 7, m: int = 40) -> np.ndarray:
    """A (k, m) of an arm's muscles: each muscle crosses 1–3 coordinates with a signed torque per unit activation of
    0.5–30 N·m (MoBL's range at the shoulder and elbow)."""
    A = np.zeros((k, m))
    for j in range(m):
        rows = rng.choice(k, size=rng.integers(1, 4), replace=False)
        A[rows, j] = rng.uniform(0.5, 30.0, size=len(rows)) * rng.choice([-1.0, 1.0], size=len(rows))
    for r in range(k):  # every coordinate has muscles both ways
        A[r, r] = abs(A[r, r]) + 5.0
        A[r, k + r] = -abs(A[r, k + r]) - 5.0
    return A


def _objective(A: np.ndarray, b: np.ndarray, a: np.ndarray) -> float:
    return 0.5 * float(a @ a) + 0.5 * PENALTY * float(np.sum((A @ a - b) ** 2))


@pytest.mark.parametrize("seed", range(8))
def test_feasible_torque_is_reproduced_with_least_effort(seed):
    rng = np.random.default_rng(seed)
    A = _arm_like(rng)
    a_true = rng.uniform(0.0, 0.3, size=A.shape[1])
    b = A @ a_true  # feasible by construction
    got = solve_activations(A, b)
    ref = solve_activations_reference(A, b)
    assert got.converged
    assert np.all(got.a >= 0.0) and np.all(got.a <= 1.0)
    # the torque to 1e-5 N·m (the penalty's O(1/w) slack), and no more effort than the activations that made it
    assert np.max(np.abs(A @ got.a - b)) < 1e-5
    np.testing.assert_allclose(got.residual, b - A @ got.a, atol=1e-12)
    assert got.a @ got.a <= a_true @ a_true + 1e-6
    np.testing.assert_allclose(got.a, ref.a, atol=1e-6)
    assert _objective(A, b, got.a) <= _objective(A, b, ref.a) * (1 + 1e-9) + 1e-12


def test_torque_beyond_strength_saturates_cleanly():
    """One coordinate asked for 10× what its muscles can give: every muscle pulling that way at 1, every muscle
    against it at 0, the missing torque as the residual."""
    rng = np.random.default_rng(3)
    A = np.concatenate([rng.uniform(1.0, 20.0, 12), -rng.uniform(1.0, 20.0, 9)])[None, :]
    strength = A[0, A[0] > 0].sum()
    got = solve_activations(A, np.array([10 * strength]))
    np.testing.assert_array_equal(got.a[A[0] > 0], 1.0)
    np.testing.assert_array_equal(got.a[A[0] < 0], 0.0)
    assert got.residual[0] == pytest.approx(9 * strength, rel=1e-12)


@pytest.mark.parametrize("seed", range(6))
def test_infeasible_torque_is_the_least_squares_one(seed):
    rng = np.random.default_rng(100 + seed)
    A = _arm_like(rng)
    b = rng.normal(0.0, 400.0, size=A.shape[0])  # far beyond the arm in most coordinates
    got = solve_activations(A, b)
    ref = solve_activations_reference(A, b)
    assert np.all(got.a >= 0.0) and np.all(got.a <= 1.0)
    assert np.max(np.abs(got.residual)) > 1.0  # reported, not hidden
    assert _objective(A, b, got.a) <= _objective(A, b, ref.a) * (1 + 1e-9)
    np.testing.assert_allclose(A @ got.a, A @ ref.a, atol=1e-4)  # 1e-6 of the torques (objective ~1e10)


def test_warm_start_gives_the_same_answer():
    rng = np.random.default_rng(7)
    A = _arm_like(rng)
    b = A @ rng.uniform(0.0, 0.5, size=A.shape[1])
    cold = solve_activations(A, 1.02 * b)
    warm = solve_activations(A, 1.02 * b, start=solve_activations(A, b).a)
    np.testing.assert_allclose(warm.a, cold.a, atol=1e-9)
    assert warm.iterations <= cold.iterations


def test_zero_torque_needs_no_activation():
    A = _arm_like(np.random.default_rng(1))
    got = solve_activations(A, np.zeros(A.shape[0]))
    np.testing.assert_array_equal(got.a, 0.0)


@pytest.mark.parametrize(
    ("A", "b", "match"),
    [
        (np.ones((2, 3)), np.ones(3), "A \\(k, m\\) and b \\(k,\\)"),
        (np.ones(3), np.ones(1), "A \\(k, m\\) and b \\(k,\\)"),
        (np.full((1, 3), np.nan), np.ones(1), "finite"),
    ],
)
def test_bad_input_is_a_clear_error(A, b, match):
    with pytest.raises(ValueError, match=match):
        solve_activations(A, b)
