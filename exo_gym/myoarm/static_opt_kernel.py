"""Numba twins of the muscled wearer's once-per-step and per-substep work (docs/design.md, "The muscled wearer
(myoarm)"), held to their Python references in tests/test_static_opt_twin.py:

- ``solve_activations_into``: ``exo_gym.myoarm.static_opt.solve_activations``, the same primal active-set method
  (the same start, the same free/held sets, the same step to the first bound, the same release rule and tolerance)
  with the k × k Woodbury system I + w A_F A_Fᵀ solved by Cholesky (it is symmetric positive definite, λ ≥ 1)
  instead of LAPACK's LU: equal to the Python solver within round-off (the tests' budgets: ``TWIN_ATOL``,
  ``TWIN_ATOL_SATURATED``);
- ``muscle_gain_bias_into``: MuJoCo's ``mju_muscleGain`` / ``mju_muscleBias`` (engine_util_misc.c: the
  piecewise-quadratic length curve FL of the normalised length L = range₀ + (l − lr₀)/L₀, L₀ = (lr₁ − lr₀)/(range₁ −
  range₀), the velocity curve FV of V = v/(L₀ vmax), the passive curve FP, all times −F₀, F₀ = scale/acc0 where the
  force is given negative), one loop over the muscles instead of 126 Python calls;
- ``coordinate_moments_into``: R = Tᵀ Mᵀ (7, m), the muscles' moments on the person's seven coordinates read
  straight from MuJoCo's sparse ``actuator_moment`` (rows ``moment_rowadr``/``moment_rownnz``, columns
  ``moment_colind``), T = ∂q_full/∂q7 (``MyoChain.map_matrix``), as ``static_opt.moment_matrix`` then Tᵀ;
- ``apply_couplings_into``: ``exo_gym.strapped.coupling.apply_couplings`` (the wrenches by the compiled loop's
  twin ``exo_gym.compiled.coupling.coupling_wrenches_from_state``, applied by MuJoCo's own ``mj_applyFT`` through
  its C API, ``exo_gym.compiled.mujoco_capi``) plus the step's sums of squares and peaks that
  ``CoupledWearer.substep`` records.

Importing this module imports numba (the wearer imports it when the env is built, not at ``import exo_gym``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from exo_gym.compiled.coupling import coupling_wrenches_from_state
from exo_gym.compiled.mujoco_capi import (
    call_apply_ft,
    capi_problem,
    data_address,
    function_addresses,
    model_address,
)

__all__ = [
    "TWIN_ATOL",
    "TWIN_ATOL_SATURATED",
    "apply_couplings_into",
    "capi_problem",
    "coordinate_moments_into",
    "data_address",
    "function_addresses",
    "model_address",
    "muscle_bias",
    "muscle_gain",
    "muscle_gain_bias_into",
    "solve_activations_into",
    "static_optimisation_into",
]

MJ_MINVAL = 1e-15
"""MuJoCo's ``mjMINVAL``: the smallest denominator of its muscle curves."""
EPS = float(np.finfo(float).eps)
TWIN_ATOL = 1e-9
"""Round-off budget of the compiled solver against ``static_opt.solve_activations`` (activations, absolute) where
the wanted torque is within the muscles' strength (the wearer's regime: residual ≲ 1e-5 N·m); the two take the same
iterations. Observed on the tests' random and recorded problems: ≤ 1e-15."""
TWIN_ATOL_SATURATED = 1e-5
"""The budget where the torque is beyond the muscles (residual of N·m to 100s of N·m, objective ½w‖r‖² ~ 1e11): the
free muscles' minimum w A_Fᵀ (I + w A_F A_Fᵀ)⁻¹ r then cancels terms of w‖r‖ ≈ 1e8 down to O(1), so two
factorisations' round-off (~1e-16 of them) moves activations by up to ~1e-6 along directions that barely change the
objective. Where such a minimiser is not unique (a flat direction of the objective), the two may part at a
round-off tie, one iteration apart, at activations far apart but objectives equal to ~1e-13 relative (observed on
100 random problems beyond the arm: 1 of them; the objectives always equal to 1e-12 relative)."""


