"""Numba twins of the strapped wearer's intended-motion table (``exo_gym.strapped.wearer``): ``clik_rows``, the CLIK
of ``clik_table_reference`` with MuJoCo's own kinematics called through its C API (``mj_kinematics``,
``mj_comPos``, ``mj_jacSite``, ``mju_mat2Quat`` at the addresses of ``exo_gym.compiled.mujoco_capi``), and
``hermite_into``, the cubic Hermite interpolation of ``hermite_reference``; and ``disturbance_rows`` for the
other table of the reset, ``exo_gym.strapped.motor.disturbance_table``'s tremor and noise (its sines carried from
row to row by the angle-addition formulas, ``disturbance_table_twin``, which ``disturbance_table`` calls).

``clik_rows`` takes the reference's steps in its order: per row the pose error e = [x_d − x; e_o] (e_o of paper
eq. 38, ``controllers.rotations.orientation_error``), v = ẋ_d + ξ e, z = −k_n (q − q_pref), the damped
least-squares step Δq = J⁺ v + (1 − J⁺J) z with J⁺ = solve(A, J)ᵀ, A = J Jᵀ + λ² 1 (``controllers.dls``'s
``dls_step`` with z), then q ← clip(q + Δt Δq). What differs is only round-off: the step is multiplied out as
Δq = z + Jᵀ A⁻¹ (v − J z) and solved with a Cholesky factor of A (as ``controllers.fast.kinematics._clik``), where
the reference forms J⁺ = solve(A, J)ᵀ and N = 1 − J⁺J by LAPACK's LU, and the products are plain sums in index
order, not BLAS's. MuJoCo's functions are the same C code the bindings call (``clik_problem`` checks their results
bit for bit at first use). ``hermite_into`` evaluates the reference's expressions in numpy's order, element by
element: the same bits.

``tests/test_clik_table_twin.py`` holds each equal to its reference.
"""

from __future__ import annotations

import functools
import math

import mujoco
import numpy as np
from numba import njit

from exo_gym.compiled.mujoco_capi import (
    KINEMATICS_FUNCTIONS,
    addresses_of,
    call_jac_site,
    call_mat2quat,
    call_step,
    capi_problem,
    data_address,
    model_address,
    symbols_problem,
)

F_KINEMATICS, F_COM_POS, F_JAC_SITE, F_MAT2QUAT = 0, 1, 2, 3
"""Where ``kinematics_addresses()`` puts each function (``KINEMATICS_FUNCTIONS``' order)."""


@functools.cache
def kinematics_addresses() -> np.ndarray:
    """(4,) int64: the addresses of ``KINEMATICS_FUNCTIONS`` (check ``clik_problem()`` first)."""
    return np.array(addresses_of(KINEMATICS_FUNCTIONS), dtype=np.int64)


@njit(cache=True)
def dls_null_step(J, v, damping, z, out, L, w):
    """Δq = J⁺ v + (1 − J⁺J) z into ``out`` (n,) for the task Jacobian J (m×n), J⁺ = Jᵀ A⁻¹, A = J Jᵀ + λ² 1:
    ``controllers.dls.dls_step`` with z, multiplied out as Δq = z + Jᵀ A⁻¹ (v − J z) and solved with a Cholesky
    factor of A (the numba CLIK's ``controllers.fast.kinematics._clik`` form; the same value to round-off).
    Scratch: ``L`` (m, m) for A and its factor, ``w`` (m,) for v − J z and A⁻¹ (v − J z)."""
    m, n = J.shape
    lam2 = damping * damping
    for r in range(m):  # A's lower triangle, overwritten by its factor row by row
        for c in range(r + 1):
            acc = 0.0
            for k in range(n):
                acc += J[r, k] * J[c, k]
            L[r, c] = acc + lam2 if r == c else acc
    for r in range(m):
        for c in range(r + 1):
            acc = L[r, c]
            for j in range(c):
                acc -= L[r, j] * L[c, j]
            L[r, c] = math.sqrt(acc) if r == c else acc / L[c, c]
    for r in range(m):
        acc = 0.0
        for j in range(n):
            acc += J[r, j] * z[j]
        w[r] = v[r] - acc
    for r in range(m):
        acc = w[r]
        for k in range(r):
            acc -= L[r, k] * w[k]
        w[r] = acc / L[r, r]
    for r in range(m - 1, -1, -1):
        acc = w[r]
        for k in range(r + 1, m):
            acc -= L[k, r] * w[k]
        w[r] = acc / L[r, r]
    for i in range(n):
        acc = 0.0
        for r in range(m):
            acc += J[r, i] * w[r]
        out[i] = z[i] + acc


