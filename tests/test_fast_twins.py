"""Every numba kernel of controllers/fast/ against its numpy counterpart, one test per kernel, so that a drift names
the function (the closed-loop equality of the whole controller is tests/test_fast_vdc.py)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import scipy.linalg
from bodies import random_phi
from roundoff import assert_within, kernel_rtol

from controllers import adaptation
from controllers.adaptation import (
    NaturalAdaptationLaw,
    ProjectionLaw,
    RobustNaturalAdaptationLaw,
    geodesic_box_projection,
    nal_exp_step_factor,
)
from controllers.chain import forward_kinematics
from controllers.clik import CLIK
from controllers.fast import FastVDCController
from controllers.fast.kinematics import _chol6_solve, _clik, _cross_into, _joint_transforms, _matmul3, quat_from_mat9
from controllers.fast.laws import (
    _box_projection,
    _expm_half,
    _jacobi4,
    _phi_from_factor,
    _pseudo_inertia_pd,
    adapt,
    min_eig_pseudo_inertias,
    nal_body_step,
    nal_motor_step,
    projection_body_step,
    projection_motor_step,
)
from controllers.fast.layout import (
    S_FACTOR,
    S_MOTOR_INERTIA,
    S_PHI,
    S_THETA,
    W_ADAPT_SIGNAL,
    W_KAPPA_BOUND,
    W_MOTOR_KAPPA_BOUND,
    W_MOTOR_SIGNAL,
    W_NEW_FACTOR,
    W_NEW_MOTOR_INERTIA,
    W_NEW_PHI,
    W_P_JOINT,
    W_QD_R,
    W_QDD_R,
    W_R_BODY,
    W_R_JOINT,
    W_TORQUE_OFFSET,
    X_CHOL,
    X_EIG_IN,
    X_EIG_VAL,
    X_EIG_VEC,
    out_size,
)
from controllers.fast.recursion import vdc_recursion
from controllers.mujoco_reader import chain_from_mujoco, link_parameters, motor_inertias
from controllers.recursion import vdc_recursion as vdc_recursion_reference
from controllers.rigid_body import gradient_matrix, min_eig_pseudo_inertia, phi_from_pseudo_inertia, pseudo_inertia
from controllers.trajectory import CartesianTarget
from controllers.vdc import VDCController
from exo_gym.model import EXO_ARM_XML

# Budgets (tests/roundoff.py): a kernel of N dependent operations agrees with its numpy twin to N·u of the scale.
RTOL = kernel_rtol(90_000)  # 1e-11: the 7-link forward kinematics, 7 products of 3×3 rotations each ≈ 45 operations,
# of angles up to 1 rad, whose sin/cos (libm in numba, SVML in numpy) differ by an ulp; rounded up generously


NAL_STEP_RTOL = kernel_rtol(900_000)  # 1e-10: a 4×4 exponential (4500 u) times the factor, κ-scaled, ×200 margin


def _rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(b))), 1e-300))


@pytest.fixture(scope="module")
def exo():
    model = mujoco.MjModel.from_xml_path(EXO_ARM_XML)
    chain = chain_from_mujoco(model, "handle")
    return chain, link_parameters(model), motor_inertias(model)


def _fast(exo, law=None, **kw) -> FastVDCController:
    chain, phi, im = exo
    return FastVDCController(chain, phi, im, law or NaturalAdaptationLaw(10.0), **kw)


def _state(rng: np.random.Generator, n: int = 7):
    return rng.uniform(-1.0, 1.0, n), rng.normal(scale=0.5, size=n)


# ---- kinematics ↔ chain.py + clik.py ---------------------------------------------------------------------


def test_matmul3_and_cross_into() -> None:
    rng = np.random.default_rng(0)
    A, B = rng.normal(size=9), rng.normal(size=9)
    out = np.zeros(9)
    _matmul3(A, 0, B, 0, out, 0)
    # 3-term dot products: Higham's bound 3u·Σ|a_k b_k|, under 64 u of the scale for these normal draws
    assert_within(out.reshape(3, 3), A.reshape(3, 3) @ B.reshape(3, 3), kernel_rtol(64))
    a, b, c = rng.normal(size=3), rng.normal(size=3), np.zeros(3)
    _cross_into(*a, *b, c, 0)
    assert_within(c, np.cross(a, b), kernel_rtol(16))  # two products and a difference per entry


def test_quat_from_mat9() -> None:
    """Every branch of Shepperd's method (trace > 0 and each largest diagonal entry) against rotations.quat_from_mat."""
    from controllers.rotations import quat_from_mat

    rng = np.random.default_rng(12)
    mats = [scipy.linalg.expm(np.cross(np.eye(3), a)) for a in rng.normal(scale=2.0, size=(40, 3))]
    mats += [np.diag(d) for d in ([1.0, -1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, -1.0, 1.0])]
    q = np.zeros(4)
    for R in mats:
        quat_from_mat9(np.ascontiguousarray(R).reshape(9), q)
        assert_within(q, quat_from_mat(R), kernel_rtol(8))  # a sqrt, a sum of 3 and a division per entry


