"""Numba implementation of one whole VDC controller step (CLIK + forward/backward recursion + adaptation).

``FastVDCController`` is a drop-in for ``controllers.vdc.VDCController`` (same constructor, same public
methods and properties, a light ``last`` diagnostics object). The readable numpy implementation in
``controllers.vdc`` / ``clik`` / ``recursion`` / ``adaptation`` stays the reference: ``tests/test_fast_vdc.py``
checks that both give the same torques and estimates to ≤ 1e-9 relative over closed-loop runs.

The hot path is one ``@njit(cache=True)`` kernel written as explicit scalar loops over a few packed,
preallocated float64 arrays (no allocation inside the kernel):

* ``C`` (n+1, CW): per-joint constants (axis, anchor, ϰ, fixed placement, K_B, k_a, q_pref, projection boxes);
  row n holds the end-effector placement;
* ``G`` (GW,): global constants (gravity, ξ, damping, null-space gain, law, c = dt/γ, ρ, ...);
* ``S`` (n, SW): the controller state (φ̂, the NAL factor F with L̂ = F Fᵀ, Zhu's θ̂, Î_m);
* ``Wk`` (n+1, WW), ``X`` (XW,): work arrays;
* ``out``: a fresh 1-D array per step holding τ, q̇_r, q̈_r, e, a κ bound, the motor κ, Î_m, φ̂ after the update
  and c M of every body (``FastDiagnostics`` views it; λ_min(L̂) and κ are computed lazily, only when read).

Differences from the reference that change only round-off:

* CLIK: q̇_r = z + Jᵀ A⁻¹ (y − J z) and q̈_r = ż + J̇ᵀ w + Jᵀ A⁻¹ (ẏ − J̇ z − J ż − Ȧ w), w = A⁻¹ (y − J z),
  A = J Jᵀ + λ² 1 — the reference's J⁺ / N / J̇⁺ / Ṅ expressions multiplied out, with two Cholesky solves
  instead of an explicit 6×6 inverse;
* NAL: F⁺ = F exp(c M / 2), M = Fᵀ S F, with a scaling-and-squaring Taylor series for the 4×4 exponential
  instead of the eigendecomposition F U diag(exp(c d / 2)). The factor differs from the reference's by an
  orthogonal matrix, but L̂⁺ = F exp(c M) Fᵀ (and hence φ̂) is the same (see ``adaptation.nal_exp_step_factor``).
  κ = c·max|eig(M)| is not needed for the step: the kernel stores c M and ``last.kappa`` computes κ on access;
  the kernel only decides the κ > 1 warning, from the bound c‖M‖_F and, when that exceeds 1, an exact 4×4 cyclic
  Jacobi eigensolver (measured: the Jacobi on every body cost ~0.5 µs per body, the Taylor series ~0.2 µs).

Not provided (use the reference controller): per-estimator objects (``bodies``/``motors``), the full
``RecursionResult``/``CLIKResult`` in ``last`` (so no ``accompanying_functions``/``virtual_power_flows``).
The gains are read from ``law``, ``clik`` and the arguments at construction; later changes to those objects
are not seen.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from numba import njit

from controllers.adaptation import (
    BOX_TOL,
    KAPPA_WARN,
    AdaptationLaw,
    FixedLaw,
    NaturalAdaptationLaw,
    ProjectionLaw,
    RobustNaturalAdaptationLaw,
    theta_from_phi,
)
from controllers.chain import Chain
from controllers.clik import CLIK
from controllers.errors import ControllerDivergence, estimate_failure
from controllers.rigid_body import pseudo_inertia
from controllers.trajectory import CartesianTarget
from controllers.vdc import TuningCount, check_torque_limits, check_vdc_arguments

SUPPORTED_LAWS = (FixedLaw, NaturalAdaptationLaw, RobustNaturalAdaptationLaw, ProjectionLaw)
"""The adaptation laws the kernel implements (other laws run on the reference ``VDCController``)."""

# ---- packed layouts (column offsets; numba treats module-level ints as compile-time constants) -------------
# C: per-joint constants, shape (n+1, CW)
C_AX, C_AN, C_KP, C_FR, C_FP, C_KB, C_KA, C_QP, C_LO, C_HI, C_MLO, C_MHI = 0, 3, 6, 12, 21, 24, 60, 61, 62, 75, 88, 89
C_LIM, C_K0, C_K0I, C_LLO, C_LHI = 90, 91, 107, 123, 124  # torque limit; robust NAL: K₀, K₀⁻¹, log(I₀/ρ), log(ρ I₀)
CW = 125
# G: global constants
G_GRAV, G_XI, G_DAMP, G_KN, G_LAW, G_C, G_CA, G_RHO, G_RHOA, G_ADAPTM, G_DT = 0, 3, 39, 40, 41, 42, 43, 44, 57, 58, 59
G_BOX, G_FREEZE = 60, 61  # robust NAL: box ratio ρ; 1.0: no adaptation in a step with a clipped torque
GW = 62
# S: state, shape (n, SW)
S_PHI, S_F, S_TH, S_IM = 0, 10, 26, 39
SW = 40
# Wk: per-joint work, shape (n+1, WW)
W_RJ, W_RJP, W_RB, W_AW, W_CW, W_OW, W_CV, W_J, W_JD = 0, 9, 12, 21, 24, 27, 30, 33, 39
W_FS, W_S, W_NEW, W_NPHI, W_NIM, W_Z, W_ZD, W_T1, W_T2, W_SM, W_KAP, W_KAPM = (
    45, 51, 61, 77, 87, 88, 89, 90, 91, 92, 93, 94)
W_QDR_, W_QDDR_ = 95, 96  # q̇_r, q̈_r staged for the recursion
W_RT = 97  # world rotation of {T_{i-1}} (= R_world of link i−1 · fixed_R[i]), shared by FK and the recursion
W_OFF = 106  # torque added after the controller (an RL residual), set by the wrapper; counted in the clip
WW = 107
# X: scratch vector
X_A, X_LC, X_E, X_Y, X_YD, X_B, X_W1, X_CV, X_T1, X_T2 = 0, 36, 72, 78, 84, 90, 96, 102, 108, 114
X_R, X_P, X_W, X_V, X_T9, X_Q, X_QD, X_QE = 120, 129, 132, 135, 138, 147, 151, 155
X_VT, X_VRT, X_ART, X_VB, X_VRB, X_ARB, X_REL, X_REG, X_E6, X_FR, X_FT, X_GB = (
    160, 166, 172, 178, 184, 190, 196, 202, 262, 268, 274, 280)
X_SG, X_M4, X_U4, X_FU, X_D4, X_MS = 283, 299, 315, 331, 347, 352
X_ERRI = 368  # index of the link/joint an error or a broken estimate refers to
XW = 369

LAW_FIXED, LAW_NAL, LAW_PROJECTION, LAW_NAL_ROBUST = 0, 1, 2, 3

# kernel status codes (> 0: bit flags, < 0: errors)
ST_BODY_KAPPA, ST_MOTOR_KAPPA, ST_BAD_ESTIMATE = 1, 2, 4
ERR_Q, ERR_QD, ERR_QUAT, ERR_TARGET, ERR_QDR, ERR_QDDR = -1, -2, -3, -4, -5, -6
ERR_SIGNAL, ERR_NAL, ERR_SHAPE, ERR_MOTOR = -7, -8, -9, -10
QUAT_NORM_TOL = 1e-6
KAPPA_WARN_ = float(KAPPA_WARN)
BOX_TOL_ = float(BOX_TOL)


def out_size(n: int) -> int:
    """τ, q̇_r, q̈_r (3n), e (6), κ bounds, motor κ, Î_m (3n), φ̂ (10n), c M (16n), saturated (n), adapted (1)."""
    return 33 * n + 7


# ------------------------------------------------------------------------------------------------------------
# numba kernels
# ------------------------------------------------------------------------------------------------------------


@njit(cache=True)
def _joint_transforms(q, C, Wk, X):
    """Rj = Rot(a, q), rj = p − Rj p for every joint, and the world rotation of every link."""
    n = q.shape[0]
    for k in range(9):
        X[X_R + k] = 0.0
    X[X_R] = X[X_R + 4] = X[X_R + 8] = 1.0
    for i in range(n):
        x, y, z = C[i, C_AX], C[i, C_AX + 1], C[i, C_AX + 2]
        c, s = math.cos(q[i]), math.sin(q[i])
        cc = 1.0 - c
        w = Wk[i]
        w[W_RJ + 0] = c + x * x * cc
        w[W_RJ + 1] = x * y * cc - z * s
        w[W_RJ + 2] = x * z * cc + y * s
        w[W_RJ + 3] = y * x * cc + z * s
        w[W_RJ + 4] = c + y * y * cc
        w[W_RJ + 5] = y * z * cc - x * s
        w[W_RJ + 6] = z * x * cc - y * s
        w[W_RJ + 7] = z * y * cc + x * s
        w[W_RJ + 8] = c + z * z * cc
        for r in range(3):
            acc = 0.0
            for k in range(3):
                acc += w[W_RJ + 3 * r + k] * C[i, C_AN + k]
            w[W_RJP + r] = C[i, C_AN + r] - acc
        # R_T = R_world @ fixed_R[i] (kept for the FK in _clik); R_world = R_T @ Rj
        _matmul3(X, X_R, C[i], C_FR, w, W_RT)
        _matmul3(w, W_RT, w, W_RJ, w, W_RB)
        for k in range(9):
            X[X_R + k] = w[W_RB + k]


@njit(cache=True)
def _matmul3(A, ao, B, bo, out, oo):
    """out[oo:oo+9] = A[ao:ao+9] @ B[bo:bo+9] for row-major 3×3 blocks of flat arrays (out may not alias A/B)."""
    for r in range(3):
        for k in range(3):
            acc = 0.0
            for j in range(3):
                acc += A[ao + 3 * r + j] * B[bo + 3 * j + k]
            out[oo + 3 * r + k] = acc


@njit(cache=True)
def _cross_into(ax, ay, az, bx, by, bz, out, o):
    out[o] = ay * bz - az * by
    out[o + 1] = az * bx - ax * bz
    out[o + 2] = ax * by - ay * bx


@njit(cache=True)
def _chol6_solve(X, rhs_o, out_o):
    """Solve A x = rhs with the Cholesky factor in X[X_LC] (lower, row-major 6×6)."""
    for r in range(6):
        acc = X[rhs_o + r]
        for k in range(r):
            acc -= X[X_LC + 6 * r + k] * X[out_o + k]
        X[out_o + r] = acc / X[X_LC + 7 * r]
    for r in range(5, -1, -1):
        acc = X[out_o + r]
        for k in range(r + 1, 6):
            acc -= X[X_LC + 6 * k + r] * X[out_o + k]
        X[out_o + r] = acc / X[X_LC + 7 * r]


@njit(cache=True)
def _clik(q, qd, pos, quat, twist, accel, C, G, Wk, X, out):
    """Forward kinematics, J, J̇, pose error, and q̇_r, q̈_r (eq. 36 with the analytic derivative)."""
    n = q.shape[0]
    # --- forward kinematics in the world frame (as chain.forward_kinematics) ---
    for k in range(9):
        X[X_R + k] = 0.0
    X[X_R] = X[X_R + 4] = X[X_R + 8] = 1.0
    for k in range(3):
        X[X_P + k] = 0.0
        X[X_W + k] = 0.0
        X[X_V + k] = 0.0
    for i in range(n + 1):
        # p_new = p + R fixed_p[i]; v += w × (p_new − p); R = R fixed_R[i]
        wi = Wk[i]
        d0 = X[X_R] * C[i, C_FP] + X[X_R + 1] * C[i, C_FP + 1] + X[X_R + 2] * C[i, C_FP + 2]
        d1 = X[X_R + 3] * C[i, C_FP] + X[X_R + 4] * C[i, C_FP + 1] + X[X_R + 5] * C[i, C_FP + 2]
        d2 = X[X_R + 6] * C[i, C_FP] + X[X_R + 7] * C[i, C_FP + 1] + X[X_R + 8] * C[i, C_FP + 2]
        p0, p1, p2 = X[X_P] + d0, X[X_P + 1] + d1, X[X_P + 2] + d2
        e0, e1, e2 = p0 - X[X_P], p1 - X[X_P + 1], p2 - X[X_P + 2]
        w0, w1, w2 = X[X_W], X[X_W + 1], X[X_W + 2]
        X[X_V] += w1 * e2 - w2 * e1
        X[X_V + 1] += w2 * e0 - w0 * e2
        X[X_V + 2] += w0 * e1 - w1 * e0
        X[X_P], X[X_P + 1], X[X_P + 2] = p0, p1, p2
        if i == n:  # the end-effector frame: R_ee = R_world of the last link @ fixed_R[n]
            _matmul3(X, X_R, C[n], C_FR, X, X_T9)
            for k in range(9):
                X[X_R + k] = X[X_T9 + k]
            break
        for k in range(9):
            X[X_R + k] = wi[W_RT + k]  # = R fixed_R[i], computed by _joint_transforms
        # axis and anchor in the world frame
        for r in range(3):
            a_acc = 0.0
            c_acc = 0.0
            rj_acc = 0.0
            for k in range(3):
                a_acc += X[X_R + 3 * r + k] * C[i, C_AX + k]
                c_acc += X[X_R + 3 * r + k] * C[i, C_AN + k]
                rj_acc += X[X_R + 3 * r + k] * wi[W_RJP + k]
            wi[W_AW + r] = a_acc
            wi[W_CW + r] = X[X_P + r] + c_acc
            X[X_T1 + r] = X[X_P + r] + rj_acc  # p_b
        e0, e1, e2 = wi[W_CW] - X[X_P], wi[W_CW + 1] - X[X_P + 1], wi[W_CW + 2] - X[X_P + 2]
        wi[W_CV] = X[X_V] + (w1 * e2 - w2 * e1)
        wi[W_CV + 1] = X[X_V + 1] + (w2 * e0 - w0 * e2)
        wi[W_CV + 2] = X[X_V + 2] + (w0 * e1 - w1 * e0)
        for k in range(3):
            X[X_W + k] += wi[W_AW + k] * qd[i]
            wi[W_OW + k] = X[X_W + k]
        w0, w1, w2 = X[X_W], X[X_W + 1], X[X_W + 2]
        e0, e1, e2 = X[X_T1] - wi[W_CW], X[X_T1 + 1] - wi[W_CW + 1], X[X_T1 + 2] - wi[W_CW + 2]
        X[X_V] = wi[W_CV] + (w1 * e2 - w2 * e1)
        X[X_V + 1] = wi[W_CV + 1] + (w2 * e0 - w0 * e2)
        X[X_V + 2] = wi[W_CV + 2] + (w0 * e1 - w1 * e0)
        for k in range(3):
            X[X_P + k] = X[X_T1 + k]
        for k in range(9):
            X[X_R + k] = wi[W_RB + k]  # = R fixed_R[i] Rj, computed by _joint_transforms
    # now X_P = p_ee, X_V = v_ee, X_W = ω_ee, X_R = R_ee
    # --- Jacobian and its derivative (columns in Wk rows) ---
    for i in range(n):
        wi = Wk[i]
        ax, ay, az = wi[W_AW], wi[W_AW + 1], wi[W_AW + 2]
        r0, r1, r2 = X[X_P] - wi[W_CW], X[X_P + 1] - wi[W_CW + 1], X[X_P + 2] - wi[W_CW + 2]
        _cross_into(ax, ay, az, r0, r1, r2, wi, W_J)
        wi[W_J + 3], wi[W_J + 4], wi[W_J + 5] = ax, ay, az
        o0, o1, o2 = wi[W_OW], wi[W_OW + 1], wi[W_OW + 2]
        ad0, ad1, ad2 = o1 * az - o2 * ay, o2 * ax - o0 * az, o0 * ay - o1 * ax
        rd0, rd1, rd2 = X[X_V] - wi[W_CV], X[X_V + 1] - wi[W_CV + 1], X[X_V + 2] - wi[W_CV + 2]
        wi[W_JD] = (ad1 * r2 - ad2 * r1) + (ay * rd2 - az * rd1)
        wi[W_JD + 1] = (ad2 * r0 - ad0 * r2) + (az * rd0 - ax * rd2)
        wi[W_JD + 2] = (ad0 * r1 - ad1 * r0) + (ax * rd1 - ay * rd0)
        wi[W_JD + 3], wi[W_JD + 4], wi[W_JD + 5] = ad0, ad1, ad2
    # --- orientation: quat_from_mat (Shepperd, w ≥ 0, normalised) ---
    R = X[X_R:X_R + 9]
    tr = R[0] + R[4] + R[8]
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        qw, qx, qy, qz = 0.25 * s, (R[7] - R[5]) / s, (R[2] - R[6]) / s, (R[3] - R[1]) / s
    elif R[0] > R[4] and R[0] > R[8]:
        s = 2.0 * math.sqrt(1.0 + R[0] - R[4] - R[8])
        qw, qx, qy, qz = (R[7] - R[5]) / s, 0.25 * s, (R[1] + R[3]) / s, (R[2] + R[6]) / s
    elif R[4] > R[8]:
        s = 2.0 * math.sqrt(1.0 + R[4] - R[0] - R[8])
        qw, qx, qy, qz = (R[2] - R[6]) / s, (R[1] + R[3]) / s, 0.25 * s, (R[5] + R[7]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + R[8] - R[0] - R[4])
        qw, qx, qy, qz = (R[3] - R[1]) / s, (R[2] + R[6]) / s, (R[5] + R[7]) / s, 0.25 * s
    if qw < 0.0:
        qw, qx, qy, qz = -qw, -qx, -qy, -qz
    nq = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    qw, qx, qy, qz = qw / nq, qx / nq, qy / nq, qz / nq
    dw, dx, dy, dz = quat[0], quat[1], quat[2], quat[3]
    if dw * qw + dx * qx + dy * qy + dz * qz < 0.0:
        dw, dx, dy, dz = -dw, -dx, -dy, -dz
    # q_e = quat_d ⊗ conj(quat)
    bx, by, bz = -qx, -qy, -qz
    ew = dw * qw - dx * bx - dy * by - dz * bz
    ex = dw * bx + dx * qw + dy * bz - dz * by
    ey = dw * by - dx * bz + dy * qw + dz * bx
    ez = dw * bz + dx * by - dy * bx + dz * qw
    for k in range(3):
        X[X_E + k] = pos[k] - X[X_P + k]
    X[X_E + 3], X[X_E + 4], X[X_E + 5] = ex, ey, ez
    # ė = [v_d − v; vec(½ [0; ω_d] ⊗ q_e − ½ q_e ⊗ [0; ω])]
    wdx, wdy, wdz = twist[3], twist[4], twist[5]
    wx, wy, wz = X[X_W], X[X_W + 1], X[X_W + 2]
    for k in range(3):
        X[X_T2 + k] = twist[k] - X[X_V + k]
    X[X_T2 + 3] = 0.5 * (wdx * ew + (wdy * ez - wdz * ey)) - 0.5 * (ew * wx + (ey * wz - ez * wy))
    X[X_T2 + 4] = 0.5 * (wdy * ew + (wdz * ex - wdx * ez)) - 0.5 * (ew * wy + (ez * wx - ex * wz))
    X[X_T2 + 5] = 0.5 * (wdz * ew + (wdx * ey - wdy * ex)) - 0.5 * (ew * wz + (ex * wy - ey * wx))
    # y = ẋ_d + ξ e, ẏ = ẍ_d + ξ ė
    for r in range(6):
        acc = 0.0
        accd = 0.0
        for k in range(6):
            acc += G[G_XI + 6 * r + k] * X[X_E + k]
            accd += G[G_XI + 6 * r + k] * X[X_T2 + k]
        X[X_Y + r] = twist[r] + acc
        X[X_YD + r] = accel[r] + accd
    # A = J Jᵀ + λ² 1 and its Cholesky factor
    lam2 = G[G_DAMP] * G[G_DAMP]
    for r in range(6):
        for k in range(r + 1):
            acc = 0.0
            for i in range(n):
                acc += Wk[i, W_J + r] * Wk[i, W_J + k]
            if r == k:
                acc += lam2
            X[X_A + 6 * r + k] = acc
    for r in range(6):
        for k in range(r + 1):
            acc = X[X_A + 6 * r + k]
            for j in range(k):
                acc -= X[X_LC + 6 * r + j] * X[X_LC + 6 * k + j]
            if r == k:
                X[X_LC + 7 * r] = math.sqrt(acc)
            else:
                X[X_LC + 6 * r + k] = acc / X[X_LC + 7 * k]
    # z, ż; b = y − J z; w = A⁻¹ b; q̇_r = z + Jᵀ w
    kn = G[G_KN]
    for i in range(n):
        Wk[i, W_Z] = -kn * (q[i] - C[i, C_QP])
        Wk[i, W_ZD] = -kn * qd[i]
    for r in range(6):
        acc = 0.0
        acc2 = 0.0
        for i in range(n):
            acc += Wk[i, W_J + r] * Wk[i, W_Z]
            acc2 += Wk[i, W_JD + r] * Wk[i, W_Z] + Wk[i, W_J + r] * Wk[i, W_ZD]
        X[X_B + r] = X[X_Y + r] - acc
        X[X_CV + r] = X[X_YD + r] - acc2  # ẏ − J̇ z − J ż
    _chol6_solve(X, X_B, X_W1)
    for i in range(n):
        t1 = 0.0
        t2 = 0.0
        for r in range(6):
            t1 += Wk[i, W_J + r] * X[X_W1 + r]
            t2 += Wk[i, W_JD + r] * X[X_W1 + r]
        Wk[i, W_T1] = t1  # Jᵀ w
        Wk[i, W_T2] = t2  # J̇ᵀ w
        Wk[i, W_QDR_] = Wk[i, W_Z] + t1
    # q̈_r = ż + J̇ᵀ w + Jᵀ A⁻¹ (ẏ − J̇ z − J ż − (J̇ Jᵀ w + J J̇ᵀ w))
    for r in range(6):
        acc = 0.0
        for i in range(n):
            acc += Wk[i, W_JD + r] * Wk[i, W_T1] + Wk[i, W_J + r] * Wk[i, W_T2]
        X[X_CV + r] -= acc
    _chol6_solve(X, X_CV, X_T1)
    for i in range(n):
        acc = 0.0
        for r in range(6):
            acc += Wk[i, W_J + r] * X[X_T1 + r]
        Wk[i, W_QDDR_] = Wk[i, W_ZD] + Wk[i, W_T2] + acc
    for k in range(6):
        out[3 * n + k] = X[X_E + k]



@njit(cache=True)
def _jacobi4(X):
    """Eigen-decomposition of the symmetric 4×4 X[X_M4] (destroyed) by cyclic Jacobi: eigenvalues in X[X_D4],
    eigenvectors (columns) in X[X_U4]."""
    A = X[X_M4:X_M4 + 16]
    V = X[X_U4:X_U4 + 16]
    for k in range(16):
        V[k] = 0.0
    V[0] = V[5] = V[10] = V[15] = 1.0
    for _sweep in range(50):
        off = 0.0
        dia = 0.0
        for p in range(4):
            dia += A[5 * p] * A[5 * p]
            for r in range(p + 1, 4):
                off += A[4 * p + r] * A[4 * p + r]
        if off <= 1e-34 * (dia + off):
            break
        for p in range(3):
            for r in range(p + 1, 4):
                apq = A[4 * p + r]
                if apq == 0.0:
                    continue
                theta = (A[5 * r] - A[5 * p]) / (2.0 * apq)
                if abs(theta) > 1e150:
                    t = 0.5 / theta
                else:
                    t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                    if theta < 0.0:
                        t = -t
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(4):
                    akp = A[4 * k + p]
                    akq = A[4 * k + r]
                    A[4 * k + p] = c * akp - s * akq
                    A[4 * k + r] = s * akp + c * akq
                for k in range(4):
                    apk = A[4 * p + k]
                    aqk = A[4 * r + k]
                    A[4 * p + k] = c * apk - s * aqk
                    A[4 * r + k] = s * apk + c * aqk
                A[4 * p + r] = 0.0
                A[4 * r + p] = 0.0
                for k in range(4):
                    vkp = V[4 * k + p]
                    vkq = V[4 * k + r]
                    V[4 * k + p] = c * vkp - s * vkq
                    V[4 * k + r] = s * vkp + c * vkq
    for k in range(4):
        X[X_D4 + k] = A[5 * k]


@njit(cache=True)
def _expm_half(X, nrm, scale):
    """X[X_U4] = exp(scale · X[X_M4]) (4×4) by scaling and squaring of a Taylor series; nrm = ‖scale·M‖_F."""
    sq = 0
    while nrm > 0.5:
        nrm *= 0.5
        sq += 1
    f = scale / (2.0 ** sq)
    Y = X[X_M4:X_M4 + 16]
    E = X[X_U4:X_U4 + 16]
    T = X[X_FU:X_FU + 16]
    T2 = X[X_SG:X_SG + 16]
    for k in range(16):
        Y[k] *= f
        T[k] = 0.0
        E[k] = 0.0
    T[0] = T[5] = T[10] = T[15] = 1.0
    E[0] = E[5] = E[10] = E[15] = 1.0
    for it in range(1, 40):
        tmax = 0.0
        for r in range(4):
            for c in range(4):
                acc = 0.0
                for k in range(4):
                    acc += T[4 * r + k] * Y[4 * k + c]
                T2[4 * r + c] = acc / it
        for k in range(16):
            T[k] = T2[k]
            E[k] += T2[k]
            tmax = max(tmax, abs(T2[k]))
        if tmax <= 1e-18:
            break
    for _ in range(sq):
        for r in range(4):
            for c in range(4):
                acc = 0.0
                for k in range(4):
                    acc += E[4 * r + k] * E[4 * k + c]
                T2[4 * r + c] = acc
        for k in range(16):
            E[k] = T2[k]


@njit(cache=True)
def _phi_from_factor(F, fo, dst, do_):
    """φ = f⁻¹(F Fᵀ) (as rigid_body.phi_from_pseudo_inertia) written to dst[do_:do_+10]."""
    l00 = l11 = l22 = l01 = l02 = l12 = l03 = l13 = l23 = l33 = 0.0
    l10 = l20 = l21 = l30 = l31 = l32 = 0.0
    for k in range(4):
        f0, f1, f2, f3 = F[fo + k], F[fo + 4 + k], F[fo + 8 + k], F[fo + 12 + k]
        l00 += f0 * f0
        l11 += f1 * f1
        l22 += f2 * f2
        l33 += f3 * f3
        l01 += f0 * f1
        l10 += f1 * f0
        l02 += f0 * f2
        l20 += f2 * f0
        l12 += f1 * f2
        l21 += f2 * f1
        l03 += f0 * f3
        l30 += f3 * f0
        l13 += f1 * f3
        l31 += f3 * f1
        l23 += f2 * f3
        l32 += f3 * f2
    s01, s02, s12 = 0.5 * (l01 + l10), 0.5 * (l02 + l20), 0.5 * (l12 + l21)
    trs = l00 + l11 + l22
    dst[do_] = l33
    dst[do_ + 1] = 0.5 * (l03 + l30)
    dst[do_ + 2] = 0.5 * (l13 + l31)
    dst[do_ + 3] = 0.5 * (l23 + l32)
    dst[do_ + 4] = trs - l00
    dst[do_ + 5] = trs - l11
    dst[do_ + 6] = trs - l22
    dst[do_ + 7] = -s01
    dst[do_ + 8] = -s12
    dst[do_ + 9] = -s02


@njit(cache=True)
def _box_projection(C, i, rho, wi, X):
    """Bregman projection of L̂ = F Fᵀ (F in wi[W_NEW], 4×4 row-major) onto L₀/ρ ≼ L̂ ≼ ρ L₀ (reference:
    ``adaptation.geodesic_box_projection``): G = K₀⁻¹ F, clip the eigenvalues of G Gᵀ to [1/ρ, ρ],
    F ← K₀ U diag(√w). Skipped when Gershgorin's discs of G Gᵀ already lie in [1/ρ, ρ]."""
    for r in range(4):
        for c in range(4):
            acc = 0.0
            for k in range(4):
                acc += C[i, C_K0I + 4 * r + k] * wi[W_NEW + 4 * k + c]
            X[X_FU + 4 * r + c] = acc
    for r in range(4):
        for c in range(r, 4):
            acc = 0.0
            for k in range(4):
                acc += X[X_FU + 4 * r + k] * X[X_FU + 4 * c + k]
            X[X_M4 + 4 * r + c] = acc
            X[X_M4 + 4 * c + r] = acc
    lo, hi = 1.0 / rho, rho
    inside = True
    for r in range(4):
        rad = 0.0
        for c in range(4):
            if c != r:
                rad += abs(X[X_M4 + 4 * r + c])
        d = X[X_M4 + 5 * r]
        if d - rad < lo or d + rad > hi:
            inside = False
    if inside:
        return
    _jacobi4(X)
    clipped = False
    for k in range(4):
        w = X[X_D4 + k]
        if w < lo * (1.0 - BOX_TOL_) or w > hi * (1.0 + BOX_TOL_):
            clipped = True
    if not clipped:
        return
    for c in range(4):
        X[X_D4 + c] = math.sqrt(min(max(X[X_D4 + c], lo), hi))
    for r in range(4):
        for c in range(4):
            acc = 0.0
            for k in range(4):
                acc += C[i, C_K0 + 4 * r + k] * X[X_U4 + 4 * k + c]
            wi[W_NEW + 4 * r + c] = acc * X[X_D4 + c]