@njit(cache=True)
def clik_rows(  # noqa: PLR0913  # the CLIK problem of clik_table_reference, as arrays and addresses
    fn,
    m_addr,
    d_addr,
    qpos,
    site_xpos,
    site_xmat,
    qpos_ids,
    dof_ids,
    site,
    pos,
    quat,
    twist,
    times,
    q0,
    lower,
    upper,
    xi,
    damping,
    kn,
    jac,
    out,
):
    """The rows (len(times), k) of ``clik_table_reference`` into ``out``. ``qpos``, ``site_xpos`` and
    ``site_xmat`` are the bindings' numpy views of the ``mjData`` at ``d_addr`` (written before and read after
    the C calls), ``fn`` the addresses of ``kinematics_addresses()``, ``q0`` already clipped to [lower, upper],
    ``jac`` a (6, nv) C-contiguous scratch (mj_jacSite's jacp then jacr)."""
    nrows, k = out.shape[0], q0.shape[0]
    nv = jac.shape[1]
    jacp = jac.ctypes.data
    jacr = jacp + 3 * nv * 8
    J = np.empty((6, k))
    L, w6 = np.empty((6, 6)), np.empty(6)
    cur = np.empty(4)
    mat = np.empty(9)
    e = np.empty(6)
    v = np.empty(6)
    z = np.empty(k)
    qd = np.empty(k)
    q = q0.copy()
    q_pref = np.empty(k)
    for i in range(k):
        q_pref[i] = 0.5 * (lower[i] + upper[i])
    for r in range(nrows):
        for i in range(k):
            out[r, i] = q[i]
        if r == nrows - 1:
            break
        for i in range(k):
            qpos[qpos_ids[i]] = q[i]
        call_step(fn[F_KINEMATICS], m_addr, d_addr)
        call_step(fn[F_COM_POS], m_addr, d_addr)
        call_jac_site(fn[F_JAC_SITE], m_addr, d_addr, jacp, jacr, site)
        for c in range(3):
            e[c] = pos[r, c] - site_xpos[site, c]
        for c in range(9):
            mat[c] = site_xmat[site, c]
        call_mat2quat(fn[F_MAT2QUAT], cur.ctypes.data, mat.ctypes.data)
        # e_o = η ε_d − η_d ε − ε_d × ε, the desired quaternion flipped into the current one's hemisphere (eq. 38)
        dw, dx, dy, dz = quat[r, 0], quat[r, 1], quat[r, 2], quat[r, 3]
        if dw * cur[0] + dx * cur[1] + dy * cur[2] + dz * cur[3] < 0.0:
            dw, dx, dy, dz = -dw, -dx, -dy, -dz
        w, x, y, zz = cur[0], cur[1], cur[2], cur[3]
        e[3] = (w * dx - dw * x) - (dy * zz - dz * y)
        e[4] = (w * dy - dw * y) - (dz * x - dx * zz)
        e[5] = (w * dz - dw * zz) - (dx * y - dy * x)
        for c in range(6):
            v[c] = twist[r, c] + xi * e[c]
            for i in range(k):
                J[c, i] = jac[c, dof_ids[i]]
        for i in range(k):
            z[i] = -kn * (q[i] - q_pref[i])
        dls_null_step(J, v, damping, z, qd, L, w6)
        dt = times[r + 1] - times[r]
        for i in range(k):
            q[i] = min(max(q[i] + dt * qd[i], lower[i]), upper[i])
    return