def test_chol6_solve() -> None:
    rng = np.random.default_rng(1)
    M = rng.normal(size=(6, 6))
    A = M @ M.T + 6 * np.eye(6)
    rhs = rng.normal(size=6)
    X = np.zeros(400)
    X[X_CHOL : X_CHOL + 36] = np.linalg.cholesky(A).reshape(36)
    X[300:306] = rhs
    _chol6_solve(X, 300, 310)
    # two 6×6 triangular solves (36 operations) of a matrix of condition ≲ 10: Higham Thm 8.5, κ·36·u ≈ 4e-14
    assert_within(X[310:316], np.linalg.solve(A, rhs), kernel_rtol(9000))


def test_joint_transforms(exo) -> None:
    chain = exo[0]
    fast = _fast(exo)
    q, _ = _state(np.random.default_rng(2))
    _joint_transforms(q, fast._C, fast._Wk, fast._X)
    kin = forward_kinematics(chain, q)
    for i in range(chain.n):
        Rj, rj = chain.joint_placement(i, q[i])
        assert _rel(fast._Wk[i, W_R_JOINT : W_R_JOINT + 9].reshape(3, 3), Rj) <= RTOL
        np.testing.assert_allclose(fast._Wk[i, W_P_JOINT : W_P_JOINT + 3], rj, rtol=RTOL, atol=1e-15)
        assert _rel(fast._Wk[i, W_R_BODY : W_R_BODY + 9].reshape(3, 3), kin.R_body[i]) <= RTOL


def test_clik(exo) -> None:
    chain = exo[0]
    fast = _fast(exo)
    ref = CLIK(chain)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, qd = _state(rng)
        quat = rng.normal(size=4)
        target = CartesianTarget(
            rng.normal(scale=0.3, size=3) + [0.3, 0, 1.2],
            quat / np.linalg.norm(quat),
            rng.normal(size=6),
            rng.normal(size=6),
        )
        out = np.zeros(out_size(7))
        _joint_transforms(q, fast._C, fast._Wk, fast._X)
        _clik(q, qd, target.pos, target.quat, target.twist, target.accel, fast._C, fast._G, fast._Wk, fast._X, out)
        r = ref.compute(q, qd, target)
        # the damped least-squares solve of J Jᵀ + λ²1 (κ up to 1/λ² ≈ 1e4 near singular poses) after the
        # kinematics: RTOL × κ of the scale
        assert _rel(fast._Wk[:7, W_QD_R], r.qd_r) <= RTOL * 100
        assert _rel(fast._Wk[:7, W_QDD_R], r.qdd_r) <= RTOL * 100
        assert _rel(out[21:27], r.error) <= RTOL * 100


# ---- recursion ↔ recursion.py ----------------------------------------------------------------------------