@njit(cache=True)
def _pseudo_inertia_pd(S, i, X):
    """Whether L̂ = f(φ̂_i) (eq. 16) is positive definite: a 4×4 Cholesky factorisation with positive pivots."""
    p = S[i, S_PHI:S_PHI + 10]
    half_tr = 0.5 * (p[4] + p[5] + p[6])
    A = X[X_MS:X_MS + 16]
    A[0], A[5], A[10], A[15] = half_tr - p[4], half_tr - p[5], half_tr - p[6], p[0]
    A[1] = A[4] = -p[7]
    A[6] = A[9] = -p[8]
    A[2] = A[8] = -p[9]
    A[3], A[7], A[11] = p[1], p[2], p[3]
    A[12], A[13], A[14] = p[1], p[2], p[3]
    for j in range(4):
        d = A[5 * j]
        for k in range(j):
            d -= A[4 * j + k] * A[4 * j + k]
        if not (d > 0.0 and math.isfinite(d)):
            return False
        d = math.sqrt(d)
        A[5 * j] = d
        for r in range(j + 1, 4):
            v = A[4 * r + j]
            for k in range(j):
                v -= A[4 * r + k] * A[4 * j + k]
            A[4 * r + j] = v / d
    return True


@njit(cache=True)
def min_eig_pseudo_inertias(phi):
    """λ_min(f(φ̂_i)) of every row of phi (n, 10) by the 4×4 Jacobi solver (reference:
    ``rigid_body.min_eig_pseudo_inertia``); NaN for a non-finite φ̂."""
    n = phi.shape[0]
    res = np.empty(n)
    X = np.zeros(XW)
    for i in range(n):
        p = phi[i]
        finite = True
        for k in range(10):
            if not math.isfinite(p[k]):
                finite = False
        if not finite:
            res[i] = np.nan
            continue
        half_tr = 0.5 * (p[4] + p[5] + p[6])
        A = X[X_M4:X_M4 + 16]
        A[0], A[5], A[10], A[15] = half_tr - p[4], half_tr - p[5], half_tr - p[6], p[0]
        A[1] = A[4] = -p[7]
        A[6] = A[9] = -p[8]
        A[2] = A[8] = -p[9]
        A[3], A[7], A[11] = p[1], p[2], p[3]
        A[12], A[13], A[14] = p[1], p[2], p[3]
        _jacobi4(X)
        m = X[X_D4]
        for k in range(1, 4):
            m = min(m, X[X_D4 + k])
        res[i] = m
    return res