@njit(cache=True)
def hermite_into(t_rows, q_rows, t, q_out, qd_out):
    """(q, q̇) of ``hermite_reference`` at the times ``t`` into ``q_out``, ``qd_out`` (len(t), k): the slopes
    central differences (q_{r+1} − q_{r−1}) / (2h) (``np.gradient``'s interior; 0 at the end rows), the spline's
    basis polynomials in the reference's operation order."""
    n, k = q_rows.shape
    h = t_rows[1] - t_rows[0]
    slope = np.zeros((n, k))
    for r in range(1, n - 1):
        for j in range(k):
            slope[r, j] = (q_rows[r + 1, j] - q_rows[r - 1, j]) / (2.0 * h)
    t0, t1 = t_rows[0], t_rows[n - 1]
    for i in range(t.shape[0]):
        tc = min(max(t[i], t0), t1)
        r = min(max(int((tc - t0) / h), 0), n - 2)
        s = (tc - t_rows[r]) / h
        s2 = s * s
        s3 = s * s * s
        a0 = 2 * s3 - 3 * s2 + 1
        b0 = s3 - 2 * s2 + s
        a1 = -2 * s3 + 3 * s2
        b1 = s3 - s2
        da0 = 6 * s2 - 6 * s
        db0 = 3 * s2 - 4 * s + 1
        da1 = -6 * s2 + 6 * s
        db1 = 3 * s2 - 2 * s
        inside = t[i] >= t0 and t[i] <= t1
        for j in range(k):
            p0, p1 = q_rows[r, j], q_rows[r + 1, j]
            m0, m1 = slope[r, j] * h, slope[r + 1, j] * h
            q_out[i, j] = a0 * p0 + b0 * m0 + a1 * p1 + b1 * m1
            qd_out[i, j] = (da0 * p0 + db0 * m0 + da1 * p1 + db1 * m1) / h if inside else 0.0


DISTURBANCE_BLOCK = 64
"""Rows between the exact sines of ``disturbance_rows``: each block's first row is sin/cos of the angle, the others
rotate it on by ω Δt (the error grows by a few u a row, so ≲ 4 · 64 u of each unit sine)."""


@njit(cache=True)
def disturbance_rows(ts, dt, freqs, phases, amps, tremor_amp, tremor_freq, tremor_phase, block, out):
    """Twin of ``exo_gym.strapped.motor.disturbance_table`` into ``out`` (len(ts), k) for times ``ts`` spaced by
    ``dt``: out_ij = a_j Σ_q sin(2π f_jq t_i + φ_jq) + A_j sin(2π f_tr t_i + φ_tr). Each noise sine is evaluated
    exactly (as the reference: ((2π f) t + φ)) at every ``block``-th row and carried between by the rotation
    (sin, cos)(θ + ω Δt) = (s cos ωΔt + c sin ωΔt, c cos ωΔt − s sin ωΔt), ω = 2π f (the angle-addition
    formulas): two products and a sum a row instead of a sine. ``block`` = 1: every sine exact (times not evenly
    spaced). The tremor, one sine a row, is always exact."""
    n = ts.shape[0]
    k, m = freqs.shape
    two_pi = 2.0 * np.pi
    s, c, sd, cd = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    for j in range(k):
        for q in range(m):
            w = two_pi * freqs[j, q]
            sd[q], cd[q] = math.sin(w * dt), math.cos(w * dt)
        for i in range(n):
            if i % block == 0:
                for q in range(m):
                    a = two_pi * freqs[j, q] * ts[i] + phases[j, q]
                    s[q], c[q] = math.sin(a), math.cos(a)
            else:
                for q in range(m):
                    s[q], c[q] = s[q] * cd[q] + c[q] * sd[q], c[q] * cd[q] - s[q] * sd[q]
            acc = 0.0
            for q in range(m):
                acc += s[q]
            out[i, j] = amps[j] * acc
    for i in range(n):
        tremor = math.sin(two_pi * tremor_freq * ts[i] + tremor_phase)
        for j in range(k):
            out[i, j] += tremor * tremor_amp[j]


