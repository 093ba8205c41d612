"""One whole env step of ExoArm-v0 / ExoArmResidual-v0 compiled: ``frame_skip`` physics substeps of (low-level
controller, torque clip, person's wrench, ``mj_step2`` + ``mj_step1``, divergence checks) without a return to
Python, then the observation and the reward terms of the state after the step.

It is the numba twin of ``ExoArmEnv._substep`` / ``ExoArmEnv.step`` / ``ExoArmEnv._reward`` (and of
``PDGravityController`` / ``ComputedTorqueController`` on the fast kernel), in the same operation order, so both
paths give the same numbers (tests/test_compiled_loop.py). Where the Python path would format a failure message
or raise, the loop stops *at that substep* with a stop code and leaves the state as the Python path would have it;
the env then builds the same message from that state (``exo_gym.compiled.fast_path``).

Array arguments (float64 C-contiguous unless said): ``addr`` int64 [mjModel*, mjData*, the four function
addresses of ``mujoco_capi.FUNCTIONS``]; the MjData views qpos, qvel, qacc, ctrl, qfrc_applied, site_xpos
(nsite, 3), site_xmat (nsite, 9), warning.number (int32); ``cfg`` (CF_*); limits and action scale (n,); the raw
action (n,); the task table (N, 3/4/6/6); the person's intended motion (N, 3/4/6), noise frequencies and phases
(6, m), amplitudes (6,) and tremor [amplitude, frequency, phase, direction (3)]; the VDC kernel's C, G, S, Wk, X
and two ``out`` buffers; the baselines' kp, kd, q_r, q̇_r; the outputs (a, ll, llbad, tau, wrench, sat, obs,
``res`` RS_*, ``cnt`` CN_*).
"""

from __future__ import annotations

import math

import numpy as np
from numba import carray, njit

from controllers.fast.kinematics import quat_from_mat9
from controllers.fast.laws import min_eig_pseudo_inertias
from controllers.fast.layout import CW, GW, S_IM, S_PHI, ST_BAD_ESTIMATE, SW, W_OFF, WW, XW
from controllers.fast.vdc import joint_step, task_step
from exo_gym.compiled.disturbance import disturbance_at
from exo_gym.compiled.human_wrench import human_wrench, orientation_error_into
from exo_gym.compiled.mujoco_capi import call_apply_ft, call_object_velocity, call_step, f64_ptr, i32_ptr

# P: int64 addresses and shapes (see env_step)
(P_M, P_D, P_F1, P_F2, P_FA, P_FV, P_QPOS, P_QVEL, P_QACC, P_CTRL, P_QFRC, P_XPOS, P_XMAT, P_WARN, P_TPOS, P_TQUAT,
 P_TTWIST, P_TACCEL, P_HPOS, P_HQUAT, P_HTWIST, P_DFREQ, P_DPHASE, P_DAMP, P_DTREM, P_C, P_G, P_S, P_WK, P_X, P_NV,
 P_NSITE, P_NWARN, P_ROWS_T, P_ROWS_H, P_M_SINES, P_ROWS_C, P_ROWS_S) = range(38)  # fmt: skip
PW = 38
# cfg: float64 configuration of the env
(CF_DT, CF_MAXV, CF_SITE, CF_BODY, CF_SKIP, CF_INTENT, CF_KH, CF_BH, CF_KW, CF_BW, CF_FMAX, CF_TMAX, CF_CTRL,
 CF_ALLOW, CF_ADAPTM, CF_WPOS, CF_WORI, CF_WCTRL, CF_SPOS, CF_SORI, CF_WARN0, CF_WARN1, CF_WARN2,
 CF_OBJ_SITE) = range(24)  # fmt: skip