@njit(cache=True)
def _recursion_and_update(q, qd, C, G, S, Wk, X, out):
    """VDC forward/backward recursion (eqs. 32–35, 41–43, 47, 49) with φ̂ of S, then the adaptation step.
    q̇_r, q̈_r are read from Wk[:, W_QDR_], Wk[:, W_QDDR_]. Returns the status code."""
    n = q.shape[0]
    g0, g1, g2 = G[G_GRAV], G[G_GRAV + 1], G[G_GRAV + 2]
    for k in range(18):
        X[X_VT + k] = 0.0  # V_T, V_r,T, V̇_r,T of the ground
    for i in range(n):
        wi = Wk[i]
        qdi, qdri, qddri = qd[i], wi[W_QDR_], wi[W_QDDR_]
        # fixed placement Uᵀ (R = fixed_R[i], r = fixed_p[i]): [v; ω] → [Rᵀ(v + ω × r); Rᵀ ω]
        r0, r1, r2 = C[i, C_FP], C[i, C_FP + 1], C[i, C_FP + 2]
        for blk in range(3):
            o = X_VT + 6 * blk
            vx, vy, vz, ox, oy, oz = X[o], X[o + 1], X[o + 2], X[o + 3], X[o + 4], X[o + 5]
            ux = vx + (oy * r2 - oz * r1)
            uy = vy + (oz * r0 - ox * r2)
            uz = vz + (ox * r1 - oy * r0)
            for k in range(3):
                X[o + k] = C[i, C_FR + k] * ux + C[i, C_FR + 3 + k] * uy + C[i, C_FR + 6 + k] * uz
                X[o + 3 + k] = C[i, C_FR + k] * ox + C[i, C_FR + 3 + k] * oy + C[i, C_FR + 6 + k] * oz
        # joint placement Ujᵀ (Rj, rj)
        r0, r1, r2 = wi[W_RJP], wi[W_RJP + 1], wi[W_RJP + 2]
        for blk in range(3):
            o = X_VT + 6 * blk
            vx, vy, vz, ox, oy, oz = X[o], X[o + 1], X[o + 2], X[o + 3], X[o + 4], X[o + 5]
            ux = vx + (oy * r2 - oz * r1)
            uy = vy + (oz * r0 - ox * r2)
            uz = vz + (ox * r1 - oy * r0)
            d = X_VB + 6 * blk
            for k in range(3):
                X[d + k] = wi[W_RJ + k] * ux + wi[W_RJ + 3 + k] * uy + wi[W_RJ + 6 + k] * uz
                X[d + 3 + k] = wi[W_RJ + k] * ox + wi[W_RJ + 3 + k] * oy + wi[W_RJ + 6 + k] * oz
        # X_VB: Ujᵀ V_T, X_VRB: Ujᵀ V_r,T (= vrb_rel), X_ARB: Ujᵀ V̇_r,T
        # arb += vrb_rel ×ₘ (ϰ q̇) + ϰ q̈_r ; ν = ϰ q̇
        nv0, nv1, nv2 = C[i, C_KP] * qdi, C[i, C_KP + 1] * qdi, C[i, C_KP + 2] * qdi
        nw0, nw1, nw2 = C[i, C_KP + 3] * qdi, C[i, C_KP + 4] * qdi, C[i, C_KP + 5] * qdi
        vx, vy, vz = X[X_VRB], X[X_VRB + 1], X[X_VRB + 2]
        ox, oy, oz = X[X_VRB + 3], X[X_VRB + 4], X[X_VRB + 5]
        mc0 = (oy * nv2 - oz * nv1) + (vy * nw2 - vz * nw1)
        mc1 = (oz * nv0 - ox * nv2) + (vz * nw0 - vx * nw2)
        mc2 = (ox * nv1 - oy * nv0) + (vx * nw1 - vy * nw0)
        mc3 = oy * nw2 - oz * nw1
        mc4 = oz * nw0 - ox * nw2
        mc5 = ox * nw1 - oy * nw0
        X[X_ARB] = X[X_ARB] + mc0 + C[i, C_KP] * qddri
        X[X_ARB + 1] = X[X_ARB + 1] + mc1 + C[i, C_KP + 1] * qddri
        X[X_ARB + 2] = X[X_ARB + 2] + mc2 + C[i, C_KP + 2] * qddri
        X[X_ARB + 3] = X[X_ARB + 3] + mc3 + C[i, C_KP + 3] * qddri
        X[X_ARB + 4] = X[X_ARB + 4] + mc4 + C[i, C_KP + 4] * qddri
        X[X_ARB + 5] = X[X_ARB + 5] + mc5 + C[i, C_KP + 5] * qddri
        for k in range(6):
            X[X_VB + k] += C[i, C_KP + k] * qdi
            X[X_VRB + k] += C[i, C_KP + k] * qdri
        # gravity in the body frame: g_b = R_worldᵀ g
        for k in range(3):
            X[X_GB + k] = wi[W_RB + k] * g0 + wi[W_RB + 3 + k] * g1 + wi[W_RB + 6 + k] * g2
        # regressor W (6×10, row-major in X[X_REG])
        om0, om1, om2 = X[X_VB + 3], X[X_VB + 4], X[X_VB + 5]
        vr0, vr1, vr2 = X[X_VRB], X[X_VRB + 1], X[X_VRB + 2]
        wr0, wr1, wr2 = X[X_VRB + 3], X[X_VRB + 4], X[X_VRB + 5]
        av0, av1, av2 = X[X_ARB], X[X_ARB + 1], X[X_ARB + 2]
        aw0, aw1, aw2 = X[X_ARB + 3], X[X_ARB + 4], X[X_ARB + 5]
        u0 = av0 + (om1 * vr2 - om2 * vr1) + X[X_GB]
        u1 = av1 + (om2 * vr0 - om0 * vr2) + X[X_GB + 1]
        u2 = av2 + (om0 * vr1 - om1 * vr0) + X[X_GB + 2]
        b0 = aw0 + (om1 * wr2 - om2 * wr1)
        b1 = aw1 + (om2 * wr0 - om0 * wr2)
        b2 = aw2 + (om0 * wr1 - om1 * wr0)
        Wr = X[X_REG:X_REG + 60]
        for k in range(60):
            Wr[k] = 0.0
        Wr[0], Wr[10], Wr[20] = u0, u1, u2
        # skew(a_ω) + skew(ω) skew(ω_r): skew(a)skew(b) = b aᵀ − (a·b) 1
        dot = om0 * wr0 + om1 * wr1 + om2 * wr2
        Wr[1] = wr0 * om0 - dot
        Wr[2] = -aw2 + wr0 * om1
        Wr[3] = aw1 + wr0 * om2
        Wr[11] = aw2 + wr1 * om0
        Wr[12] = wr1 * om1 - dot
        Wr[13] = -aw0 + wr1 * om2
        Wr[21] = -aw1 + wr2 * om0
        Wr[22] = aw0 + wr2 * om1
        Wr[23] = wr2 * om2 - dot
        # −(u×)
        Wr[32], Wr[33] = u2, -u1
        Wr[41], Wr[43] = -u2, u0
        Wr[51], Wr[52] = u1, -u0
        # Λ(β) + skew(ω) Λ(ω_r); Λ(x) rows: [x0,0,0,x1,0,x2], [0,x1,0,x0,x2,0], [0,0,x2,0,x1,x0]
        # skew(ω) rows: [0,−ω2,ω1], [ω2,0,−ω0], [−ω1,ω0,0]
        l0 = (wr0, 0.0, 0.0, wr1, 0.0, wr2)
        l1 = (0.0, wr1, 0.0, wr0, wr2, 0.0)
        l2 = (0.0, 0.0, wr2, 0.0, wr1, wr0)
        lb0 = (b0, 0.0, 0.0, b1, 0.0, b2)
        lb1 = (0.0, b1, 0.0, b0, b2, 0.0)
        lb2 = (0.0, 0.0, b2, 0.0, b1, b0)
        for k in range(6):
            Wr[34 + k] = lb0[k] + (-om2 * l1[k] + om1 * l2[k])
            Wr[44 + k] = lb1[k] + (om2 * l0[k] - om0 * l2[k])
            Wr[54 + k] = lb2[k] + (-om1 * l0[k] + om0 * l1[k])
        # e = V_r − V; s = Wᵀ e; F* = W φ̂ + K_B e
        for k in range(6):
            X[X_E6 + k] = X[X_VRB + k] - X[X_VB + k]
        for c in range(10):
            acc = 0.0
            for r in range(6):
                acc += Wr[10 * r + c] * X[X_E6 + r]
            wi[W_S + c] = acc
        for r in range(6):
            acc = 0.0
            for c in range(10):
                acc += Wr[10 * r + c] * S[i, S_PHI + c]
            acck = 0.0
            for c in range(6):
                acck += C[i, C_KB + 6 * r + c] * X[X_E6 + c]
            wi[W_FS + r] = acc + acck
        for k in range(6):
            X[X_VT + k] = X[X_VB + k]
            X[X_VRT + k] = X[X_VRB + k]
            X[X_ART + k] = X[X_ARB + k]
    # --- backward recursion ---
    for k in range(6):
        X[X_FT + k] = 0.0  # no end-effector force
    for j in range(n - 1, -1, -1):
        wj = Wk[j]
        # F_r = U(fixed_R[j+1], fixed_p[j+1]) F_T + F*;  U [f; m] = [R f; r × (R f) + R m]
        f0 = C[j + 1, C_FR] * X[X_FT] + C[j + 1, C_FR + 1] * X[X_FT + 1] + C[j + 1, C_FR + 2] * X[X_FT + 2]
        f1 = C[j + 1, C_FR + 3] * X[X_FT] + C[j + 1, C_FR + 4] * X[X_FT + 1] + C[j + 1, C_FR + 5] * X[X_FT + 2]
        f2 = C[j + 1, C_FR + 6] * X[X_FT] + C[j + 1, C_FR + 7] * X[X_FT + 1] + C[j + 1, C_FR + 8] * X[X_FT + 2]
        m0 = C[j + 1, C_FR] * X[X_FT + 3] + C[j + 1, C_FR + 1] * X[X_FT + 4] + C[j + 1, C_FR + 2] * X[X_FT + 5]
        m1 = C[j + 1, C_FR + 3] * X[X_FT + 3] + C[j + 1, C_FR + 4] * X[X_FT + 4] + C[j + 1, C_FR + 5] * X[X_FT + 5]
        m2 = C[j + 1, C_FR + 6] * X[X_FT + 3] + C[j + 1, C_FR + 7] * X[X_FT + 4] + C[j + 1, C_FR + 8] * X[X_FT + 5]
        r0, r1, r2 = C[j + 1, C_FP], C[j + 1, C_FP + 1], C[j + 1, C_FP + 2]
        X[X_FR] = f0 + wj[W_FS]
        X[X_FR + 1] = f1 + wj[W_FS + 1]
        X[X_FR + 2] = f2 + wj[W_FS + 2]
        X[X_FR + 3] = (r1 * f2 - r2 * f1) + m0 + wj[W_FS + 3]
        X[X_FR + 4] = (r2 * f0 - r0 * f2) + m1 + wj[W_FS + 4]
        X[X_FR + 5] = (r0 * f1 - r1 * f0) + m2 + wj[W_FS + 5]
        # τ = Î_m q̈_r + k_a (q̇_r − q̇) + ϰᵀ F_r
        acc = 0.0
        for k in range(6):
            acc += C[j, C_KP + k] * X[X_FR + k]
        out[j] = S[j, S_IM] * wj[W_QDDR_] + C[j, C_KA] * (wj[W_QDR_] - qd[j]) + acc
        # F_T(j−1) = Uj F_r
        f0 = wj[W_RJ] * X[X_FR] + wj[W_RJ + 1] * X[X_FR + 1] + wj[W_RJ + 2] * X[X_FR + 2]
        f1 = wj[W_RJ + 3] * X[X_FR] + wj[W_RJ + 4] * X[X_FR + 1] + wj[W_RJ + 5] * X[X_FR + 2]
        f2 = wj[W_RJ + 6] * X[X_FR] + wj[W_RJ + 7] * X[X_FR + 1] + wj[W_RJ + 8] * X[X_FR + 2]
        m0 = wj[W_RJ] * X[X_FR + 3] + wj[W_RJ + 1] * X[X_FR + 4] + wj[W_RJ + 2] * X[X_FR + 5]
        m1 = wj[W_RJ + 3] * X[X_FR + 3] + wj[W_RJ + 4] * X[X_FR + 4] + wj[W_RJ + 5] * X[X_FR + 5]
        m2 = wj[W_RJ + 6] * X[X_FR + 3] + wj[W_RJ + 7] * X[X_FR + 4] + wj[W_RJ + 8] * X[X_FR + 5]
        r0, r1, r2 = wj[W_RJP], wj[W_RJP + 1], wj[W_RJP + 2]
        X[X_FT], X[X_FT + 1], X[X_FT + 2] = f0, f1, f2
        X[X_FT + 3] = (r1 * f2 - r2 * f1) + m0
        X[X_FT + 4] = (r2 * f0 - r0 * f2) + m1
        X[X_FT + 5] = (r0 * f1 - r1 * f0) + m2
    for i in range(n):
        out[n + i] = Wk[i, W_QDR_]
        out[2 * n + i] = Wk[i, W_QDDR_]
    # --- saturation: |τ + offset| above the limit (the clip downstream) ---
    any_sat = False
    for j in range(n):
        sat = abs(out[j] + Wk[j, W_OFF]) > C[j, C_LIM]
        out[32 * n + 6 + j] = 1.0 if sat else 0.0
        any_sat = any_sat or sat
    # --- adaptation signals ---
    for i in range(n):
        Wk[i, W_SM] = Wk[i, W_QDDR_] * (Wk[i, W_QDR_] - qd[i])
        for c in range(10):
            if not math.isfinite(Wk[i, W_S + c]):
                X[X_ERRI] = i
                return ERR_SIGNAL
        if not math.isfinite(Wk[i, W_SM]):
            X[X_ERRI] = i
            return ERR_SIGNAL
    law = int(G[G_LAW])
    adapt = not (G[G_FREEZE] != 0.0 and any_sat)
    out[33 * n + 6] = 1.0 if adapt else 0.0
    if not adapt:
        law = LAW_FIXED  # this step's update is skipped: every estimate is held
    adapt_m = G[G_ADAPTM] != 0.0
    status = 0
    for k in range(16 * n):
        out[16 * n + 6 + k] = 0.0
    for i in range(n):
        Wk[i, W_KAP] = 0.0
        Wk[i, W_KAPM] = 0.0
        Wk[i, W_NIM] = S[i, S_IM]
        for c in range(10):
            Wk[i, W_NPHI + c] = S[i, S_PHI + c]
    if law == LAW_NAL or law == LAW_NAL_ROBUST:
        cb = G[G_C]
        for i in range(n):
            wi = Wk[i]
            s = wi[W_S:W_S + 10]
            # gradient matrix S (symmetric 4×4)
            Sg = X[X_SG:X_SG + 16]
            Sg[0] = s[5] + s[6]
            Sg[5] = s[4] + s[6]
            Sg[10] = s[4] + s[5]
            Sg[15] = s[0]
            Sg[1] = Sg[4] = -0.5 * s[7]
            Sg[2] = Sg[8] = -0.5 * s[9]
            Sg[6] = Sg[9] = -0.5 * s[8]
            Sg[3] = Sg[12] = 0.5 * s[1]
            Sg[7] = Sg[13] = 0.5 * s[2]
            Sg[11] = Sg[14] = 0.5 * s[3]
            # M = Fᵀ S F (via T = S F)
            for r in range(4):
                for c in range(4):
                    acc = 0.0
                    for k in range(4):
                        acc += Sg[4 * r + k] * S[i, S_F + 4 * k + c]
                    X[X_FU + 4 * r + c] = acc
            for r in range(4):
                for c in range(r, 4):
                    acc = 0.0
                    for k in range(4):
                        acc += S[i, S_F + 4 * k + r] * X[X_FU + 4 * k + c]
                    X[X_M4 + 4 * r + c] = acc
                    X[X_M4 + 4 * c + r] = acc
            # F⁺ = F exp(c M / 2) (= F U diag(exp(c d / 2)) Uᵀ: the same L̂⁺ = F⁺ F⁺ᵀ, see the module docstring)
            nrm2 = 0.0
            for k in range(16):
                nrm2 += X[X_M4 + k] * X[X_M4 + k]
                out[16 * n + 6 + 16 * i + k] = cb * X[X_M4 + k]  # c M, for the lazy κ
            bound = cb * math.sqrt(nrm2)  # ≥ κ = c·max|eig(M)|
            wi[W_KAP] = bound
            if bound > KAPPA_WARN_:  # rare: the exact κ decides about the warning
                for k in range(16):
                    X[X_MS + k] = X[X_M4 + k]
                _jacobi4(X)
                dmax = 0.0
                for k in range(4):
                    dmax = max(dmax, abs(X[X_D4 + k]))
                wi[W_KAP] = cb * dmax
                if cb * dmax > KAPPA_WARN_:
                    status |= ST_BODY_KAPPA
                for k in range(16):  # _jacobi4 destroyed M
                    X[X_M4 + k] = X[X_MS + k]
            if not math.isfinite(bound):
                X[X_ERRI] = i
                return ERR_NAL
            _expm_half(X, 0.5 * cb * math.sqrt(nrm2), 0.5 * cb)
            ok = True
            for r in range(4):
                for k in range(4):
                    acc = 0.0
                    for j in range(4):
                        acc += S[i, S_F + 4 * r + j] * X[X_U4 + 4 * j + k]
                    if not math.isfinite(acc):
                        ok = False
                    wi[W_NEW + 4 * r + k] = acc
            if not ok:
                X[X_ERRI] = i
                return ERR_NAL
            if law == LAW_NAL_ROBUST:
                _box_projection(C, i, G[G_BOX], wi, X)
            _phi_from_factor(wi, W_NEW, wi, W_NPHI)
        if adapt_m:
            ca = G[G_CA]
            for i in range(n):
                x = ca * Wk[i, W_SM] * S[i, S_IM]
                Wk[i, W_KAPM] = abs(x)
                if law == LAW_NAL_ROBUST:  # Î exp(x) clipped to [I₀/ρ, ρ I₀], in log space
                    Wk[i, W_NIM] = math.exp(min(max(math.log(S[i, S_IM]) + x, C[i, C_LLO]), C[i, C_LHI]))
                else:
                    if not x <= 700.0:  # exp overflows (or x is NaN)
                        X[X_ERRI] = i
                        return ERR_MOTOR
                    Wk[i, W_NIM] = S[i, S_IM] * math.exp(x)
                if abs(x) > KAPPA_WARN_:
                    status |= ST_MOTOR_KAPPA
    elif law == LAW_PROJECTION:
        dt = G[G_DT]
        for i in range(n):
            wi = Wk[i]
            s = wi[W_S:W_S + 10]
            g = X[X_SG:X_SG + 13]
            g[0], g[1], g[2], g[3] = s[0], s[1], s[2], s[3]
            g[4], g[5], g[6] = s[5] + s[6], s[4] + s[6], s[4] + s[5]
            g[7], g[8], g[9] = -s[7], -s[9], -s[8]
            g[10], g[11], g[12] = s[4], s[5], s[6]
            for k in range(13):
                x = S[i, S_TH + k]
                lo, hi = C[i, C_LO + k], C[i, C_HI + k]
                frozen = (x <= lo and g[k] <= 0.0) or (x >= hi and g[k] >= 0.0)
                xn = x + dt * (0.0 if frozen else G[G_RHO + k] * g[k])
                if xn < lo:
                    xn = lo
                if xn > hi:
                    xn = hi
                wi[W_NEW + k] = xn
            th = wi[W_NEW:W_NEW + 13]
            wi[W_NPHI] = th[0]
            wi[W_NPHI + 1], wi[W_NPHI + 2], wi[W_NPHI + 3] = th[1], th[2], th[3]
            wi[W_NPHI + 4] = th[5] + th[6] + th[10]
            wi[W_NPHI + 5] = th[4] + th[6] + th[11]
            wi[W_NPHI + 6] = th[4] + th[5] + th[12]
            wi[W_NPHI + 7] = -th[7]
            wi[W_NPHI + 8] = -th[9]
            wi[W_NPHI + 9] = -th[8]
        if adapt_m:
            ra = G[G_RHOA]
            for i in range(n):
                x = S[i, S_IM]
                gm = Wk[i, W_SM]
                lo, hi = C[i, C_MLO], C[i, C_MHI]
                frozen = (x <= lo and gm <= 0.0) or (x >= hi and gm >= 0.0)
                xn = x + dt * (0.0 if frozen else ra * gm)
                if xn < lo:
                    xn = lo
                if xn > hi:
                    xn = hi
                Wk[i, W_NIM] = xn
    # --- commit ---
    for i in range(n):
        wi = Wk[i]
        if law == LAW_NAL or law == LAW_NAL_ROBUST:
            for k in range(16):
                S[i, S_F + k] = wi[W_NEW + k]
        elif law == LAW_PROJECTION:
            for k in range(13):
                S[i, S_TH + k] = wi[W_NEW + k]
        for c in range(10):
            S[i, S_PHI + c] = wi[W_NPHI + c]
            out[6 * n + 6 + 10 * i + c] = wi[W_NPHI + c]
        S[i, S_IM] = wi[W_NIM]
        out[3 * n + 6 + i] = wi[W_KAP]
        out[4 * n + 6 + i] = wi[W_KAPM]
        out[5 * n + 6 + i] = wi[W_NIM]
    # --- are the estimates still valid? (L̂ ≻ 0 by a Cholesky test, Î finite and > 0) ---
    for i in range(n):
        if not _pseudo_inertia_pd(S, i, X):
            X[X_ERRI] = i
            return status | ST_BAD_ESTIMATE
    for i in range(n):
        im = S[i, S_IM]
        if not (math.isfinite(im) and im > 0.0):
            X[X_ERRI] = n + i
            return status | ST_BAD_ESTIMATE
    return status