def test_vdc_recursion(exo) -> None:
    chain, phi, im = exo
    fast = _fast(exo)
    rng = np.random.default_rng(4)
    phis = phi * rng.uniform(0.8, 1.2, size=(7, 1))
    fast._S[:, S_PHI : S_PHI + 10] = phis
    fast._S[:, S_MOTOR_INERTIA] = im * 1.3
    for _ in range(5):
        q, qd = _state(rng)
        qd_r, qdd_r = qd + rng.normal(scale=0.1, size=7), rng.normal(size=7)
        fast._Wk[:7, W_QD_R], fast._Wk[:7, W_QDD_R] = qd_r, qdd_r
        out = np.zeros(out_size(7))
        _joint_transforms(q, fast._C, fast._Wk, fast._X)
        vdc_recursion(q, qd, fast._C, fast._G, fast._S, fast._Wk, fast._X, out)
        ref = vdc_recursion_reference(chain, q, qd, qd_r, qdd_r, phis, im * 1.3, fast.K_B, fast.k_a)
        # the forward and backward recursions over 7 links: ~500 dependent operations after the kinematics
        assert _rel(out[:7], ref.tau) <= 10 * RTOL
        assert _rel(fast._Wk[:7, W_ADAPT_SIGNAL : W_ADAPT_SIGNAL + 10], ref.s) <= 10 * RTOL
        np.testing.assert_array_equal(out[7:14], qd_r)  # a copy of the input, not a computation


# ---- laws ↔ adaptation.py ----------------------------------------------------------------------------


def test_jacobi4_and_expm_half() -> None:
    rng = np.random.default_rng(5)
    M = rng.normal(size=(4, 4))
    M = M + M.T
    X = np.zeros(400)
    X[X_EIG_IN : X_EIG_IN + 16] = M.reshape(16)
    _jacobi4(X)
    d, U = X[X_EIG_VAL : X_EIG_VAL + 4], X[X_EIG_VEC : X_EIG_VEC + 16].reshape(4, 4)
    # backward-stable symmetric eigensolvers: each eigenvalue within p(n)·u·‖M‖₂ (Weyl); sweeps of 4×4 rotations
    assert_within(np.sort(d), np.linalg.eigvalsh(M), kernel_rtol(4500))
    assert_within(U @ np.diag(d) @ U.T, M, kernel_rtol(4500))
    X[X_EIG_IN : X_EIG_IN + 16] = M.reshape(16)
    _expm_half(X, 0.3 * np.linalg.norm(M), 0.3)
    # exp by the eigendecomposition (the kernel) vs Padé with scaling and squaring (scipy): each backward stable,
    # ‖0.3 M‖ ≈ 2, so about e²·(eigensolver's p(n)) u of the scale
    assert_within(X[X_EIG_VEC : X_EIG_VEC + 16].reshape(4, 4), scipy.linalg.expm(0.3 * M), kernel_rtol(4500))


def test_phi_from_factor_and_pd_test_and_min_eig() -> None:
    rng = np.random.default_rng(6)
    phis = np.array([random_phi(rng) for _ in range(5)])
    S = np.zeros((5, 40))
    X = np.zeros(400)
    for i, p in enumerate(phis):
        F = np.linalg.cholesky(pseudo_inertia(p)) @ scipy.linalg.qr(rng.normal(size=(4, 4)))[0]
        dst = np.zeros(10)
        _phi_from_factor(F.reshape(16), 0, dst, 0)
        assert _rel(dst, phi_from_pseudo_inertia(F @ F.T)) <= kernel_rtol(4500)  # F Fᵀ: 4-term dots, then sums
        S[i, S_PHI : S_PHI + 10] = p
        assert _pseudo_inertia_pd(S, i, X)
    # λ_min by Jacobi vs LAPACK: each within p(n)·u·‖L‖ (Weyl); λ_min of these bodies ≳ 1e-3 ‖L‖, so 1e-10 of it
    np.testing.assert_allclose(
        min_eig_pseudo_inertias(phis), [min_eig_pseudo_inertia(p) for p in phis], rtol=kernel_rtol(900_000)
    )
    bad = phis[0].copy()
    bad[4:7] = [1.0, 1.0, 3.0]  # I_c = diag(1, 1, 3), m = 1: M ≻ 0 but L indefinite
    bad[0], bad[1:4], bad[7:] = 1.0, 0.0, 0.0
    S[0, S_PHI : S_PHI + 10] = bad
    assert min_eig_pseudo_inertia(bad) < 0 and not _pseudo_inertia_pd(S, 0, X)
    assert min_eig_pseudo_inertias(bad[None])[0] == pytest.approx(min_eig_pseudo_inertia(bad), rel=kernel_rtol(900_000))