def disturbance_table_twin(  # noqa: PLR0913  # disturbance_table's arguments
    ts: np.ndarray,
    freqs: np.ndarray,
    phases: np.ndarray,
    amps: np.ndarray,
    tremor_amp: np.ndarray,
    tremor_freq: float,
    tremor_phase: float,
) -> np.ndarray:
    """``exo_gym.strapped.motor.disturbance_table``'s (len(ts), k) by ``disturbance_rows``: the rotation between
    exact rows where ``ts`` is evenly spaced (to 1e-9 of the spacing, as the substeps' k·Δt are), every sine exact
    otherwise."""
    ts = np.ascontiguousarray(ts, dtype=float)
    dt = float(ts[1] - ts[0]) if len(ts) > 1 else 0.0
    even = len(ts) < 3 or bool(np.max(np.abs(np.diff(ts) - dt)) <= 1e-9 * abs(dt))
    out = np.empty((len(ts), np.shape(freqs)[0]))
    disturbance_rows(
        ts,
        dt,
        np.ascontiguousarray(freqs, dtype=float),
        np.ascontiguousarray(phases, dtype=float),
        np.ascontiguousarray(amps, dtype=float),
        np.ascontiguousarray(tremor_amp, dtype=float),
        float(tremor_freq),
        float(tremor_phase),
        DISTURBANCE_BLOCK if even else 1,
        out,
    )
    return out


_PROBE_XML = """<mujoco><worldbody><body pos="0 0 1"><joint axis="0 1 0"/><geom type="capsule" fromto="0 0 0 0.3 0 0"
size="0.03" mass="1"/><body pos="0.3 0 0" euler="10 20 30"><joint axis="0 0 1"/><geom type="capsule"
fromto="0 0 0 0.2 0 0" size="0.02" mass="0.5"/><site name="s" pos="0.2 0.01 0" euler="5 -15 40"/></body></body>
</worldbody></mujoco>"""


@njit(cache=True)
def _probe(fn, m_addr, d_addr, qpos, q, site, jac, mat, quat):
    for i in range(q.shape[0]):
        qpos[i] = q[i]
    call_step(fn[F_KINEMATICS], m_addr, d_addr)
    call_step(fn[F_COM_POS], m_addr, d_addr)
    call_jac_site(fn[F_JAC_SITE], m_addr, d_addr, jac.ctypes.data, jac.ctypes.data + 3 * jac.shape[1] * 8, site)
    call_mat2quat(fn[F_MAT2QUAT], quat.ctypes.data, mat.ctypes.data)


@functools.cache
def clik_problem() -> str | None:
    """None if ``clik_rows`` can run here (MuJoCo's C API usable, and its kinematics called from numba equal to
    the bindings' bit for bit on a small model), else why not (one line)."""
    problem = capi_problem() or symbols_problem(KINEMATICS_FUNCTIONS)
    if problem is not None:
        return problem
    m = mujoco.MjModel.from_xml_string(_PROBE_XML)
    ref, fast = mujoco.MjData(m), mujoco.MjData(m)
    q = np.array([0.4, -0.7])
    ref.qpos[:] = q
    mujoco.mj_kinematics(m, ref)
    mujoco.mj_comPos(m, ref)
    jac_ref = np.zeros((6, m.nv))
    mujoco.mj_jacSite(m, ref, jac_ref[:3], jac_ref[3:], 0)
    quat_ref = np.empty(4)
    mujoco.mju_mat2Quat(quat_ref, ref.site_xmat[0])
    jac, quat = np.zeros((6, m.nv)), np.empty(4)
    mat = ref.site_xmat[0].copy()
    _probe(kinematics_addresses(), model_address(m), data_address(fast), fast.qpos, q, 0, jac, mat, quat)
    same = all(
        np.array_equal(a, b)
        for a, b in ((ref.site_xpos, fast.site_xpos), (ref.site_xmat, fast.site_xmat), (jac_ref, jac), (quat_ref, quat))
    )
    if not same:
        return "MuJoCo's kinematics called from compiled code differ from the bindings' (self-test failed)"
    return None