@njit(cache=True)
def _check_finite(x):
    for k in range(x.shape[0]):
        if not math.isfinite(x[k]):
            return False
    return True


@njit(cache=True)
def task_step(q, qd, pos, quat, twist, accel, C, G, S, Wk, X, out):
    """One task-space controller step (CLIK + VDC + adaptation). Returns a status code (see ST_*/ERR_*)."""
    n = C.shape[0] - 1
    if (q.shape[0] != n or qd.shape[0] != n or pos.shape[0] != 3 or quat.shape[0] != 4 or twist.shape[0] != 6
            or accel.shape[0] != 6 or out.shape[0] < 33 * n + 7):
        return ERR_SHAPE
    if not _check_finite(q):
        return ERR_Q
    if not _check_finite(qd):
        return ERR_QD
    if not _check_finite(quat):
        return ERR_QUAT
    nq = math.sqrt(quat[0] * quat[0] + quat[1] * quat[1] + quat[2] * quat[2] + quat[3] * quat[3])
    if abs(nq - 1.0) > QUAT_NORM_TOL:
        return ERR_QUAT
    if not (_check_finite(pos) and _check_finite(twist) and _check_finite(accel)):
        return ERR_TARGET
    _joint_transforms(q, C, Wk, X)
    _clik(q, qd, pos, quat, twist, accel, C, G, Wk, X, out)
    return _recursion_and_update(q, qd, C, G, S, Wk, X, out)