@njit(cache=True)
def _gain_length(length: float, lmin: float, lmax: float) -> float:
    """MuJoCo's normalised active force-length curve FL (``mju_muscleGainLength``): 0 outside [lmin, lmax], two
    half-quadratics each side of the optimum L = 1, where FL = 1."""
    if length < lmin or length > lmax:
        return 0.0
    a = 0.5 * (lmin + 1.0)
    b = 0.5 * (1.0 + lmax)
    if length <= a:
        x = (length - lmin) / max(MJ_MINVAL, a - lmin)
        return 0.5 * x * x
    if length <= 1.0:
        x = (1.0 - length) / max(MJ_MINVAL, 1.0 - a)
        return 1.0 - 0.5 * x * x
    if length <= b:
        x = (length - 1.0) / max(MJ_MINVAL, b - 1.0)
        return 1.0 - 0.5 * x * x
    x = (lmax - length) / max(MJ_MINVAL, lmax - b)
    return 0.5 * x * x


@njit(cache=True)
def muscle_gain(length: float, vel: float, lr0: float, lr1: float, acc0: float, prm: np.ndarray) -> float:
    """Twin of ``mujoco.mju_muscleGain``: −F₀ FL(L) FV(V), prm = (range₀, range₁, force, scale, lmin, lmax, vmax,
    fpmax, fvmax)."""
    force = prm[2]
    if force < 0.0:
        force = prm[3] / max(MJ_MINVAL, acc0)
    L0 = (lr1 - lr0) / max(MJ_MINVAL, prm[1] - prm[0])
    L = prm[0] + (length - lr0) / max(MJ_MINVAL, L0)
    V = vel / max(MJ_MINVAL, L0 * prm[6])
    FL = _gain_length(L, prm[4], prm[5])
    fvmax = prm[8]
    y = fvmax - 1.0
    if V <= -1.0:
        FV = 0.0
    elif V <= 0.0:
        FV = (V + 1.0) * (V + 1.0)
    elif V <= y:
        FV = fvmax - (y - V) * (y - V) / max(MJ_MINVAL, y)
    else:
        FV = fvmax
    return -force * FL * FV


@njit(cache=True)
def muscle_bias(length: float, lr0: float, lr1: float, acc0: float, prm: np.ndarray) -> float:
    """Twin of ``mujoco.mju_muscleBias``: −F₀ FP(L), FP half-quadratic from L = 1 to b = (1 + lmax)/2 (there
    fpmax/2), linear beyond, prm as ``muscle_gain``'s."""
    force = prm[2]
    if force < 0.0:
        force = prm[3] / max(MJ_MINVAL, acc0)
    L0 = (lr1 - lr0) / max(MJ_MINVAL, prm[1] - prm[0])
    L = prm[0] + (length - lr0) / max(MJ_MINVAL, L0)
    b = 0.5 * (1.0 + prm[5])
    if L <= 1.0:
        return 0.0
    if L <= b:
        x = (L - 1.0) / max(MJ_MINVAL, b - 1.0)
        return -force * prm[7] * 0.5 * x * x
    x = (L - b) / max(MJ_MINVAL, b - 1.0)
    return -force * prm[7] * (0.5 + x)


@njit(cache=True)
def muscle_gain_bias_into(  # noqa: PLR0913  # MuJoCo's arrays of the muscles, the outputs
    length, velocity, lengthrange, acc0, gainprm, biasprm, muscles, g, p
):
    """g[i], p[i] of muscle ``muscles[i]``: its force f = g a + p at the current lengths and velocities (MuJoCo's
    ``actuator_length``, ``actuator_velocity``; the model's ``actuator_lengthrange``, ``actuator_acc0``,
    ``actuator_gainprm``, ``actuator_biasprm``)."""
    for i in range(muscles.shape[0]):
        u = muscles[i]
        lr0, lr1 = lengthrange[u, 0], lengthrange[u, 1]
        g[i] = muscle_gain(length[u], velocity[u], lr0, lr1, acc0[u], gainprm[u])
        p[i] = muscle_bias(length[u], lr0, lr1, acc0[u], biasprm[u])


@njit(cache=True)
def coordinate_moments_into(moment, rownnz, rowadr, colind, muscles, dof_pos, T, R):
    """R (k, m) = Tᵀ Mᵀ: R[c, i] = Σ over the nonzeros (u = muscles[i], dof j) of MuJoCo's sparse actuator moment
    M[u, j] T[dof_pos[j], c]; ``dof_pos`` (nv,) the position of dof j in the person's dofs (−1: not one)."""
    k = T.shape[1]
    for i in range(muscles.shape[0]):
        for c in range(k):
            R[c, i] = 0.0
        u = muscles[i]
        for adr in range(rowadr[u], rowadr[u] + rownnz[u]):
            pos = dof_pos[colind[adr]]
            if pos >= 0:
                mij = moment[adr]
                for c in range(k):
                    R[c, i] += T[pos, c] * mij


