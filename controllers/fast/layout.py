"""The shared array layout of the numba twins (``controllers/fast/*.py``): column offsets of the packed arrays,
law ids and status codes (numba treats these module-level ints as compile-time constants).

* ``C`` (n+1, CW): per-joint constants (axis, anchor, ϰ, fixed placement, K_B, k_a, q_pref, projection boxes,
  torque limit, the robust law's prior factor K₀ and its inverse); row n holds the end-effector placement;
* ``G`` (GW,): global constants (gravity, ξ, damping, null-space gain, law, c = dt/γ, ρ, ...);
* ``S`` (n, SW): the controller state (φ̂, the NAL factor F with L̂ = F Fᵀ, Zhu's θ̂, Î_m);
* ``Wk`` (n+1, WW), ``X`` (XW,): work arrays;
* ``out`` (``out_size(n)``): a fresh 1-D array per step (τ, q̇_r, q̈_r, e, κ, Î_m, φ̂, c M, saturation).
"""

from __future__ import annotations

from controllers.adaptation import BOX_TOL, KAPPA_WARN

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