@njit(cache=True)
def joint_step(q, qd, qd_r, qdd_r, C, G, S, Wk, X, out):
    """One joint-space controller step with given q̇_r, q̈_r."""
    n = C.shape[0] - 1
    if q.shape[0] != n or qd.shape[0] != n or qd_r.shape[0] != n or qdd_r.shape[0] != n or out.shape[0] < 33 * n + 7:
        return ERR_SHAPE
    if not _check_finite(q):
        return ERR_Q
    if not _check_finite(qd):
        return ERR_QD
    if not _check_finite(qd_r):
        return ERR_QDR
    if not _check_finite(qdd_r):
        return ERR_QDDR
    for i in range(n):
        Wk[i, W_QDR_] = qd_r[i]
        Wk[i, W_QDDR_] = qdd_r[i]
    for k in range(6):
        out[3 * n + k] = 0.0
    _joint_transforms(q, C, Wk, X)
    return _recursion_and_update(q, qd, C, G, S, Wk, X, out)


# ------------------------------------------------------------------------------------------------------------
# Python wrapper
# ------------------------------------------------------------------------------------------------------------

_F8 = np.dtype(np.float64)


def _vec(x, n: int, name: str) -> np.ndarray:
    """x as a C-contiguous float64 (n,) array (no copy when it already is one)."""
    if type(x) is np.ndarray and x.dtype == _F8 and x.shape == (n,) and x.flags.c_contiguous:
        return x
    arr = np.ascontiguousarray(x, dtype=np.float64)
    if arr.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {arr.shape}")
    return arr


