"""Tests of the rigid-body algebra (controllers/rigid_body.py), docs/design.md §3 and paper eqs. (2), (14)–(18)."""

from __future__ import annotations

import numpy as np
import pytest
from bodies import random_body, random_phi, random_rotation
from hypothesis import given, settings
from hypothesis import strategies as st

from controllers.rigid_body import (
    check_physically_consistent,
    coriolis_matrix,
    gradient_matrix,
    gravity_wrench,
    inertia_from_phi,
    is_physically_consistent,
    min_eig_pseudo_inertia,
    paper_coriolis_matrix,
    phi_from_mass_com_inertia,
    phi_from_pseudo_inertia,
    pseudo_inertia,
    regressor,
    spatial_mass_matrix,
    transform_pseudo_inertia,
    velocity_transform,
    zhu_theta_from_mass_com_inertia,
    zhu_to_phi_matrix,
)

seeds = st.integers(min_value=0, max_value=2**32 - 1)
FAST = settings(max_examples=60, deadline=None)


def phi_of_points(m: np.ndarray, x: np.ndarray) -> np.ndarray:
    """φ of point masses m_k at x_k from the definitions: h = Σ m x, Ī = Σ m (xᵀx 1 − x xᵀ)."""
    I_bar = np.einsum(
        "k,kij->ij", m, np.einsum("ki,ki->k", x, x)[:, None, None] * np.eye(3) - x[:, :, None] * x[:, None, :]
    )
    h = m @ x
    return np.array([m.sum(), *h, I_bar[0, 0], I_bar[1, 1], I_bar[2, 2], I_bar[0, 1], I_bar[1, 2], I_bar[0, 2]])


# --------------------------------------------------------------------------------------------------------
# Regressor and Coriolis
# --------------------------------------------------------------------------------------------------------


@FAST
@given(seeds)
def test_regressor_matches_dynamics(seed: int) -> None:
    """W φ = M A_r + C(ω) V_r + G (eq. 15) for random φ, ω, V_r, A_r, g_b."""
    rng = np.random.default_rng(seed)
    phi = random_phi(rng)
    omega, V_r, A_r = rng.normal(size=3), rng.normal(size=6), rng.normal(size=6)
    g_b = random_rotation(rng).T @ np.array([0.0, 0.0, 9.81])
    W = regressor(omega, V_r, A_r, g_b)
    rhs = spatial_mass_matrix(phi) @ A_r + coriolis_matrix(phi, omega) @ V_r + gravity_wrench(phi, g_b)
    assert W.shape == (6, 10)
    np.testing.assert_allclose(W @ phi, rhs, rtol=1e-12, atol=1e-10)


def newton_euler_bias(phi: np.ndarray, V: np.ndarray) -> np.ndarray:
    """Bias wrench in momentum form, independent of coriolis_matrix: p = m v − h×ω, l = h×v + Īω,
    f = ω×p, n = ω×l + v×p."""
    m, h, I_bar = phi[0], phi[1:4], inertia_from_phi(phi)
    v, w = V[:3], V[3:]
    p = m * v - np.cross(h, w)
    l_ = np.cross(h, v) + I_bar @ w
    return np.concatenate([np.cross(w, p), np.cross(w, l_) + np.cross(v, p)])


def test_momentum_is_M_V() -> None:
    """Sanity of the reference: [p; l] = M V."""
    rng = np.random.default_rng(0)
    phi, V = random_phi(rng), rng.normal(size=6)
    m, h, I_bar = phi[0], phi[1:4], inertia_from_phi(phi)
    pl = np.concatenate([m * V[:3] - np.cross(h, V[3:]), np.cross(h, V[:3]) + I_bar @ V[3:]])
    np.testing.assert_allclose(spatial_mass_matrix(phi) @ V, pl, atol=1e-12)