@pytest.mark.parametrize("robust", [False, True])
def test_nal_body_step(exo, robust: bool) -> None:
    rho = 1.05
    law = RobustNaturalAdaptationLaw(10.0, rho=rho) if robust else NaturalAdaptationLaw(10.0)
    fast = _fast(exo, law)
    rng = np.random.default_rng(7)
    c = fast.dt / 10.0
    for i in range(7):
        s = rng.normal(scale=300.0, size=10)
        fast._Wk[i, W_ADAPT_SIGNAL : W_ADAPT_SIGNAL + 10] = s
        F = fast._S[i, S_FACTOR : S_FACTOR + 16].reshape(4, 4).copy()
        out = np.zeros(out_size(7))
        assert nal_body_step(fast._C, fast._G, fast._S, fast._Wk, fast._X, out, i, robust) >= 0
        F_ref, kappa = nal_exp_step_factor(F, gradient_matrix(s), c)
        if robust:
            K0 = fast._C[i, 91:107].reshape(4, 4)
            F_ref, _ = geodesic_box_projection(F_ref, K0, np.linalg.inv(K0), rho)
        F_new = fast._Wk[i, W_NEW_FACTOR : W_NEW_FACTOR + 16].reshape(4, 4)
        # one NAL step: a 4×4 exponential (4500 u above) and its product with the factor; NAL_STEP_RTOL
        assert _rel(F_new @ F_new.T, F_ref @ F_ref.T) <= NAL_STEP_RTOL
        assert _rel(fast._Wk[i, W_NEW_PHI : W_NEW_PHI + 10], phi_from_pseudo_inertia(F_ref @ F_ref.T)) <= NAL_STEP_RTOL
        assert fast._Wk[i, W_KAPPA_BOUND] >= kappa * (1 - 1e-12)  # the kernel keeps the Frobenius bound of κ


def test_box_projection(exo) -> None:
    rho = 1.5
    fast = _fast(exo, RobustNaturalAdaptationLaw(10.0, rho=rho))
    rng = np.random.default_rng(8)
    for i in range(7):
        K0 = fast._C[i, 91:107].reshape(4, 4)
        F = K0 @ scipy.linalg.qr(rng.normal(size=(4, 4)))[0] @ np.diag(np.exp(rng.uniform(-1, 1, 4)))
        fast._Wk[i, W_NEW_FACTOR : W_NEW_FACTOR + 16] = F.reshape(16)
        _box_projection(fast._C, i, rho, fast._Wk[i], fast._X)
        F_ref, _ = geodesic_box_projection(F, K0, np.linalg.inv(K0), rho)
        F_new = fast._Wk[i, W_NEW_FACTOR : W_NEW_FACTOR + 16].reshape(4, 4)
        assert _rel(F_new @ F_new.T, F_ref @ F_ref.T) <= NAL_STEP_RTOL