_ERRORS = {
    ERR_Q: (ValueError, "q must be finite"),
    ERR_QD: (ValueError, "qd must be finite"),
    ERR_QUAT: (ValueError, "target quaternion must be a finite unit quaternion [w, x, y, z]"),
    ERR_TARGET: (ValueError, "target pos, twist and accel must be finite"),
    ERR_QDR: (ValueError, "qd_r must be finite"),
    ERR_QDDR: (ValueError, "qdd_r must be finite"),
}


class FastDiagnostics:
    """What the last fast step computed: views of one fresh array per step (stable after later steps)."""

    __slots__ = ("_out", "_n", "_joint_space")

    def __init__(self, out: np.ndarray, n: int, joint_space: bool) -> None:
        self._out, self._n, self._joint_space = out, n, joint_space

    @property
    def tau(self) -> np.ndarray:
        return self._out[: self._n]

    @property
    def qd_r(self) -> np.ndarray:
        return self._out[self._n : 2 * self._n]

    @property
    def qdd_r(self) -> np.ndarray:
        return self._out[2 * self._n : 3 * self._n]

    @property
    def error(self) -> np.ndarray | None:
        """[e_p; e_o] (6,) of the CLIK; None after ``compute_joint``."""
        return None if self._joint_space else self._out[3 * self._n : 3 * self._n + 6]

    @property
    def kappa(self) -> np.ndarray:
        """The NAL's dimensionless step c·max|eig(Fᵀ S F)| of each link (0 for other laws); computed on access."""
        n = self._n
        cM = self._out[16 * n + 6 : 32 * n + 6].reshape(n, 4, 4)
        if not np.all(np.isfinite(cM)):
            return np.full(n, np.inf)
        return np.abs(np.linalg.eigvalsh(cM)).max(axis=1)

    @property
    def kappa_motor(self) -> np.ndarray:
        n = self._n
        return self._out[4 * n + 6 : 5 * n + 6]

    @property
    def motor_inertia(self) -> np.ndarray:
        n = self._n
        return self._out[5 * n + 6 : 6 * n + 6]

    @property
    def phi_hat(self) -> np.ndarray:
        """φ̂ (n, 10) after this step's update."""
        n = self._n
        return self._out[6 * n + 6 : 16 * n + 6].reshape(n, 10)

    @property
    def saturated(self) -> np.ndarray:
        """(n,) bool: |τ + torque_offset| above the torque limit (all False without limits)."""
        n = self._n
        return self._out[32 * n + 6 : 33 * n + 6] != 0.0

    @property
    def adapted(self) -> bool:
        """False when the law froze this step's update (``freeze_when_saturated``)."""
        return bool(self._out[33 * self._n + 6] != 0.0)

    @property
    def min_eig_L(self) -> np.ndarray:
        """λ_min(f(φ̂_i)) after this step's update (> 0: physically consistent; NaN if φ̂ is not finite)."""
        return min_eig_pseudo_inertias(self.phi_hat)


