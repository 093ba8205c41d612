"""The robust NAL ("nal-robust", controllers/adaptation.py): the geodesic-box Bregman projection is the projection
(generalized Pythagorean inequality, idempotence, same result for any factor of L₀), the estimates stay physically
consistent and bounded under a long constant excitation that makes the paper's law blow up, s = 0 is a rest point,
and the update is frozen while a commanded torque is clipped."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from bodies import random_phi
from hypothesis import given, settings
from hypothesis import strategies as st

from controllers.adaptation import (
    DEFAULT_BOX_RATIO,
    NaturalAdaptationLaw,
    RobustNaturalAdaptationLaw,
    geodesic_box_projection,
    log_det_divergence,
)
from controllers.rigid_body import gradient_matrix, pseudo_inertia

seeds = st.integers(min_value=0, max_value=2**32 - 1)
FAST = settings(max_examples=30, deadline=None)


def _whitened_eigs(L: np.ndarray, L0: np.ndarray) -> np.ndarray:
    K0 = np.linalg.cholesky(L0)
    Ki = np.linalg.inv(K0)
    return np.linalg.eigvalsh(Ki @ L @ Ki.T)


def _random_in_box(rng: np.random.Generator, L0: np.ndarray, rho: float) -> np.ndarray:
    """A random Z with L₀/ρ ≼ Z ≼ ρ L₀ (eigenvalues of the whitened Z uniform in log between 1/ρ and ρ)."""
    K0 = np.linalg.cholesky(L0)
    Q, _ = np.linalg.qr(rng.normal(size=(4, 4)))
    w = np.exp(rng.uniform(-np.log(rho), np.log(rho), 4))
    return K0 @ (Q * w) @ Q.T @ K0.T


@FAST
@given(seeds)
def test_projection_is_the_bregman_projection(seed: int) -> None:
    """P = Π_C(L) lies in C, and D(Z‖P) + D(P‖L) ≤ D(Z‖L) for every Z ∈ C (the generalized Pythagorean
    inequality, which characterises the Bregman projection onto a closed convex set)."""
    rng = np.random.default_rng(seed)
    rho = float(rng.uniform(1.5, 5.0))
    L0 = pseudo_inertia(random_phi(rng))
    # an L far outside the box: the whitened eigenvalues spread over [ρ^-3, ρ^3]
    K0 = np.linalg.cholesky(L0)
    Q, _ = np.linalg.qr(rng.normal(size=(4, 4)))
    L = K0 @ (Q * np.exp(rng.uniform(-3, 3, 4) * np.log(rho))) @ Q.T @ K0.T
    F = np.linalg.cholesky(L)
    Fp, clipped = geodesic_box_projection(F, K0, np.linalg.inv(K0), rho)
    P = Fp @ Fp.T
    w = _whitened_eigs(P, L0)
    assert w[0] >= 1.0 / rho * (1 - 1e-9) and w[-1] <= rho * (1 + 1e-9)
    d_pl = log_det_divergence(P, L)
    for _ in range(20):
        Z = _random_in_box(rng, L0, rho)
        assert log_det_divergence(Z, P) + d_pl <= log_det_divergence(Z, L) + 1e-8 * (1 + log_det_divergence(Z, L))
    # idempotent: a point of C is its own projection (and the factor is returned unchanged)
    F2, clipped2 = geodesic_box_projection(Fp, K0, np.linalg.inv(K0), rho)
    assert not clipped2 and F2 is Fp
    # the result does not depend on the factor of L₀ (symmetric square root instead of Cholesky)
    d, U = np.linalg.eigh(L0)
    S0 = (U * np.sqrt(d)) @ U.T
    Fs, _ = geodesic_box_projection(F, S0, np.linalg.inv(S0), rho)
    np.testing.assert_allclose(Fs @ Fs.T, P, rtol=1e-9, atol=1e-12 * np.abs(P).max())


def test_projection_is_the_minimiser_in_whitened_coordinates() -> None:
    """In L₀-whitened coordinates with a common eigenbasis the problem separates: each clipped eigenvalue minimises
    −log y + y/w on [1/ρ, ρ] (checked on a grid)."""
    rho = 3.0
    for w in (0.01, 0.2, 1.0, 2.9, 7.0, 50.0):
        ys = np.exp(np.linspace(-np.log(rho), np.log(rho), 20001))
        best = ys[np.argmin(-np.log(ys) + ys / w)]
        assert best == pytest.approx(np.clip(w, 1 / rho, rho), rel=1e-3)


def test_rest_point_and_inside_the_box_it_is_the_paper_law() -> None:
    """s = 0 leaves L̂ and Î unchanged; with small signals (estimate inside C) every step equals the paper's law."""
    rng = np.random.default_rng(0)
    phi0 = random_phi(rng)
    robust, paper = RobustNaturalAdaptationLaw(10.0), NaturalAdaptationLaw(10.0)
    b, bp = robust.body_estimator(phi0), paper.body_estimator(phi0)
    m, mp = robust.motor_estimator(0.02), paper.motor_estimator(0.02)
    for _ in range(100):
        b.update(np.zeros(10), 1e-3)
        m.update(np.zeros(1), 1e-3)
    np.testing.assert_allclose(b.phi, phi0, rtol=1e-13, atol=1e-15)
    assert m.phi[0] == pytest.approx(0.02, rel=1e-15)
    for _ in range(200):
        s = rng.normal(size=10)
        sm = rng.normal(size=1)
        b.update(s, 1e-3)
        bp.update(s, 1e-3)
        m.update(sm, 1e-3)
        mp.update(sm, 1e-3)
        assert not b.projected and not m.projected
    np.testing.assert_allclose(b.phi, bp.phi, rtol=1e-12, atol=1e-15)
    assert m.phi[0] == pytest.approx(mp.phi[0], rel=1e-12)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_bounded_and_consistent_under_a_long_constant_excitation(sign: float) -> None:
    """A persistent signal of one sign (a joint held at its limit, a person pushing against the motion): the
    paper's law, a Riccati-type flow, blows up in finite time; the robust law stays in L₀/ρ ≼ L̂ ≼ ρ L₀ with
    λ_min(L̂) ≥ λ_min(L₀)/ρ and m̂ ∈ [m₀/ρ, ρ m₀] for 20 000 steps (20 s at 1 kHz)."""
    rng = np.random.default_rng(1)
    phi0 = random_phi(rng)
    L0 = pseudo_inertia(phi0)
    s = sign * np.abs(rng.normal(size=10)) * 50.0
    rho = DEFAULT_BOX_RATIO
    robust = RobustNaturalAdaptationLaw(10.0).body_estimator(phi0)
    motor = RobustNaturalAdaptationLaw(10.0).motor_estimator(0.02)
    paper = NaturalAdaptationLaw(10.0).body_estimator(phi0)
    paper_motor = NaturalAdaptationLaw(10.0).motor_estimator(0.02)
    blew_up = motor_blew_up = False
    lam0 = np.linalg.eigvalsh(L0)[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for _ in range(20_000):
            robust.update(s, 1e-3)
            motor.update(np.array([sign * 50.0]), 1e-3)
            w = _whitened_eigs(robust.L, L0)
            assert 1.0 / rho * (1 - 1e-9) <= w[0] and w[-1] <= rho * (1 + 1e-9)
            assert robust.min_eig >= lam0 / rho * (1 - 1e-9)
            assert phi0[0] / rho * (1 - 1e-12) <= robust.phi[0] <= rho * phi0[0] * (1 + 1e-12)
            assert 0.02 / rho * (1 - 1e-12) <= motor.phi[0] <= 0.02 * rho * (1 + 1e-12)
            if not blew_up:
                try:
                    paper.update(s, 1e-3)
                except FloatingPointError:
                    blew_up = True
            if not motor_blew_up:
                try:
                    paper_motor.update(np.array([sign * 50.0]), 1e-3)
                except FloatingPointError:
                    motor_blew_up = True
    assert robust.projected  # the box is what held it
    if sign > 0:  # growth: the paper's law overflows (or leaves every bound) within the same run
        assert motor.projected
        assert blew_up or paper.phi[0] > 1e6 * phi0[0]
        assert motor_blew_up or paper_motor.phi[0] > 1e6 * 0.02
    else:  # decay: the paper's estimate leaves the box the robust one is kept in
        w = _whitened_eigs(paper.L, L0)
        assert blew_up or w[0] < 1.0 / rho or w[-1] > rho


def test_gains_and_counts() -> None:
    law = RobustNaturalAdaptationLaw(10.0)
    assert law.name == "nal-robust" and law.freeze_when_saturated and law.rho == DEFAULT_BOX_RATIO
    assert law.n_gains(7) == 2 and law.n_bounds(7) == 0 and law.n_motor_gains(7) == 1
    assert DEFAULT_BOX_RATIO * 3.01 < 10.0  # every link-mass estimate within 10× of the true one (docstring)
    for bad in (1.0, 0.5, -2.0, float("nan"), float("inf"), "x"):
        with pytest.raises(ValueError, match="rho"):
            RobustNaturalAdaptationLaw(10.0, rho=bad)


def test_gradient_direction_is_kept_inside_the_box() -> None:
    """Inside C the robust step moves L̂ like the paper's: d/dt tr(L̂ S') has the NAL's sign (sanity of the sign)."""
    rng = np.random.default_rng(3)
    phi0 = random_phi(rng)
    est = RobustNaturalAdaptationLaw(10.0).body_estimator(phi0)
    s = rng.normal(size=10)
    before = float(np.trace(pseudo_inertia(phi0) @ gradient_matrix(s)))
    est.update(s, 1e-3)
    after = float(np.trace(est.L @ gradient_matrix(s)))
    assert after > before  # dL̂/dt = L̂ S L̂ / γ increases tr(L̂ S) (= tr(L̂ S L̂ S)/γ ≥ 0)