@njit(cache=True)
def _cholesky_solve(G, r, y):
    """y = G⁻¹ r for G (k, k) symmetric positive definite, overwritten by its Cholesky factor L (lower)."""
    k = G.shape[0]
    for j in range(k):
        s = G[j, j]
        for q in range(j):
            s -= G[j, q] * G[j, q]
        d = math.sqrt(s)
        G[j, j] = d
        for i in range(j + 1, k):
            s = G[i, j]
            for q in range(j):
                s -= G[i, q] * G[j, q]
            G[i, j] = s / d
    for i in range(k):  # L z = r
        s = r[i]
        for q in range(i):
            s -= G[i, q] * y[q]
        y[i] = s / G[i, i]
    for i in range(k - 1, -1, -1):  # Lᵀ y = z
        s = y[i]
        for q in range(i + 1, k):
            s -= G[q, i] * y[q]
        y[i] = s / G[i, i]


@njit(cache=True)
def _free_minimum(A, b, weight, free, upper, G, r, y):
    """y = (I + w A_F A_Fᵀ)⁻¹ (b − A_U 1) (the free muscles' minimum is a_F = w A_Fᵀ y; Woodbury)."""
    k, m = A.shape
    for i in range(k):
        s = b[i]
        for j in range(m):
            if upper[j]:
                s -= A[i, j]
        r[i] = s
        for q in range(i + 1):
            s = 0.0
            for j in range(m):
                if free[j]:
                    s += A[i, j] * A[q, j]
            G[i, q] = weight * s + (1.0 if i == q else 0.0)
            G[q, i] = G[i, q]
    _cholesky_solve(G, r, y)


@njit(cache=True)
def solve_activations_into(A, b, weight, start, has_start, max_iterations, a):  # noqa: C901, PLR0912
    """Twin of ``static_opt.solve_activations`` (see it: min ½‖a‖² + ½ w‖Aa − b‖², 0 ≤ a ≤ 1, primal active set):
    the activations into ``a`` (m,), from ``start`` if ``has_start`` else the clipped unconstrained minimum.
    Returns (iterations, converged); not converged after ``max_iterations``, ``a`` is the last iterate (the
    caller answers with the reference solver, as the Python solver does)."""
    k, m = A.shape
    G = np.empty((k, k))
    r = np.empty(k)
    y = np.empty(k)
    lower = np.empty(m, dtype=np.bool_)
    upper = np.empty(m, dtype=np.bool_)
    free = np.empty(m, dtype=np.bool_)
    if has_start:
        for j in range(m):
            a[j] = min(max(start[j], 0.0), 1.0)
    else:
        free[:] = True
        upper[:] = False
        _free_minimum(A, b, weight, free, upper, G, r, y)
        for j in range(m):
            s = 0.0
            for i in range(k):
                s += A[i, j] * y[i]
            a[j] = min(max(weight * s, 0.0), 1.0)
    for j in range(m):
        lower[j] = a[j] <= 0.0
        upper[j] = a[j] >= 1.0
    # the gradient's rounding error bound, as the Python solver's
    rowsum = np.empty(k)
    for i in range(k):
        s = abs(b[i])
        for j in range(m):
            s += abs(A[i, j])
        rowsum[i] = s
    tol = np.empty(m)
    for j in range(m):
        s = 0.0
        for i in range(k):
            s += abs(A[i, j]) * rowsum[i]
        tol[j] = 1e-12 + 100.0 * EPS * weight * s
    p = np.empty(m)
    target = np.empty(m)
    Aa = np.empty(k)
    for it in range(1, max_iterations + 1):
        nfree = 0
        for j in range(m):
            free[j] = not (lower[j] or upper[j])
            nfree += free[j]
        if nfree > 0:
            _free_minimum(A, b, weight, free, upper, G, r, y)
            best, jb = np.inf, -1
            for j in range(m):
                if free[j]:
                    s = 0.0
                    for i in range(k):
                        s += A[i, j] * y[i]
                    target[j] = weight * s
                    p[j] = target[j] - a[j]
                    if p[j] < 0.0:
                        t = -a[j] / p[j]
                    elif p[j] > 0.0:
                        t = (1.0 - a[j]) / p[j]
                    else:
                        t = np.inf
                    if t < best or jb < 0:  # the first smallest, as np.argmin
                        best, jb = t, j
            if best < 1.0:  # a muscle reaches a bound first: step there and hold it
                for j in range(m):
                    if free[j]:
                        a[j] += best * p[j]
                if p[jb] < 0.0:
                    a[jb] = 0.0
                    lower[jb] = True
                else:
                    a[jb] = 1.0
                    upper[jb] = True
                continue
            for j in range(m):
                if free[j]:
                    a[j] = target[j]
        for i in range(k):
            s = 0.0
            for j in range(m):
                s += A[i, j] * a[j]
            Aa[i] = s - b[i]
        worst, iw = -np.inf, -1
        for j in range(m):
            s = 0.0
            for i in range(k):
                s += A[i, j] * Aa[i]
            grad = a[j] + weight * s
            wrong = (-grad if lower[j] else 0.0) + (grad if upper[j] else 0.0) - tol[j]
            if wrong > worst:  # the first largest, as np.argmax
                worst, iw = wrong, j
        if worst <= 0.0:
            return it, True
        lower[iw] = False
        upper[iw] = False
    return max_iterations, False