@FAST
@given(seeds)
def test_coriolis_skew_and_newton_euler(seed: int) -> None:
    rng = np.random.default_rng(seed)
    phi, V = random_phi(rng), rng.normal(size=6)
    C = coriolis_matrix(phi, V[3:])
    np.testing.assert_allclose(C + C.T, 0.0, atol=1e-12)
    np.testing.assert_allclose(C @ V, newton_euler_bias(phi, V), rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(paper_coriolis_matrix(phi, V[3:]) @ V, newton_euler_bias(phi, V), rtol=1e-12, atol=1e-10)


def test_paper_coriolis_is_not_skew() -> None:
    """Eq. (14) as printed gives the right bias but C + Cᵀ ≠ 0, so eᵀ C e ≠ 0 (the proof of eqs. 44–45 fails)."""
    rng = np.random.default_rng(7)
    phi = random_phi(rng)
    omega = rng.normal(size=3)
    Cp = paper_coriolis_matrix(phi, omega)
    assert np.linalg.norm(Cp + Cp.T) > 1e-2 * np.linalg.norm(Cp)
    e = rng.normal(size=6)  # V_r − V
    C = coriolis_matrix(phi, omega)
    assert abs(e @ C @ e) < 1e-12
    assert abs(e @ Cp @ e) > 1e-3


@FAST
@given(seeds)
def test_spatial_mass_matrix_positive_for_physical_body(seed: int) -> None:
    rng = np.random.default_rng(seed)
    M = spatial_mass_matrix(random_phi(rng))
    np.testing.assert_allclose(M, M.T)
    assert np.linalg.eigvalsh(M)[0] > 0.0


# --------------------------------------------------------------------------------------------------------
# Pseudo-inertia and gradient matrix
# --------------------------------------------------------------------------------------------------------


@FAST
@given(seeds)
def test_trace_identity(seed: int) -> None:
    """tr(f(φ) S(s)) = φᵀ s for arbitrary φ (not only physical) and s."""
    rng = np.random.default_rng(seed)
    phi, s = rng.normal(size=10), rng.normal(size=10)
    S = gradient_matrix(s)
    np.testing.assert_allclose(S, S.T)
    assert np.trace(pseudo_inertia(phi) @ S) == pytest.approx(phi @ s, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("k", range(10))
def test_trace_identity_unit_vectors(k: int) -> None:
    """Each φ entry separately: tr(f(e_k) S(s)) = s_k (catches index slips between the 10 entries)."""
    rng = np.random.default_rng(k)
    s = rng.normal(size=10)
    e = np.zeros(10)
    e[k] = 1.0
    assert np.trace(pseudo_inertia(e) @ gradient_matrix(s)) == pytest.approx(s[k], abs=1e-13)


def test_gradient_matrix_entries() -> None:
    """Explicit entries (docs/design.md §3): ½ on the h block and the products, sums on the diagonal."""
    s = np.arange(1.0, 11.0)  # s_m=1, s_h=(2,3,4), s_xx=5, s_yy=6, s_zz=7, s_xy=8, s_yz=9, s_xz=10
    S = gradient_matrix(s)
    assert S[3, 3] == 1.0
    assert (S[0, 3], S[1, 3], S[2, 3]) == (1.0, 1.5, 2.0)
    assert (S[3, 0], S[3, 1], S[3, 2]) == (1.0, 1.5, 2.0)
    assert (S[0, 0], S[1, 1], S[2, 2]) == (13.0, 12.0, 11.0)
    assert (S[0, 1], S[1, 2], S[0, 2]) == (-4.0, -4.5, -5.0)


def test_pseudo_inertia_entries() -> None:
    phi = np.array([2.0, 0.1, 0.2, 0.3, 1.0, 2.0, 4.0, 0.5, 0.6, 0.7])
    L = pseudo_inertia(phi)
    assert L[3, 3] == 2.0
    np.testing.assert_array_equal(L[:3, 3], [0.1, 0.2, 0.3])
    np.testing.assert_allclose(np.diag(L)[:3], [2.5, 1.5, -0.5])  # ½ tr Ī − Ī_ii, tr Ī = 7
    assert (L[0, 1], L[1, 2], L[0, 2]) == (-0.5, -0.6, -0.7)


@FAST
@given(seeds)
def test_pseudo_inertia_roundtrip(seed: int) -> None:
    rng = np.random.default_rng(seed)
    phi = rng.normal(size=10)
    np.testing.assert_allclose(phi_from_pseudo_inertia(pseudo_inertia(phi)), phi, atol=1e-12)


@FAST
@given(seeds)
def test_pseudo_inertia_of_point_masses(seed: int) -> None:
    """L = Σ m_k [x_k; 1][x_k; 1]ᵀ (eq. 16) matches f(φ) with φ computed from the point masses directly."""
    rng = np.random.default_rng(seed)
    m, x = rng.uniform(0.1, 2.0, 5), rng.normal(size=(5, 3))
    xh = np.hstack([x, np.ones((5, 1))])
    L_direct = np.einsum("k,ki,kj->ij", m, xh, xh)
    phi = phi_of_points(m, x)
    np.testing.assert_allclose(pseudo_inertia(phi), L_direct, atol=1e-12)
    assert is_physically_consistent(phi)


def test_triangle_violating_body_rejected() -> None:
    """m = 1, I_c = diag(1, 1, 3): M ≻ 0 but L indefinite (Izz > Ixx + Iyy)."""
    phi = phi_from_mass_com_inertia(1.0, np.zeros(3), np.diag([1.0, 1.0, 3.0]))
    assert np.linalg.eigvalsh(spatial_mass_matrix(phi))[0] > 0.0
    assert min_eig_pseudo_inertia(phi) < 0.0
    assert not is_physically_consistent(phi)
    with pytest.raises(ValueError, match="not physically consistent"):
        check_physically_consistent(phi)


@FAST
@given(seeds)
def test_random_physical_bodies_accepted(seed: int) -> None:
    rng = np.random.default_rng(seed)
    assert is_physically_consistent(random_phi(rng))


def test_check_phi_shape() -> None:
    with pytest.raises(ValueError, match=r"shape \(10,\)"):
        check_physically_consistent(np.ones(9))
    with pytest.raises(ValueError, match="finite"):
        check_physically_consistent(np.full(10, np.nan))


@FAST
@given(seeds)
def test_merging_bodies_equals_point_masses(seed: int) -> None:
    """Two rigid clusters of point masses, each in its own frame: H L Hᵀ summed = L of all points in the link frame."""
    rng = np.random.default_rng(seed)
    L_total = np.zeros((4, 4))
    L_direct = np.zeros((4, 4))
    for _ in range(2):
        m, x = rng.uniform(0.1, 2.0, 4), rng.normal(size=(4, 3))  # child frame coordinates
        R, p = random_rotation(rng), rng.normal(size=3)  # child → link
        phi_child = phi_of_points(m, x)
        L_total += transform_pseudo_inertia(pseudo_inertia(phi_child), R, p)
        x_link = x @ R.T + p
        xh = np.hstack([x_link, np.ones((4, 1))])
        L_direct += np.einsum("k,ki,kj->ij", m, xh, xh)
    np.testing.assert_allclose(L_total, L_direct, rtol=1e-12, atol=1e-12)


# --------------------------------------------------------------------------------------------------------
# Zhu's θ, velocity transform
# --------------------------------------------------------------------------------------------------------


@FAST
@given(seeds)
def test_zhu_theta_maps_to_phi(seed: int) -> None:
    rng = np.random.default_rng(seed)
    m, com, Ic = random_body(rng)
    theta = zhu_theta_from_mass_com_inertia(m, com, Ic)
    T = zhu_to_phi_matrix()
    assert T.shape == (10, 13)
    np.testing.assert_allclose(T @ theta, phi_from_mass_com_inertia(m, com, Ic), rtol=1e-12, atol=1e-12)


@FAST
@given(seeds)
def test_velocity_transform_power_and_kinematics(seed: int) -> None:
    """ᴮV = Uᵀ ᴬV is the rigid-body velocity of frame B, ᴬF = U ᴮF the moment transfer, and power is preserved."""
    rng = np.random.default_rng(seed)
    R, r = random_rotation(rng), rng.normal(size=3)
    U = velocity_transform(R, r)
    VA, FB = rng.normal(size=6), rng.normal(size=6)
    vA, wA = VA[:3], VA[3:]
    VB_ref = np.concatenate([R.T @ (vA + np.cross(wA, r)), R.T @ wA])  # velocity of B's origin, in B
    FA_ref = np.concatenate([R @ FB[:3], R @ FB[3:] + np.cross(r, R @ FB[:3])])  # moment about A's origin
    VB, FA = U.T @ VA, U @ FB
    np.testing.assert_allclose(VB, VB_ref, atol=1e-12)
    np.testing.assert_allclose(FA, FA_ref, atol=1e-12)
    assert VB @ FB == pytest.approx(VA @ FA, rel=1e-12, abs=1e-12)