def _motor_bounds(est) -> tuple[float, float]:
    return float(np.reshape(est.lower, -1)[0]), float(np.reshape(est.upper, -1)[0])


class FastVDCController(TuningCount):
    """Numba drop-in for ``controllers.vdc.VDCController`` (same constructor and public interface).

    Supported laws: ``NaturalAdaptationLaw`` (exponential map, incl. the 1×1 motor law), ``ProjectionLaw``
    (Zhu's θ with box) and ``FixedLaw``. ``last`` is a ``FastDiagnostics``.
    """

    def __init__(
        self,
        chain: Chain,
        phi0: np.ndarray,
        motor_inertia0: np.ndarray,
        law: AdaptationLaw,
        *,
        K_B: float | np.ndarray = 1.2,
        k_a: float | np.ndarray = 0.1,
        dt: float = 1e-3,
        clik: CLIK | None = None,
        adapt_motors: bool = True,
        torque_limits: np.ndarray | None = None,
    ) -> None:
        phi0, m0, self.K_B, ka, dt = check_vdc_arguments(chain, phi0, motor_inertia0, K_B, k_a, dt)
        n = chain.n
        if type(law) not in SUPPORTED_LAWS:
            raise ValueError(
                f"FastVDCController supports {[c.__name__ for c in SUPPORTED_LAWS]}, got {law!r}; "
                "use controllers.vdc.VDCController (backend='reference', or 'auto') for other laws"
            )
        self.torque_limits = check_torque_limits(chain, torque_limits)
        _ensure_compiled()
        self.k_a = ka
        self.chain = chain
        self.law = law
        self.dt = float(dt)
        self.clik = clik if clik is not None else CLIK(chain)
        self.adapt_motors = bool(adapt_motors)
        self._motor0 = m0
        self._n = n
        self._warned = False

        C = np.zeros((n + 1, CW))
        C[:n, C_AX : C_AX + 3] = chain.axes
        C[:n, C_AN : C_AN + 3] = chain.anchors
        C[:n, C_KP : C_KP + 6] = chain.kappa
        C[:, C_FR : C_FR + 9] = chain.fixed_R.reshape(n + 1, 9)
        C[:, C_FP : C_FP + 3] = chain.fixed_p
        C[:n, C_KB : C_KB + 36] = self.K_B.reshape(n, 36)
        C[:n, C_KA] = ka
        C[:n, C_QP] = self.clik.q_preferred
        C[:n, C_LIM] = np.inf if self.torque_limits is None else self.torque_limits
        G = np.zeros(GW)
        G[G_GRAV : G_GRAV + 3] = chain.gravity_up
        G[G_XI : G_XI + 36] = self.clik.xi.reshape(36)
        G[G_DAMP] = self.clik.damping
        G[G_KN] = self.clik.null_space_gain
        G[G_ADAPTM] = 1.0 if self.adapt_motors else 0.0
        G[G_DT] = self.dt
        S0 = np.zeros((n, SW))
        S0[:, S_PHI : S_PHI + 10] = phi0
        S0[:, S_IM] = m0
        if isinstance(law, NaturalAdaptationLaw):  # the robust law too
            robust = isinstance(law, RobustNaturalAdaptationLaw)
            G[G_LAW] = LAW_NAL_ROBUST if robust else LAW_NAL
            G[G_C] = self.dt / law.gamma
            G[G_CA] = self.dt / law.gamma_a
            for i in range(n):
                K0 = np.linalg.cholesky(pseudo_inertia(phi0[i]))
                S0[i, S_F : S_F + 16] = K0.reshape(16)
                if robust:
                    C[i, C_K0 : C_K0 + 16] = K0.reshape(16)
                    C[i, C_K0I : C_K0I + 16] = np.linalg.inv(K0).reshape(16)
                    C[i, C_LLO], C[i, C_LHI] = math.log(m0[i] / law.rho), math.log(m0[i] * law.rho)
            if robust:
                G[G_BOX] = law.rho
        elif isinstance(law, ProjectionLaw):
            G[G_LAW] = LAW_PROJECTION
            G[G_RHO : G_RHO + 13] = law.rho
            G[G_RHOA] = law.rho_a
            for i in range(n):
                est = law.body_estimator(phi0[i])  # derives (and validates) the box exactly as the reference
                C[i, C_LO : C_LO + 13] = est.lower
                C[i, C_HI : C_HI + 13] = est.upper
                S0[i, S_TH : S_TH + 13] = theta_from_phi(phi0[i])
                S0[i, S_PHI : S_PHI + 10] = est.phi
                C[i, C_MLO], C[i, C_MHI] = _motor_bounds(law.motor_estimator(float(m0[i])))
        else:
            G[G_LAW] = LAW_FIXED
        G[G_FREEZE] = 1.0 if law.freeze_when_saturated else 0.0
        self._C, self._G, self._S0 = C, G, S0
        self._S = S0.copy()
        self._Wk = np.zeros((n + 1, WW))
        self._X = np.zeros(XW)
        self._out_size = out_size(n)
        self._bad_estimate = -1
        self.last: FastDiagnostics | None = None

    # -- state ---------------------------------------------------------------------------------------
    def reset(self) -> None:
        """Restore the initial estimates (the controller's whole state). The κ warning stays once per controller."""
        self._S[:] = self._S0
        self._Wk[:, W_OFF] = 0.0
        self._bad_estimate = -1
        self.last = None

    @property
    def min_eig_L(self) -> float:
        """λ_min over the links of the current L̂ (> 0: physically consistent)."""
        return float(np.min(min_eig_pseudo_inertias(self._S[:, S_PHI : S_PHI + 10])))

    def estimate_failure(self) -> str | None:
        """None while every estimate is valid (the kernel's Cholesky test of each L̂, Î finite > 0), else what is
        broken (link, quantity, value)."""
        if self._bad_estimate < 0:
            return None
        phi = self._S[:, S_PHI : S_PHI + 10]
        eig = min_eig_pseudo_inertias(phi)
        msg = estimate_failure(self.chain.joint_names, eig, phi, self._S[:, S_IM])
        if msg is None:  # the Cholesky test failed where the eigenvalue solver still sees λ_min > 0 (round-off)
            i = self._bad_estimate % self._n
            msg = (f"link {i + 1} ({self.chain.joint_names[i]}) pseudo-inertia estimate is numerically singular "
                   f"(Cholesky failed, λ_min(L̂) = {eig[i]:.3g})")  # fmt: skip
        return msg

    def _set_offset(self, torque_offset: np.ndarray | None) -> None:
        if torque_offset is None:
            self._Wk[: self._n, W_OFF] = 0.0
        else:
            self._Wk[: self._n, W_OFF] = _vec(torque_offset, self._n, "torque_offset")

    @property
    def phi_hat(self) -> np.ndarray:
        return self._S[:, S_PHI : S_PHI + 10].copy()

    @property
    def motor_inertia_hat(self) -> np.ndarray:
        if not self.adapt_motors:
            return self._motor0.copy()
        return self._S[:, S_IM].copy()

    # -- control -------------------------------------------------------------------------------------
    def compute(
        self, q: np.ndarray, qd: np.ndarray, target: CartesianTarget, torque_offset: np.ndarray | None = None
    ) -> np.ndarray:
        """Task-space control: CLIK then VDC. Returns the joint torques (n,) and adapts."""
        n = self._n
        self._set_offset(torque_offset)
        out = np.empty(self._out_size)
        try:  # fast path: float64 C-contiguous arrays (shapes are checked in the kernel)
            st = task_step(q, qd, target.pos, target.quat, target.twist, target.accel,
                           self._C, self._G, self._S, self._Wk, self._X, out)
        except TypeError:
            st = task_step(
                _vec(q, n, "q"), _vec(qd, n, "qd"), _vec(target.pos, 3, "target.pos"),
                _vec(target.quat, 4, "target quaternion"), _vec(target.twist, 6, "target.twist"),
                _vec(target.accel, 6, "target.accel"), self._C, self._G, self._S, self._Wk, self._X, out,
            )
        if st == ERR_SHAPE:
            for x, m, name in ((q, n, "q"), (qd, n, "qd"), (target.pos, 3, "target.pos"),
                               (target.quat, 4, "target quaternion"), (target.twist, 6, "target.twist"),
                               (target.accel, 6, "target.accel")):
                _vec(x, m, name)
        if st:
            self._status(st)
        self.last = FastDiagnostics(out, n, False)
        return out[:n]

    def compute_joint(
        self, q: np.ndarray, qd: np.ndarray, qd_r: np.ndarray, qdd_r: np.ndarray,
        torque_offset: np.ndarray | None = None,
    ) -> np.ndarray:  # fmt: skip
        """Joint-space control with given required velocities/accelerations (e.g. q̇_r = q̇_d + λ(q_d − q))."""
        n = self._n
        self._set_offset(torque_offset)
        out = np.empty(self._out_size)
        try:
            st = joint_step(q, qd, qd_r, qdd_r, self._C, self._G, self._S, self._Wk, self._X, out)
        except TypeError:
            st = joint_step(
                _vec(q, n, "q"), _vec(qd, n, "qd"), _vec(qd_r, n, "qd_r"), _vec(qdd_r, n, "qdd_r"),
                self._C, self._G, self._S, self._Wk, self._X, out,
            )
        if st == ERR_SHAPE:
            for x, name in ((q, "q"), (qd, "qd"), (qd_r, "qd_r"), (qdd_r, "qdd_r")):
                _vec(x, n, name)
        if st:
            self._status(st)
        self.last = FastDiagnostics(out, n, True)
        return out[:n]

    def _status(self, st: int) -> None:
        n = self._n
        if st < 0:
            i = int(self._X[X_ERRI])
            name = self.chain.joint_names[i] if 0 <= i < n else "?"
            if st == ERR_NAL:
                kap = self._Wk[i, W_KAP]
                raise ControllerDivergence(
                    f"link {i + 1} ({name}) estimate: NAL step overflowed (κ = {kap:.3g}, dt = {self.dt:g}, "
                    f"γ = {self.law.gamma:g}; mass estimate {self._S[i, S_PHI]:.3g} kg)"
                )
            if st == ERR_MOTOR:
                raise ControllerDivergence(
                    f"motor {i + 1} ({name}) estimate: NAL motor step overflowed: Î = {self._S[i, S_IM]:.3g} kg·m² "
                    f"would grow by exp({self._Wk[i, W_KAPM]:.3g}) in one step (dt = {self.dt:g}, "
                    f"γ_a = {self.law.gamma_a:g})"
                )
            if st == ERR_SIGNAL:
                raise ControllerDivergence(
                    f"link {i + 1} ({name}): the adaptation signal s = Wᵀ(V_r − V) is not finite (the required "
                    "motion q̇_r, q̈_r overflowed)"
                )
            exc, msg = _ERRORS[st]
            raise exc(msg)
        if st & ST_BAD_ESTIMATE:
            self._bad_estimate = int(self._X[X_ERRI])
        if st & (ST_BODY_KAPPA | ST_MOTOR_KAPPA) and not self._warned:
            self._warned = True  # once per controller, for all its estimators and episodes
            links = [i + 1 for i in range(n) if self._Wk[i, W_KAP] > KAPPA_WARN]
            motors = [i + 1 for i in range(n) if self._Wk[i, W_KAPM] > KAPPA_WARN]
            kap = max(self._Wk[:n, W_KAP].max(), self._Wk[:n, W_KAPM].max())
            warnings.warn(
                f"NAL step κ = (dt/γ)·max|d| = {kap:.3g} > {KAPPA_WARN:g} (links {links}, motors {motors}; "
                f"dt = {self.dt:g}, γ = {self.law.gamma:g}, γ_a = {self.law.gamma_a:g}): the estimate jumps by a "
                "factor exp(κ) in one step; raise γ (keep κ ≲ 0.1) or adapt at the physics rate. The step is not "
                "clamped. (Warned once per controller.)",
                RuntimeWarning,
                stacklevel=3,
            )


