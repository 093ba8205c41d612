"""Numba twin of ``controllers/recursion.py``: the VDC forward/backward recursion (eqs. 32–35, 41–43, 47, 49) with
the regressor of eq. 15 and the adaptation signals of eq. 10, as explicit scalar loops over the packed arrays of
``controllers.fast.layout``. ``tests/test_fast_twins.py`` holds it equal to ``recursion.vdc_recursion``.
"""

from __future__ import annotations

from numba import njit

from controllers.fast.layout import (
    C_FP,
    C_FR,
    C_KA,
    C_KB,
    C_KP,
    G_GRAV,
    S_IM,
    S_PHI,
    W_FS,
    W_QDDR_,
    W_QDR_,
    W_RB,
    W_RJ,
    W_RJP,
    W_S,
    X_ARB,
    X_ART,
    X_E6,
    X_FR,
    X_FT,
    X_GB,
    X_REG,
    X_VB,
    X_VRB,
    X_VRT,
    X_VT,
)


@njit(cache=True)
def vdc_recursion(q, qd, C, G, S, Wk, X, out):
    """Twin of ``recursion.vdc_recursion``: the VDC forward/backward pass (eqs. 32–35, 41–43, 47, 49) with the
    estimates φ̂, Î_m of ``S`` and q̇_r, q̈_r read from Wk[:, W_QDR_], Wk[:, W_QDDR_]. Writes τ to out[0:n],
    q̇_r, q̈_r to out[n:3n] and the adaptation signals s = Wᵀ(V_r − V) (eq. 10) to Wk[:, W_S:W_S+10]."""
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