@pytest.mark.parametrize("robust", [False, True])
def test_nal_motor_step(exo, robust: bool) -> None:
    law = RobustNaturalAdaptationLaw(10.0, rho=1.2) if robust else NaturalAdaptationLaw(10.0)
    fast = _fast(exo, law)
    rng = np.random.default_rng(9)
    for i in range(7):
        est = law.motor_estimator(float(fast._S[i, S_MOTOR_INERTIA]))
        for _ in range(20):
            sm = float(rng.normal(scale=2000.0))
            fast._Wk[i, W_MOTOR_SIGNAL] = sm
            assert nal_motor_step(fast._C, fast._G, fast._S, fast._Wk, fast._X, i, robust) >= 0
            est.update(np.array([sm]), fast.dt)
            assert fast._Wk[i, W_NEW_MOTOR_INERTIA] == pytest.approx(
                est.phi[0], rel=kernel_rtol(900)
            )  # a scalar exp step
            assert fast._Wk[i, W_MOTOR_KAPPA_BOUND] == pytest.approx(est.kappa, rel=kernel_rtol(900))
            fast._S[i, S_MOTOR_INERTIA] = fast._Wk[i, W_NEW_MOTOR_INERTIA]


def test_projection_steps(exo) -> None:
    law = ProjectionLaw(np.linspace(0.5, 2.0, 13), relative_bound=0.3, rho_a=0.5)
    fast = _fast(exo, law)
    chain, phi, im = exo
    rng = np.random.default_rng(10)
    for i in range(7):
        body, motor = law.body_estimator(phi[i]), law.motor_estimator(float(im[i]))
        for _ in range(20):
            s, sm = rng.normal(scale=50.0, size=10), float(rng.normal(scale=0.05))
            fast._Wk[i, W_ADAPT_SIGNAL : W_ADAPT_SIGNAL + 10], fast._Wk[i, W_MOTOR_SIGNAL] = s, sm
            projection_body_step(fast._C, fast._G, fast._S, fast._Wk, fast._X, i)
            projection_motor_step(fast._C, fast._G, fast._S, fast._Wk, i)
            body.update(s, fast.dt)
            motor.update(np.array([sm]), fast.dt)
            np.testing.assert_allclose(
                fast._Wk[i, W_NEW_FACTOR : W_NEW_FACTOR + 13], body.theta, rtol=kernel_rtol(900), atol=1e-15
            )
            np.testing.assert_allclose(  # one projection step of the box law: ~100 operations (rtol 1e-13)
                fast._Wk[i, W_NEW_PHI : W_NEW_PHI + 10], body.phi, rtol=kernel_rtol(900), atol=1e-15
            )
            assert fast._Wk[i, W_NEW_MOTOR_INERTIA] == pytest.approx(
                motor.phi[0], rel=kernel_rtol(900)
            )  # a clipped scalar step
            fast._S[i, S_THETA : S_THETA + 13] = fast._Wk[i, W_NEW_FACTOR : W_NEW_FACTOR + 13]
            fast._S[i, S_MOTOR_INERTIA] = fast._Wk[i, W_NEW_MOTOR_INERTIA]
    assert adaptation.ProjectionLaw is ProjectionLaw


def test_adapt_saturation_and_freeze(exo) -> None:
    """The adaptation stage's saturation test equals VDCController's, and a frozen step leaves S untouched."""
    chain, phi, im = exo
    limits = np.full(7, 3.0)
    fast = _fast(exo, RobustNaturalAdaptationLaw(10.0), torque_limits=limits)
    ref = VDCController(chain, phi, im, RobustNaturalAdaptationLaw(10.0), torque_limits=limits)
    rng = np.random.default_rng(11)
    for _ in range(10):
        tau, offset = rng.normal(scale=3.0, size=7), rng.normal(scale=1.0, size=7)
        out = np.zeros(out_size(7))
        out[:7] = tau
        fast._Wk[:7, W_TORQUE_OFFSET] = offset
        fast._Wk[:7, W_ADAPT_SIGNAL : W_ADAPT_SIGNAL + 10] = rng.normal(size=(7, 10))
        S_before = fast._S.copy()
        status = adapt(rng.normal(size=7), fast._C, fast._G, fast._S, fast._Wk, fast._X, out)
        assert status >= 0
        expected = ref._saturated(tau, offset)
        np.testing.assert_array_equal(out[230:237] != 0.0, expected)
        if expected.any():
            assert out[237] == 0.0 and np.array_equal(fast._S, S_before)
        else:
            assert out[237] == 1.0