CFW = 24
# low-level controller kinds
CTRL_NONE, CTRL_VDC, CTRL_PD, CTRL_CT = 0, 1, 2, 3
# cnt: int64 in/out counters
(CN_NSUB, CN_SATSUB, CN_STOP, CN_STATUS, CN_STBITS, CN_HASQR, CN_WB0, CN_WB1, CN_WB2, CN_WA0, CN_WA1, CN_WA2,
 CN_BADACT) = range(13)  # fmt: skip
CNW = 13
# stop codes (what ended the step early; 0: all substeps done)
STOP_OK, STOP_PRE_STATE, STOP_CONTROLLER, STOP_TORQUE, STOP_STATE2, STOP_WARNING, STOP_STATE1, STOP_BAD_ACTION = (
    0, 1, 2, 3, 4, 5, 6, 7)
# buf: the outputs, a (n), ll (n), llbad (n), tau (n), sat (n), wrench (6), res (RSW), obs (the rest)
# res: float64 results of a completed step
RS_REWARD, RS_RPOS, RS_RORI, RS_RCTRL, RS_POSERR, RS_ORIERR, RS_SUCCESS, RS_MINEIG = range(8)
RSW = 8


@njit(cache=True)
def _state_ok(qpos, qvel, qacc, maxv):
    """Twin of ``ExoArmEnv._state_failure() == ""``: finite qpos/qacc sums, max |q̇| finite and ≤ maxv."""
    total = 0.0
    for v in qpos:
        total += v
    tacc = 0.0
    for v in qacc:
        tacc += v
    total = total + tacc
    vmax = 0.0
    for i in range(qvel.shape[0]):
        a = abs(qvel[i])
        if i == 0 or a > vmax or a != a:
            vmax = a
            if a != a:
                break
    return math.isfinite(total) and math.isfinite(vmax) and vmax <= maxv


@njit(cache=True)
def env_step(P, cfg, limits, scale, action, out, outj, base, buf, cnt):
    """``cfg[CF_SKIP]`` substeps of the env; returns the stop code (also cnt[CN_STOP]).

    The long-lived arrays come as addresses in ``P`` (P_*: MjData views, tables, the kernel's arrays, their
    shapes; one int64 array to unbox instead of thirty arrays), ``base`` (4, n) holds the baselines' kp, kd,
    q_r, q̇_r, and ``buf`` the outputs (BF_*)."""
    n = limits.shape[0]
    nw, ns, nt, nh, m = P[P_NV], P[P_NSITE], P[P_ROWS_T], P[P_ROWS_H], P[P_M_SINES]
    qpos, qvel, qacc = carray(f64_ptr(P[P_QPOS]), (n,)), carray(f64_ptr(P[P_QVEL]), (n,)), \
        carray(f64_ptr(P[P_QACC]), (n,))  # fmt: skip
    ctrl, qfrc = carray(f64_ptr(P[P_CTRL]), (n,)), carray(f64_ptr(P[P_QFRC]), (nw,))
    site_xpos, site_xmat = carray(f64_ptr(P[P_XPOS]), (ns, 3)), carray(f64_ptr(P[P_XMAT]), (ns, 9))
    warn = carray(i32_ptr(P[P_WARN]), (P[P_NWARN],))
    tpos, tquat = carray(f64_ptr(P[P_TPOS]), (nt, 3)), carray(f64_ptr(P[P_TQUAT]), (nt, 4))
    ttwist, taccel = carray(f64_ptr(P[P_TTWIST]), (nt, 6)), carray(f64_ptr(P[P_TACCEL]), (nt, 6))
    hpos, hquat = carray(f64_ptr(P[P_HPOS]), (nh, 3)), carray(f64_ptr(P[P_HQUAT]), (nh, 4))
    htwist = carray(f64_ptr(P[P_HTWIST]), (nh, 6))
    dfreq, dphase = carray(f64_ptr(P[P_DFREQ]), (6, m)), carray(f64_ptr(P[P_DPHASE]), (6, m))
    damp, dtrem = carray(f64_ptr(P[P_DAMP]), (6,)), carray(f64_ptr(P[P_DTREM]), (6,))
    C, G = carray(f64_ptr(P[P_C]), (P[P_ROWS_C], CW)), carray(f64_ptr(P[P_G]), (GW,))
    S, Wk = carray(f64_ptr(P[P_S]), (P[P_ROWS_S], SW)), carray(f64_ptr(P[P_WK]), (P[P_ROWS_C], WW))
    X = carray(f64_ptr(P[P_X]), (XW,))
    return _env_step(P, qpos, qvel, qacc, ctrl, qfrc, site_xpos, site_xmat, warn, cfg, limits, scale, action,
                     tpos, tquat, ttwist, taccel, hpos, hquat, htwist, dfreq, dphase, damp, dtrem, C, G, S, Wk, X,
                     out, outj, base[0], base[1], base[2], base[3], buf[0:n], buf[n:2 * n], buf[2 * n:3 * n],
                     buf[3 * n:4 * n], buf[5 * n:5 * n + 6], buf[4 * n:5 * n], buf[5 * n + 6 + RSW:],
                     buf[5 * n + 6:5 * n + 6 + RSW], cnt)  # fmt: skip


