"""Tests of the adaptation laws (controllers/adaptation.py): NAL (eqs. 29–31, 48), projection (eqs. 8–9), fixed."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from bodies import random_phi
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from controllers.adaptation import (
    Estimator,
    FixedLaw,
    NaturalAdaptationLaw,
    ProjectionLaw,
    log_det_divergence,
    nal_exp_step,
    theta_from_phi,
)
from controllers.rigid_body import (
    gradient_matrix,
    min_eig_pseudo_inertia,
    phi_from_mass_com_inertia,
    phi_from_pseudo_inertia,
    pseudo_inertia,
    zhu_theta_from_mass_com_inertia,
    zhu_to_phi_matrix,
)

seeds = st.integers(min_value=0, max_value=2**32 - 1)
FAST = settings(max_examples=40, deadline=None)
PHI0 = phi_from_mass_com_inertia(
    2.0, np.array([0.1, -0.05, 0.2]), np.array([[0.05, 0.002, 0.0], [0.002, 0.04, 0.001], [0.0, 0.001, 0.03]])
)


def s_from_S(S: np.ndarray) -> np.ndarray:
    """The s with gradient_matrix(s) = S (S symmetric): s_k = tr(f(e_k) S), because tr(f(φ) S) = φᵀ s is linear."""
    return np.array([np.trace(pseudo_inertia(e) @ S) for e in np.eye(10)])


def test_s_from_S_inverts_gradient_matrix() -> None:
    s = np.random.default_rng(1).normal(size=10)
    np.testing.assert_allclose(s_from_S(gradient_matrix(s)), s, atol=1e-14)


# --------------------------------------------------------------------------------------------------------
# NAL: the exponential map
# --------------------------------------------------------------------------------------------------------


def test_nal_exp_map_keeps_pd_where_euler_fails() -> None:
    """Adversarial S: KᵀSK has eigenvalue −20 and c = 1; Euler L + c LSL is indefinite, the exp map stays ≻ 0."""
    L = pseudo_inertia(PHI0)
    K = np.linalg.cholesky(L)
    Kinv = np.linalg.inv(K)
    Q, _ = np.linalg.qr(np.random.default_rng(3).normal(size=(4, 4)))
    S = Kinv.T @ Q @ np.diag([-20.0, 0.5, 1.0, 2.0]) @ Q.T @ Kinv
    s = s_from_S(S)
    gamma, dt = 0.01, 0.01  # c = 1
    c = dt / gamma
    L_euler = L + c * L @ S @ L
    assert np.linalg.eigvalsh(L_euler)[0] < 0.0
    L_exp, kappa = nal_exp_step(L, S, c)
    assert np.linalg.eigvalsh(L_exp)[0] > 0.0
    assert kappa == pytest.approx(20.0)
    est = NaturalAdaptationLaw(gamma).body_estimator(PHI0)
    with pytest.warns(RuntimeWarning, match="raise γ"):
        est.update(s, dt)
    assert est.min_eig > 0.0
    assert min_eig_pseudo_inertia(est.phi) > 0.0
    assert est.kappa == pytest.approx(20.0)
    np.testing.assert_allclose(pseudo_inertia(est.phi), L_exp, rtol=1e-10, atol=1e-14)


@FAST
@given(seeds, st.floats(min_value=0.5, max_value=8.0))
def test_nal_exp_map_pd_for_any_step(seed: int, kappa: float) -> None:
    """Random φ0 and s scaled so that each step has κ = c·max|d| of order 1–10: L̂ stays ≻ 0."""
    rng = np.random.default_rng(seed)
    est = NaturalAdaptationLaw(1e-2).body_estimator(random_phi(rng))
    dt = 1e-3
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for _ in range(3):
            s = rng.normal(size=10)
            d = np.linalg.eigvals(est.L @ gradient_matrix(s)).real  # L S = K (KᵀSK) K⁻¹: the spectrum of KᵀSK
            s *= kappa / (dt / 1e-2 * np.max(np.abs(d)))
            c_dmin = kappa * np.min(d) / np.max(np.abs(d))  # c·λ_min(KᵀSK) after scaling
            L_euler = est.L + dt / 1e-2 * est.L @ gradient_matrix(s) @ est.L
            est.update(s, dt)
            assert est.kappa == pytest.approx(kappa, rel=1e-6)
            assert est.min_eig > 0.0
            assert min_eig_pseudo_inertia(est.phi) > 0.0
            if c_dmin < -1.0 - 1e-9:
                assert np.linalg.eigvalsh(L_euler)[0] < 0.0  # Euler lost definiteness here; the exp map did not


def test_nal_exp_map_agrees_with_euler_to_second_order() -> None:
    rng = np.random.default_rng(5)
    L = pseudo_inertia(PHI0)
    S = gradient_matrix(rng.normal(size=10))
    errs = []
    for c in (1e-2, 5e-3, 2.5e-3):
        L_exp, _ = nal_exp_step(L, S, c)
        errs.append(np.linalg.norm(L_exp - (L + c * L @ S @ L)))
    assert errs[0] > 0.0
    assert errs[0] / errs[1] == pytest.approx(4.0, rel=0.05)
    assert errs[1] / errs[2] == pytest.approx(4.0, rel=0.05)
    # and with the exact flow of dL/dt = L S L for frozen S, (L⁻¹)˙ = −S  ⇒  L(c) = (L⁻¹ − c S)⁻¹
    errs = []
    for c in (1e-2, 5e-3):
        L_exact = np.linalg.inv(np.linalg.inv(L) - c * S)
        errs.append(np.linalg.norm(nal_exp_step(L, S, c)[0] - L_exact))
    assert errs[0] / errs[1] == pytest.approx(4.0, rel=0.05)


def test_nal_estimator_matches_formula() -> None:
    """φ̂⁺ = f⁻¹(K U diag(exp(c d)) Uᵀ Kᵀ) with c = dt/γ, computed here independently."""
    rng = np.random.default_rng(11)
    s, gamma, dt = rng.normal(size=10), 2.0, 0.01
    est = NaturalAdaptationLaw(gamma).body_estimator(PHI0)
    est.update(s, dt)
    K = np.linalg.cholesky(pseudo_inertia(PHI0))
    d, U = np.linalg.eigh(K.T @ gradient_matrix(s) @ K)
    L_ref = K @ U @ np.diag(np.exp(dt / gamma * d)) @ U.T @ K.T
    np.testing.assert_allclose(est.phi, phi_from_pseudo_inertia(L_ref), rtol=1e-12, atol=1e-14)
    assert est.kappa == pytest.approx(dt / gamma * np.max(np.abs(d)))


def s_of_t(t: float) -> np.ndarray:
    k = np.arange(10)
    return np.sin(0.7 * (k + 1) * t + k) * (1.0 + 0.1 * k)


def test_nal_lyapunov_derivative_continuous_time() -> None:
    """Along the continuous NAL dL̂/dt = (1/γ) L̂ S(t) L̂: d/dt[γ D_F(L‖L̂)] = φ̃ᵀ s, φ̃ = φ̂ − φ (eqs. 29–31)."""
    gamma = 20.0  # small enough a drift that the Riccati flow stays bounded on [0, 1.1]
    phi_true = random_phi(np.random.default_rng(21))
    L_true = pseudo_inertia(phi_true)

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        L = y.reshape(4, 4)
        return (L @ gradient_matrix(s_of_t(t)) @ L / gamma).ravel()

    ts = np.linspace(0.0, 1.0, 11)
    sol = solve_ivp(rhs, (0.0, 1.1), pseudo_inertia(PHI0).ravel(), rtol=1e-12, atol=1e-14, dense_output=True)
    h = 1e-4
    for t in ts[1:]:
        L_hat = sol.sol(t).reshape(4, 4)
        V_plus = gamma * log_det_divergence(L_true, sol.sol(t + h).reshape(4, 4))
        V_minus = gamma * log_det_divergence(L_true, sol.sol(t - h).reshape(4, 4))
        dV = (V_plus - V_minus) / (2 * h)
        phi_tilde = phi_from_pseudo_inertia(L_hat) - phi_true
        expected = phi_tilde @ s_of_t(t)
        assert dV == pytest.approx(expected, rel=1e-5, abs=1e-7)


def test_nal_lyapunov_along_estimator_trajectory() -> None:
    """The discrete estimator: ΔV per step ≈ dt ½(φ̃_k + φ̃_{k+1})ᵀ s_k, V = accompanying() = γ D_F."""
    gamma, dt = 0.5, 1e-4
    phi_true = random_phi(np.random.default_rng(22))
    est = NaturalAdaptationLaw(gamma).body_estimator(PHI0)
    V = est.accompanying(phi_true)
    assert V == pytest.approx(gamma * log_det_divergence(pseudo_inertia(phi_true), pseudo_inertia(PHI0)))
    for k in range(200):
        s = s_of_t(k * dt) * 20.0
        phi_before = est.phi.copy()
        est.update(s, dt)
        V_new = est.accompanying(phi_true)
        expected = 0.5 * (phi_before + est.phi - 2 * phi_true) @ s
        assert (V_new - V) / dt == pytest.approx(expected, rel=1e-3, abs=1e-6)
        V = V_new


def test_nal_motor_positive_and_exact() -> None:
    est = NaturalAdaptationLaw(1.0, gamma_a=0.1).motor_estimator(0.2)
    with pytest.warns(RuntimeWarning, match="raise γ_a"):
        est.update(np.array([-1e4]), 1e-3)  # x = c s Î = −20
    assert est.phi.shape == (1,)
    assert est.phi[0] == pytest.approx(0.2 * np.exp(-20.0))
    assert est.min_eig > 0.0
    assert est.kappa == pytest.approx(20.0)
    # small steps: agrees with Euler of dÎ/dt = Î s Î / γ_a to O(c²)
    est.reset()
    s, dt = np.array([3.0]), 1e-4
    est.update(s, dt)
    x = dt / 0.1 * 3.0 * 0.2
    euler = 0.2 * (1.0 + x)
    assert est.phi[0] - euler == pytest.approx(0.2 * x**2 / 2, rel=1e-3)  # exp(x) − (1 + x) = x²/2 + O(x³)


def test_nal_motor_lyapunov() -> None:
    """γ_a D_F(I‖Î) changes by ≈ (Î − I) s dt per step (1×1 case of eq. 50 with weight γ_a)."""
    est = NaturalAdaptationLaw(1.0, gamma_a=0.3).motor_estimator(0.5)
    I_true, dt = 0.8, 1e-4
    V = est.accompanying(np.array([I_true]))
    for k in range(100):
        s = np.array([np.cos(0.01 * k) * 5.0])
        before = est.phi[0]
        est.update(s, dt)
        V_new = est.accompanying(np.array([I_true]))
        assert (V_new - V) / dt == pytest.approx((0.5 * (before + est.phi[0]) - I_true) * s[0], rel=2e-3)
        V = V_new


def test_nal_kappa_and_warning_once() -> None:
    rng = np.random.default_rng(4)
    est = NaturalAdaptationLaw(10.0).body_estimator(PHI0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        est.update(rng.normal(size=10), 1e-3)  # tiny step: no warning
    assert 0.0 < est.kappa < 1e-3
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        est.update(300.0 * rng.normal(size=10), 1e-1)
        est.update(300.0 * rng.normal(size=10), 1e-1)
    assert est.kappa > 1.0
    assert [w.category for w in rec] == [RuntimeWarning]
    assert "raise γ" in str(rec[0].message)
    # L̂ = F Fᵀ is PSD in exact arithmetic; after two κ ≫ 1 steps it is so ill-conditioned that λ_min is at
    # round-off of λ_max (it can print as −1e-18): the reason the env treats λ_min ≤ 0 as a numerical failure
    lam = np.linalg.eigvalsh(est.L)
    assert lam[0] > -1e-12 * lam[-1]


def test_nal_motor_warns() -> None:
    est = NaturalAdaptationLaw(1.0).motor_estimator(1.0)
    with pytest.warns(RuntimeWarning, match="raise γ_a"):
        est.update(np.array([50.0]), 0.1)


@pytest.mark.parametrize(
    "law", [NaturalAdaptationLaw(1.0), ProjectionLaw(5.0), FixedLaw()], ids=["nal", "projection", "fixed"]
)
def test_reset_and_readonly(law) -> None:
    rng = np.random.default_rng(8)
    body, motor = law.body_estimator(PHI0), law.motor_estimator(0.3)
    assert isinstance(body, Estimator) and isinstance(motor, Estimator)
    for _ in range(3):
        body.update(rng.normal(size=10), 0.01)
        motor.update(rng.normal(size=1), 0.01)
    if law.name != "fixed":
        assert not np.allclose(body.phi, PHI0)
        assert motor.phi[0] != 0.3
    body.reset()
    motor.reset()
    np.testing.assert_allclose(body.phi, PHI0, rtol=1e-12, atol=1e-15)
    assert motor.phi[0] == pytest.approx(0.3)
    assert body.kappa == 0.0 and motor.kappa == 0.0
    assert body.min_eig == pytest.approx(min_eig_pseudo_inertia(PHI0))
    assert motor.min_eig == pytest.approx(0.3)
    with pytest.raises(ValueError):
        body.phi[0] = 1.0
    np.testing.assert_allclose(body.phi, PHI0, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("law", [NaturalAdaptationLaw(1.0), ProjectionLaw(5.0)], ids=["nal", "projection"])
def test_adaptation_direction(law) -> None:
    """Same sign convention for every law: a small step moves φ̂ along s (Δφ̂ᵀ s > 0) and Î along s_a."""
    rng = np.random.default_rng(9)
    for _ in range(10):
        body, motor = law.body_estimator(PHI0), law.motor_estimator(0.3)
        s = rng.normal(size=10)
        body.update(s, 1e-4)
        assert (body.phi - PHI0) @ s > 0.0
        motor.update(np.array([2.0]), 1e-4)
        assert motor.phi[0] > 0.3


def test_gain_counts() -> None:
    assert NaturalAdaptationLaw(1.0).n_gains(3) == 1
    assert NaturalAdaptationLaw(1.0).n_bounds(3) == 0
    assert ProjectionLaw(1.0).n_gains(3) == 39
    assert ProjectionLaw(1.0).n_bounds(3) == 78
    assert ProjectionLaw(1.0).n_gains(7) == 91
    assert FixedLaw().n_gains(7) == 0 and FixedLaw().n_bounds(7) == 0
    assert {NaturalAdaptationLaw(1.0).name, ProjectionLaw(1.0).name, FixedLaw().name} == {"nal", "projection", "fixed"}


def test_fixed_never_moves() -> None:
    est = FixedLaw().body_estimator(PHI0)
    est.update(np.ones(10) * 1e6, 1.0)
    np.testing.assert_array_equal(est.phi, PHI0)


# --------------------------------------------------------------------------------------------------------
# Projection
# --------------------------------------------------------------------------------------------------------


@FAST
@given(seeds)
def test_theta_from_phi_roundtrip(seed: int) -> None:
    phi = random_phi(np.random.default_rng(seed))
    np.testing.assert_allclose(zhu_to_phi_matrix() @ theta_from_phi(phi), phi, rtol=1e-10, atol=1e-12)


def test_projection_gradient_is_T_transpose_s() -> None:
    rho = np.linspace(0.5, 2.0, 13)
    est = ProjectionLaw(rho, rho_a=1.0, relative_bound=0.9).body_estimator(PHI0)
    s, dt = 1e-3 * np.random.default_rng(2).normal(size=10), 1e-3
    est.update(s, dt)
    T = zhu_to_phi_matrix()
    np.testing.assert_allclose(est.theta, theta_from_phi(PHI0) + dt * rho * (T.T @ s), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(est.phi, T @ est.theta, atol=1e-15)
    assert est.kappa == 0.0


@FAST
@given(seeds)
def test_projection_stays_in_box(seed: int) -> None:
    rng = np.random.default_rng(seed)
    law = ProjectionLaw(rng.uniform(1.0, 100.0, 13), rho_a=50.0, relative_bound=0.3, motor_bounds=(0.1, 0.5))
    body, motor = law.body_estimator(PHI0), law.motor_estimator(0.3)
    lo, hi = body.lower, body.upper
    assert np.all(lo < hi)
    hit = np.zeros(13, dtype=bool)
    for _ in range(30):
        body.update(rng.normal(scale=10.0, size=10), 0.05)
        motor.update(rng.normal(scale=10.0, size=1), 0.05)
        assert np.all(body.theta >= lo) and np.all(body.theta <= hi)
        assert 0.1 <= motor.phi[0] <= 0.5
        hit |= (body.theta == lo) | (body.theta == hi)
    assert hit.any()  # the bounds were actually active


def test_projection_frozen_at_bound_moves_back_inward() -> None:
    """κ_i = 0 only while the step points outward (eq. 9): at the upper bound, a negative gradient moves θ in."""
    law = ProjectionLaw(1.0, relative_bound=0.1)
    est = law.body_estimator(PHI0)
    s = np.zeros(10)
    s[0] = 1e3  # pushes m (θ1) up
    est.update(s, 1.0)
    assert est.theta[0] == est.upper[0]
    est.update(s, 1.0)
    assert est.theta[0] == est.upper[0]
    est.update(-1e-4 * s, 1.0)
    assert est.theta[0] == pytest.approx(est.upper[0] - 0.1)


def test_derived_box_contains_theta0_with_margin() -> None:
    est = ProjectionLaw(1.0, relative_bound=0.5).body_estimator(phi_from_mass_com_inertia(1.0, np.zeros(3), np.eye(3)))
    theta0 = est.theta
    assert np.all(est.lower < theta0) and np.all(theta0 < est.upper)  # even the zero entries have a box
    assert est.upper[0] == pytest.approx(1.5 + 0.05)


def test_box_inside_but_physically_inconsistent() -> None:
    """Box bounds do not keep f(T θ̂) ≻ 0: θ inside the box of a physical θ0 with indefinite L."""
    Ic = np.diag([1.0, 1.0, 1.9])  # near the triangle limit Izz ≤ Ixx + Iyy
    phi0 = phi_from_mass_com_inertia(1.0, np.zeros(3), Ic)
    est = ProjectionLaw(1.0, relative_bound=0.5).body_estimator(phi0)
    assert est.min_eig > 0.0
    # θ with I_czz = 2.5 (within 1.9 ± 0.95): inside the box, but Izz > Ixx + Iyy
    theta = zhu_theta_from_mass_com_inertia(1.0, np.zeros(3), np.diag([1.0, 1.0, 2.5]))
    assert np.all(est.lower <= theta) and np.all(theta <= est.upper)
    assert min_eig_pseudo_inertia(zhu_to_phi_matrix() @ theta) < 0.0
    # and the law itself gets there, staying inside its box: push Īzz up
    s = np.zeros(10)
    s[6] = 1.0
    for _ in range(100):
        est.update(s, 0.01)
    assert np.all(est.lower <= est.theta) and np.all(est.theta <= est.upper)
    assert est.min_eig < 0.0
    # the NAL on the same signal stays consistent
    nal = NaturalAdaptationLaw(1.0).body_estimator(phi0)
    for _ in range(100):
        nal.update(s, 0.01)
    assert nal.min_eig > 0.0


# --------------------------------------------------------------------------------------------------------
# Bad input
# --------------------------------------------------------------------------------------------------------

BAD_PHI = phi_from_mass_com_inertia(1.0, np.zeros(3), np.diag([1.0, 1.0, 3.0]))


@pytest.mark.parametrize("gamma", [0.0, -1.0, np.nan, np.inf, "x"])
def test_bad_gamma(gamma) -> None:
    with pytest.raises(ValueError, match="gamma"):
        NaturalAdaptationLaw(gamma)
    with pytest.raises(ValueError, match="gamma_a"):
        NaturalAdaptationLaw(1.0, gamma_a=gamma)


@pytest.mark.parametrize(
    "law", [NaturalAdaptationLaw(1.0), ProjectionLaw(1.0), FixedLaw()], ids=["nal", "projection", "fixed"]
)
def test_bad_estimator_input(law) -> None:
    with pytest.raises(ValueError, match="not physically consistent"):
        law.body_estimator(BAD_PHI)
    with pytest.raises(ValueError, match=r"shape \(10,\)"):
        law.body_estimator(np.ones(9))
    for bad_inertia in (0.0, -0.1, np.nan):
        with pytest.raises(ValueError, match="motor inertia > 0"):
            law.motor_estimator(bad_inertia)
    body, motor = law.body_estimator(PHI0), law.motor_estimator(0.1)
    with pytest.raises(ValueError, match=r"shape \(10,\)"):
        body.update(np.ones(9), 0.01)
    with pytest.raises(ValueError, match=r"shape \(1,\)"):
        motor.update(np.ones(2), 0.01)
    with pytest.raises(ValueError, match="finite"):
        body.update(np.full(10, np.nan), 0.01)
    for bad_dt in (0.0, -1e-3, np.nan):
        with pytest.raises(ValueError, match="dt"):
            body.update(np.ones(10), bad_dt)
        with pytest.raises(ValueError, match="dt"):
            motor.update(np.ones(1), bad_dt)
    with pytest.raises(ValueError, match="n_bodies"):
        law.n_gains(-1)


def test_bad_projection_arguments() -> None:
    theta0 = theta_from_phi(PHI0)
    with pytest.raises(ValueError, match="lower must be ≤ upper"):
        ProjectionLaw(1.0, lower=theta0 + 1.0, upper=theta0 - 1.0)
    with pytest.raises(ValueError, match=r"shape \(13,\)"):
        ProjectionLaw(1.0, lower=np.zeros(10))
    with pytest.raises(ValueError, match="rho"):
        ProjectionLaw(-1.0)
    with pytest.raises(ValueError, match="rho"):
        ProjectionLaw(np.ones(10))
    with pytest.raises(ValueError, match="rho_a"):
        ProjectionLaw(np.ones(13))
    with pytest.raises(ValueError, match="relative_bound"):
        ProjectionLaw(1.0, relative_bound=1.5)
    with pytest.raises(ValueError, match="motor_bounds"):
        ProjectionLaw(1.0, motor_bounds=(0.5, 0.1))
    with pytest.raises(ValueError, match="motor_bounds"):
        ProjectionLaw(1.0, motor_bounds=(0.0, 0.1))
    with pytest.raises(ValueError, match="outside the projection box"):
        ProjectionLaw(1.0, lower=theta0 + 1.0, upper=theta0 + 2.0).body_estimator(PHI0)
    with pytest.raises(ValueError, match="outside the motor bounds"):
        ProjectionLaw(1.0, motor_bounds=(0.5, 1.0)).motor_estimator(0.1)