_COMPILED = False


def _ensure_compiled() -> None:
    """Compile (or load) the kernels for float64 C-contiguous arrays once, then forbid other specialisations,
    so that other input types raise TypeError (the wrapper then converts them) instead of compiling again."""
    global _COMPILED
    if _COMPILED:
        return
    _COMPILED = True
    warm_up()
    task_step.disable_compile()
    joint_step.disable_compile()
    min_eig_pseudo_inertias(np.zeros((1, 10)))


def warm_up() -> float:
    """Compile (or load from the cache) the kernels on a tiny chain; returns the seconds it took."""
    import time

    global _COMPILED
    _COMPILED = True
    t0 = time.perf_counter()
    n = 2
    axes = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
    chain = Chain(axes, np.zeros((n, 3)), np.array([np.eye(3)] * (n + 1)), np.array([[0.0, 0.0, 0.1]] * (n + 1)))
    phi = np.tile([1.0, 0.0, 0.0, 0.0, 0.01, 0.01, 0.01, 0.0, 0.0, 0.0], (n, 1))
    for law in (NaturalAdaptationLaw(10.0), FixedLaw(), RobustNaturalAdaptationLaw(10.0)):
        c = FastVDCController(chain, phi, np.full(n, 0.01), law, torque_limits=np.ones(n))
        c.compute_joint(np.zeros(n), np.zeros(n), np.ones(n), np.ones(n))
        tgt = CartesianTarget(np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(6), np.zeros(6))
        c.compute(np.zeros(n), np.zeros(n), tgt)
    return time.perf_counter() - t0