@njit(cache=True)
def _env_step(addr, qpos, qvel, qacc, ctrl, qfrc, site_xpos, site_xmat, warn, cfg, limits, scale, action,
              tpos, tquat, ttwist, taccel, hpos, hquat, htwist, dfreq, dphase, damp, dtrem, C, G, S, Wk, X, out, outj,
              kp, kd, qr, qdr, a, ll, llbad, tau, wrench, sat, obs, res, cnt):  # fmt: skip
    n = limits.shape[0]
    m_addr, d_addr = addr[0], addr[1]
    fn_step1, fn_step2, fn_apply, fn_vel = addr[2], addr[3], addr[4], addr[5]
    for j in range(n):  # the action: finite, clipped to [-1, 1]
        if not math.isfinite(action[j]):
            cnt[CN_STOP] = STOP_BAD_ACTION
            return STOP_BAD_ACTION
        a[j] = min(max(action[j], -1.0), 1.0)
    at = np.empty(n)
    for j in range(n):
        at[j] = a[j] * scale[j]
    site, body = int(cfg[CF_SITE]), int(cfg[CF_BODY])
    kind = int(cfg[CF_CTRL])
    dt, maxv = cfg[CF_DT], cfg[CF_MAXV]
    intent = cfg[CF_INTENT] != 0.0
    allow = cfg[CF_ALLOW] != 0.0
    w0, w1, w2 = int(cfg[CF_WARN0]), int(cfg[CF_WARN1]), int(cfg[CF_WARN2])
    pos = np.empty(3)
    quat = np.empty(4)
    tqn = np.empty(4)
    vel6 = np.empty(6)
    tw = np.empty(6)
    force = np.empty(3)
    dist = np.empty(6)
    torque = np.empty(3)
    q = np.empty(n)
    qd = np.empty(n)
    llv = np.zeros(n)
    zero = np.zeros(n)
    qr_old = np.empty(n)
    qdd_cmd = np.empty(n)
    wanted = np.empty(n)
    total = np.empty(n)
    nsub = cnt[CN_NSUB]
    satsub = 0
    stop = STOP_OK
    stbits = 0
    for _ in range(int(cfg[CF_SKIP])):
        s = 0.0
        for v in qpos:
            s += v
        sv = 0.0
        for v in qvel:
            sv += v
        if not math.isfinite(s + sv):
            stop = STOP_PRE_STATE
            break
        for i in range(3):
            pos[i] = site_xpos[site, i]
        quat_from_mat9(site_xmat[site], quat)
        if kind != CTRL_NONE:
            for j in range(n):
                q[j] = qpos[j]
                qd[j] = qvel[j]
            tq = tquat[nsub]
            nq = math.sqrt(tq[0] * tq[0] + tq[1] * tq[1] + tq[2] * tq[2] + tq[3] * tq[3])
            for i in range(4):
                tqn[i] = tq[i] / nq
            if kind == CTRL_VDC:
                for j in range(n):
                    Wk[j, W_OFF] = at[j]
                st = task_step(q, qd, tpos[nsub], tqn, ttwist[nsub], taccel[nsub], C, G, S, Wk, X, out)
                if st < 0 or (st & ST_BAD_ESTIMATE and not allow):
                    cnt[CN_STATUS] = st
                    stop = STOP_CONTROLLER
                    break
                stbits |= st
                if allow:
                    broken = False
                    for i in range(n):
                        for c in range(10):
                            if not math.isfinite(S[i, S_PHI + c]):
                                broken = True
                        if cfg[CF_ADAPTM] != 0.0 and not (math.isfinite(S[i, S_IM]) and S[i, S_IM] > 0.0):
                            broken = True
                    if broken:
                        cnt[CN_STATUS] = st
                        stop = STOP_CONTROLLER
                        break
                for j in range(n):
                    llv[j] = out[j]
            else:  # the baselines: the CLIK reference integrated on the reference, then PD + gravity or CT
                if cnt[CN_HASQR] == 0:
                    for j in range(n):
                        qr[j] = q[j]
                    cnt[CN_HASQR] = 1
                for j in range(n):
                    Wk[j, W_OFF] = 0.0
                st = task_step(qr, qdr, tpos[nsub], tqn, ttwist[nsub], taccel[nsub], C, G, S, Wk, X, out)
                if st < 0:
                    cnt[CN_STATUS] = st
                    stop = STOP_CONTROLLER
                    break
                for j in range(n):
                    qr_old[j] = qr[j]
                    qdr[j] = out[n + j]
                for j in range(n):
                    qr[j] = qr[j] + dt * qdr[j]
                if kind == CTRL_PD:
                    st = joint_step(q, zero, zero, zero, C, G, S, Wk, X, outj)
                else:
                    for j in range(n):
                        qdd_cmd[j] = out[2 * n + j] + kd[j] * (qdr[j] - qd[j]) + kp[j] * (qr_old[j] - q[j])
                    st = joint_step(q, qd, qd, qdd_cmd, C, G, S, Wk, X, outj)
                if st < 0:
                    cnt[CN_STATUS] = st
                    stop = STOP_CONTROLLER
                    break
                if kind == CTRL_PD:
                    for j in range(n):
                        llv[j] = outj[j] + kp[j] * (qr_old[j] - q[j]) + kd[j] * (qdr[j] - qd[j])
                else:
                    for j in range(n):
                        llv[j] = outj[j]
            finite = True
            for j in range(n):
                if not math.isfinite(llv[j]):
                    finite = False
            if not finite:
                for j in range(n):
                    llbad[j] = llv[j]
                stop = STOP_TORQUE
                break
        any_sat = False
        for j in range(n):
            wanted[j] = llv[j] + at[j]
            total[j] = min(max(wanted[j], -limits[j]), limits[j])
            sj = total[j] != wanted[j]
            sat[j] = 1.0 if sj else 0.0
            any_sat = any_sat or sj
            ctrl[j] = total[j]
        if any_sat:
            satsub += 1
        for j in range(qfrc.shape[0]):
            qfrc[j] = 0.0
        if intent:
            call_object_velocity(fn_vel, m_addr, d_addr, int(cfg[CF_OBJ_SITE]), site, vel6.ctypes.data, 0)
            for i in range(3):
                tw[i] = vel6[3 + i]
                tw[3 + i] = vel6[i]
            disturbance_at(nsub * dt, dfreq, dphase, damp, dtrem[0], dtrem[1], dtrem[2], dtrem[3:6], dist)
            human_wrench(cfg[CF_KH], cfg[CF_BH], cfg[CF_KW], cfg[CF_BW], cfg[CF_FMAX], cfg[CF_TMAX], hpos[nsub],
                         hquat[nsub], htwist[nsub], dist, pos, quat, tw, wrench)  # fmt: skip
            for i in range(3):
                force[i] = wrench[i]
                torque[i] = wrench[3 + i]
            call_apply_ft(fn_apply, m_addr, d_addr, force.ctypes.data, torque.ctypes.data, pos.ctypes.data, body,
                          qfrc.ctypes.data)  # fmt: skip
        else:
            for i in range(6):
                wrench[i] = 0.0
        for j in range(n):
            ll[j] = llv[j]
            tau[j] = total[j]
        b0, b1, b2 = warn[w0], warn[w1], warn[w2]
        call_step(fn_step2, m_addr, d_addr)
        nsub += 1
        if not _state_ok(qpos, qvel, qacc, maxv):
            stop = STOP_STATE2
            break
        call_step(fn_step1, m_addr, d_addr)
        if warn[w0] != b0 or warn[w1] != b1 or warn[w2] != b2:
            cnt[CN_WB0], cnt[CN_WB1], cnt[CN_WB2] = b0, b1, b2
            cnt[CN_WA0], cnt[CN_WA1], cnt[CN_WA2] = warn[w0], warn[w1], warn[w2]
            stop = STOP_WARNING
            break
        if not _state_ok(qpos, qvel, qacc, maxv):
            stop = STOP_STATE1
            break
    cnt[CN_NSUB] = nsub
    cnt[CN_SATSUB] = satsub
    cnt[CN_STOP] = stop
    cnt[CN_STBITS] = stbits
    if stop != STOP_OK:
        return stop
    # --- the observation and the reward terms of the state after the step (ExoArmEnv._get_obs, _reward) ---
    for i in range(3):
        pos[i] = site_xpos[site, i]
    quat_from_mat9(site_xmat[site], quat)
    k = 0
    for j in range(n):
        obs[k] = qpos[j]
        k += 1
    for j in range(n):
        obs[k] = qvel[j]
        k += 1
    tp, tq = tpos[nsub], tquat[nsub]
    for i in range(3):
        obs[k + i] = tp[i]
    for i in range(4):
        obs[k + 3 + i] = tq[i]
    for i in range(6):
        obs[k + 7 + i] = ttwist[nsub, i]
        obs[k + 13 + i] = taccel[nsub, i]
    ep = k + 19
    for i in range(3):
        obs[ep + i] = tp[i] - pos[i]
    orientation_error_into(tq, quat, obs, ep + 3)
    pos_err = math.sqrt(obs[ep] * obs[ep] + obs[ep + 1] * obs[ep + 1] + obs[ep + 2] * obs[ep + 2])
    eo = math.sqrt(obs[ep + 3] * obs[ep + 3] + obs[ep + 4] * obs[ep + 4] + obs[ep + 5] * obs[ep + 5])
    ori_err = 2.0 * math.asin(min(1.0, eo))
    aa = 0.0
    for j in range(n):
        aa += a[j] * a[j]
    rp = -cfg[CF_WPOS] * pos_err
    ro = -cfg[CF_WORI] * eo
    rc = -cfg[CF_WCTRL] * aa
    res[RS_REWARD] = rp + ro + rc
    res[RS_RPOS], res[RS_RORI], res[RS_RCTRL] = rp, ro, rc
    res[RS_POSERR], res[RS_ORIERR] = pos_err, ori_err
    res[RS_SUCCESS] = 1.0 if (pos_err < cfg[CF_SPOS] and ori_err < cfg[CF_SORI]) else 0.0
    if kind == CTRL_VDC:
        phi = np.empty((n, 10))
        for i in range(n):
            for c in range(10):
                phi[i, c] = S[i, S_PHI + c]
        eig = min_eig_pseudo_inertias(phi)
        lam = eig[0]
        for i in range(n):
            if eig[i] != eig[i]:
                lam = eig[i]
                break
            if eig[i] < lam:
                lam = eig[i]
        res[RS_MINEIG] = lam
    return STOP_OK