@njit(cache=True)
def static_optimisation_into(  # noqa: PLR0913  # MuJoCo's arrays of the muscles and moments, the problem, outputs
    length,
    velocity,
    lengthrange,
    acc0,
    gainprm,
    biasprm,
    moment,
    rownnz,
    rowadr,
    colind,
    muscles,
    dof_pos,
    T,
    tau,
    cancel_passive,
    weight,
    start,
    max_iterations,
    a,
    residual,
):
    """One static optimisation of the muscled wearer (``MyoArmWearer.drive``): R = Tᵀ Mᵀ, (g, p) of the muscles,
    b = τ − R p (``cancel_passive``) or τ, A = R diag(g), then ``solve_activations_into`` warm-started at
    ``start``; the activations into ``a``, the residual b − A a into ``residual``. Returns (iterations,
    converged)."""
    k, m = T.shape[1], muscles.shape[0]
    R = np.empty((k, m))
    g = np.empty(m)
    p = np.empty(m)
    coordinate_moments_into(moment, rownnz, rowadr, colind, muscles, dof_pos, T, R)
    muscle_gain_bias_into(length, velocity, lengthrange, acc0, gainprm, biasprm, muscles, g, p)
    b = np.empty(k)
    for c in range(k):
        s = 0.0
        if cancel_passive:
            for i in range(m):
                s += R[c, i] * p[i]
        b[c] = tau[c] - s
        for i in range(m):
            R[c, i] *= g[i]
    it, ok = solve_activations_into(R, b, weight, start, True, max_iterations, a)
    for c in range(k):
        s = 0.0
        for i in range(m):
            s += R[c, i] * a[i]
        residual[c] = b[c] - s
    return it, ok


@njit(cache=True)
def apply_couplings_into(  # noqa: PLR0913  # MuJoCo's arrays and C API, the couplings' tables, the step's sums
    fn_apply,
    m_addr,
    d_addr,
    qfrc,
    cvel,
    subtree_com,
    body_rootid,
    site_bodyid,
    site_xpos,
    site_xmat,
    cids,
    K,
    D,
    prest,
    Rrest,
    w,
    inter_sq,
    inter_peak,
):
    """Twin of ``exo_gym.strapped.coupling.apply_couplings`` and of ``CoupledWearer.substep``'s records: every
    coupling c's wrench w[c] (cids[c] = exo site, person's site, exo site's body, person's site's body) applied to
    the exo's body (+w) and the person's (−w) at the exo site point by ``mj_applyFT`` (address ``fn_apply``) into
    ``qfrc`` (``data.qfrc_applied``); w² added to ``inter_sq``, the force magnitude's running maximum in
    ``inter_peak``."""
    nc = cids.shape[0]
    twists = np.empty((nc, 2, 6))
    coupling_wrenches_from_state(
        cvel, subtree_com, body_rootid, site_bodyid, site_xpos, site_xmat, cids[:, 0], cids[:, 1], K, D, prest,
        Rrest, twists, w,
    )  # fmt: skip
    buf = np.empty(9)
    force, torque, point = buf[0:3], buf[3:6], buf[6:9]
    for c in range(nc):
        for i in range(3):
            point[i] = site_xpos[cids[c, 0], i]
        for side in range(2):  # the exo's body gets +w, the person's −w
            sign = 1.0 if side == 0 else -1.0
            for i in range(3):
                force[i] = sign * w[c, i]
                torque[i] = sign * w[c, 3 + i]
            call_apply_ft(
                fn_apply, m_addr, d_addr, force.ctypes.data, torque.ctypes.data, point.ctypes.data, cids[c, 2 + side],
                qfrc.ctypes.data,
            )  # fmt: skip
        f2 = 0.0
        for i in range(6):
            inter_sq[c, i] += w[c, i] * w[c, i]
            if i < 3:
                f2 += w[c, i] * w[c, i]
        inter_peak[c] = max(inter_peak[c], math.sqrt(f2))
