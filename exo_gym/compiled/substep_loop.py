"""One whole env step of ExoArm-v0 / ExoArmResidual-v0 compiled: ``frame_skip`` physics substeps of (low-level
controller, torque clip, person's wrench, ``mj_step2`` + ``mj_step1``, divergence checks) without a return to
Python, then the base observation of the state after the step. The reward is not here: both paths compute it from
the observation with ``exo_gym.reward`` (one declaration of every term).

Each piece is the numba twin of one Python piece, in the same operation order, so both paths give the same numbers
(tests/test_loop_pieces.py piece by piece, tests/test_compiled_loop.py whole episodes):

| numba piece          | Python counterpart                                                       |
|----------------------|--------------------------------------------------------------------------|
| ``controller_torque``| ``ExoArmEnv._low_level_torque`` (``ControllerAdapter`` on the fast kernel) |
| ``clip_torque``      | the torque clip of ``ExoArmEnv._substep``                                |
| ``person_wrench``    | ``exo_gym.human.Human.wrench`` + ``mj_applyFT`` in ``PayloadWearer.substep`` |
| ``state_ok``         | ``exo_gym.stepping.state_failure(...) == ""``                           |
| ``observation_into`` | ``ExoArmEnv._obs_from``                                                  |
| ``strapped_person``  | ``CoupledWearer.substep`` (``StrappedWearer.active_torque``, ``couple``)   |

Where the Python path would format a failure message or raise, the loop stops *at that substep* with a stop code
and leaves the state as the Python path would have it; the env side builds the same message from that state
(``exo_gym.compiled.fast_path``). The arrays that cross are laid out in ``exo_gym.compiled.loop_layout``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import carray, njit

from controllers.fast.kinematics import quat_from_mat9
from controllers.fast.laws import min_eig_pseudo_inertias
from controllers.fast.layout import (
    CW,
    GW,
    OUT_QD_R,
    OUT_QDD_R,
    OUT_TAU,
    S_MOTOR_INERTIA,
    S_PHI,
    ST_BAD_ESTIMATE,
    SW,
    W_TORQUE_OFFSET,
    WW,
    XW,
    at,
)
from controllers.fast.vdc import joint_step, task_step
from exo_gym.compiled.coupling import coupling_wrenches_from_state
from exo_gym.compiled.disturbance import disturbance_with
from exo_gym.compiled.drive_kernels import drive_step, encoder_read
from exo_gym.compiled.human_wrench import human_wrench, orientation_error_into
from exo_gym.compiled.loop_layout import (
    CN_HASQR,
    CN_INTSUB,
    CN_NSUB,
    CN_SATSUB,
    CN_STATUS,
    CN_STBITS,
    CN_STOP,
    CN_WA0,
    CN_WB0,
    CTRL_NONE,
    CTRL_PD,
    CTRL_VDC,
    I_ADAPT_MOTORS,
    I_ALLOW,
    I_BODY,
    I_BUF_ACTION,
    I_BUF_BAD_TORQUE,
    I_BUF_HUMAN_WRENCH,
    I_BUF_INTERACTION,
    I_BUF_INTERACTION_PEAK,
    I_BUF_INTERACTION_SQ,
    I_BUF_LOW_LEVEL_TORQUE,
    I_BUF_OBS,
    I_BUF_RESULTS,
    I_BUF_SATURATED,
    I_BUF_TORQUE,
    I_CTRL,
    I_FRICTION_FF,
    I_HANDLE_COUPLING,
    I_HARDWARE,
    I_INTENT,
    I_NCOUPLING,
    I_OBJ_SITE,
    I_OBS_POSE_ERROR,
    I_OBS_QPOS,
    I_OBS_QVEL,
    I_OBS_SIZE,
    I_OBS_TACCEL,
    I_OBS_TPOS,
    I_OBS_TQUAT,
    I_OBS_TTWIST,
    I_SITE,
    I_SKIP,
    I_WARN0,
    I_WARN1,
    I_WARN2,
    I_WEARER,
    P_BODY_ROOTID,
    P_C,
    P_CTRL,
    P_CVEL,
    P_DAMP,
    P_DATA,
    P_DFIFO,
    P_DFIFO_ROWS,
    P_DFREQ,
    P_DHEAD,
    P_DHW,
    P_DPHASE,
    P_DROTOR,
    P_DSTATE,
    P_DTREM,
    P_ENC,
    P_ENC_NOISE,
    P_FN_APPLY_FT,
    P_FN_OBJECT_VELOCITY,
    P_FN_STEP1,
    P_FN_STEP2,
    P_FRICTION,
    P_FRICTION_FF,
    P_G,
    P_HPOS,
    P_HQUAT,
    P_HTWIST,
    P_M_SINES,
    P_MODEL,
    P_NBODY,
    P_NQ,
    P_NSITE,
    P_NU,
    P_NV,
    P_NWARN,
    P_QACC,
    P_QFRC,
    P_QPOS,
    P_QVEL,
    P_ROWS_C,
    P_ROWS_H,
    P_ROWS_S,
    P_ROWS_T,
    P_S,
    P_SITE_BODYID,
    P_SUBTREE_COM,
    P_TACCEL,
    P_TPOS,
    P_TQUAT,
    P_TTWIST,
    P_WARN,
    P_WK,
    P_X,
    P_XMAT,
    P_XPOS,
    R_BACKLASH,
    R_BH,
    R_BW,
    R_DRIVE_A,
    R_DT,
    R_ENC_ALPHA,
    R_ENC_RES,
    R_FMAX,
    R_KH,
    R_KW,
    R_MAXV,
    R_SPASTIC,
    R_TMAX,
    RS_ENERGY,
    RS_MINEIG,
    RSW,
    STOP_BAD_ACTION,
    STOP_CONTROLLER,
    STOP_OK,
    STOP_PRE_STATE,
    STOP_STATE1,
    STOP_STATE2,
    STOP_TORQUE,
    STOP_WARNING,
    WEARER_STRAPPED,
)
from exo_gym.compiled.motor import motor_torque_into
from exo_gym.compiled.mujoco_capi import call_apply_ft, call_object_velocity, call_step, f64_ptr, i32_ptr, i64_ptr


@njit(cache=True)
def state_ok(qpos, qvel, qacc, maxv):
    """Twin of ``exo_gym.stepping.state_failure(...) == ""``: finite qpos/qacc sums, max |q̇| finite and ≤ maxv."""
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
def controller_torque(
    kind, allow, adapt_motors, dt, q, qd, at_, tp, tq, ttw, tacc, C, G, S, Wk, X, out, outj, kp, kd, qr, qdr, cnt, llv
):
    """The low-level torque of one substep into ``llv`` (twin of ``ExoArmEnv._low_level_torque`` with a
    ``ControllerAdapter`` on the fast kernel): VDC with the action torque ``at_`` as its torque offset, or the
    baselines (the CLIK reference integrated on the reference, then PD + gravity or computed torque). Returns
    STOP_OK, STOP_CONTROLLER (the kernel's status in ``cnt[CN_STATUS]``) or STOP_TORQUE (a non-finite torque)."""
    n = q.shape[0]
    return controller_torque_with(
        kind,
        allow,
        adapt_motors,
        dt,
        q,
        qd,
        at_,
        tp,
        tq,
        ttw,
        tacc,
        C,
        G,
        S,
        Wk,
        X,
        out,
        outj,
        kp,
        kd,
        qr,
        qdr,
        cnt,
        llv,
        np.empty(4),
        np.empty((3, n)),
    )


@njit(cache=True)
def controller_torque_with(
    kind,
    allow,
    adapt_motors,
    dt,
    q,
    qd,
    at_,
    tp,
    tq,
    ttw,
    tacc,
    C,
    G,
    S,
    Wk,
    X,
    out,
    outj,
    kp,
    kd,
    qr,
    qdr,
    cnt,
    llv,
    tqn,
    jt,
):
    """``controller_torque`` on the caller's scratch (``tqn`` (4,), ``jt`` (3, n)), allocated once per env step
    instead of at every substep."""
    n = q.shape[0]
    nq = math.sqrt(tq[0] * tq[0] + tq[1] * tq[1] + tq[2] * tq[2] + tq[3] * tq[3])
    for i in range(4):
        tqn[i] = tq[i] / nq
    if kind == CTRL_VDC:
        for j in range(n):
            Wk[j, W_TORQUE_OFFSET] = at_[j]
        st = task_step(q, qd, tp, tqn, ttw, tacc, C, G, S, Wk, X, out)
        if st < 0 or (st & ST_BAD_ESTIMATE and not allow):
            cnt[CN_STATUS] = st
            return STOP_CONTROLLER
        cnt[CN_STBITS] |= st
        if allow:  # the adapter's failure(): every estimate finite, the motor inertias positive
            for i in range(n):
                broken = False
                for c in range(10):
                    if not math.isfinite(S[i, S_PHI + c]):
                        broken = True
                if adapt_motors and not (math.isfinite(S[i, S_MOTOR_INERTIA]) and S[i, S_MOTOR_INERTIA] > 0.0):
                    broken = True
                if broken:
                    cnt[CN_STATUS] = st
                    return STOP_CONTROLLER
        for j in range(n):
            llv[j] = out[at(OUT_TAU, n) + j]
    else:
        if cnt[CN_HASQR] == 0:
            for j in range(n):
                qr[j] = q[j]
            cnt[CN_HASQR] = 1
        for j in range(n):
            Wk[j, W_TORQUE_OFFSET] = 0.0
        st = task_step(qr, qdr, tp, tqn, ttw, tacc, C, G, S, Wk, X, out)
        if st < 0:
            cnt[CN_STATUS] = st
            return STOP_CONTROLLER
        qr_old = jt[0]
        for j in range(n):
            qr_old[j] = qr[j]
            qdr[j] = out[at(OUT_QD_R, n) + j]
        for j in range(n):
            qr[j] = qr[j] + dt * qdr[j]
        zero = jt[1]
        for j in range(n):
            zero[j] = 0.0
        if kind == CTRL_PD:
            st = joint_step(q, zero, zero, zero, C, G, S, Wk, X, outj)
        else:
            qdd_cmd = jt[2]
            for j in range(n):
                qdd_cmd[j] = out[at(OUT_QDD_R, n) + j] + kd[j] * (qdr[j] - qd[j]) + kp[j] * (qr_old[j] - q[j])
            st = joint_step(q, qd, qd, qdd_cmd, C, G, S, Wk, X, outj)
        if st < 0:
            cnt[CN_STATUS] = st
            return STOP_CONTROLLER
        if kind == CTRL_PD:
            for j in range(n):
                llv[j] = outj[at(OUT_TAU, n) + j] + kp[j] * (qr_old[j] - q[j]) + kd[j] * (qdr[j] - qd[j])
        else:
            for j in range(n):
                llv[j] = outj[at(OUT_TAU, n) + j]
    for j in range(n):
        if not math.isfinite(llv[j]):
            return STOP_TORQUE
    return STOP_OK


@njit(cache=True)
def friction_feed_forward(out, fft, llv):
    """``controllers.friction.FrictionCompensated``'s step after its controller's: the feed-forward of the
    identified friction at this step's required velocity, τ_f = F_c tanh(q̇_r/ε) + F_v q̇_r (``FrictionModel.
    torque``), into ``fft[:, 3]`` and added to the torque ``llv``; STOP_TORQUE if it is not finite."""
    n = llv.shape[0]
    for j in range(n):
        qdr = out[at(OUT_QD_R, n) + j]
        ff = fft[j, 0] * math.tanh(qdr / fft[j, 2]) + fft[j, 1] * qdr
        fft[j, 3] = ff
        llv[j] += ff
        if not math.isfinite(llv[j]):
            return STOP_TORQUE
    return STOP_OK


@njit(cache=True)
def clip_torque(llv, at_, limits, total, sat):
    """total = clip(llv + at_, −limits, limits), sat[j] = 1.0 where clipped; returns whether any joint was."""
    any_sat = False
    for j in range(llv.shape[0]):
        wanted = llv[j] + at_[j]
        total[j] = min(max(wanted, -limits[j]), limits[j])
        sj = total[j] != wanted
        sat[j] = 1.0 if sj else 0.0
        any_sat = any_sat or sj
    return any_sat


#: Scratch floats of one ``person_wrench_with``: the site velocity, the twist, the disturbance, the force, the
#: moment and the disturbance's partial sums.
PERSON_SCRATCH = 32


@njit(cache=True)
def person_wrench(
    fn_vel,
    fn_apply,
    m_addr,
    d_addr,
    obj_site,
    site,
    body,
    t,
    rset,
    hpos,
    hquat,
    htwist,
    dfreq,
    dphase,
    damp,
    dtrem,
    pos,
    quat,
    qfrc,
    wrench,
):
    """The person's wrench at the handle at time t (twin of ``Human.wrench``), added to ``qfrc`` with
    ``mj_applyFT`` at the handle point."""
    person_wrench_with(
        fn_vel,
        fn_apply,
        m_addr,
        d_addr,
        obj_site,
        site,
        body,
        t,
        rset,
        hpos,
        hquat,
        htwist,
        dfreq,
        dphase,
        damp,
        dtrem,
        pos,
        quat,
        qfrc,
        wrench,
        np.empty(PERSON_SCRATCH),
    )


@njit(cache=True)
def person_wrench_with(
    fn_vel,
    fn_apply,
    m_addr,
    d_addr,
    obj_site,
    site,
    body,
    t,
    rset,
    hpos,
    hquat,
    htwist,
    dfreq,
    dphase,
    damp,
    dtrem,
    pos,
    quat,
    qfrc,
    wrench,
    tmp,
):
    """``person_wrench`` on the caller's scratch ``tmp`` (``PERSON_SCRATCH`` floats), allocated once per env step
    instead of at every substep."""
    vel6 = tmp[0:6]
    call_object_velocity(fn_vel, m_addr, d_addr, obj_site, site, vel6.ctypes.data, 0)
    tw = tmp[6:12]
    for i in range(3):
        tw[i] = vel6[3 + i]
        tw[3 + i] = vel6[i]
    dist = tmp[12:18]
    disturbance_with(t, dfreq, dphase, damp, dtrem[0], dtrem[1], dtrem[2], dtrem[3:6], dist, tmp[24:32])
    human_wrench(
        rset[R_KH],
        rset[R_BH],
        rset[R_KW],
        rset[R_BW],
        rset[R_FMAX],
        rset[R_TMAX],
        hpos,
        hquat,
        htwist,
        dist,
        pos,
        quat,
        tw,
        wrench,
    )
    force = tmp[18:21]
    torque = tmp[21:24]
    for i in range(3):
        force[i] = wrench[i]
        torque[i] = wrench[3 + i]
    call_apply_ft(
        fn_apply, m_addr, d_addr, force.ctypes.data, torque.ctypes.data, pos.ctypes.data, body, qfrc.ctypes.data
    )


@njit(cache=True)
def observation_into(iset, qpos, qvel, tp, tq, ttw, tacc, pos, quat, obs):
    """Twin of ``ExoArmEnv._obs_from``: the base observation (offsets of ``ObservationLayout`` in ``iset``)."""
    n = qpos.shape[0]
    for j in range(n):
        obs[iset[I_OBS_QPOS] + j] = qpos[j]
        obs[iset[I_OBS_QVEL] + j] = qvel[j]
    for i in range(3):
        obs[iset[I_OBS_TPOS] + i] = tp[i]
    for i in range(4):
        obs[iset[I_OBS_TQUAT] + i] = tq[i]
    for i in range(6):
        obs[iset[I_OBS_TTWIST] + i] = ttw[i]
        obs[iset[I_OBS_TACCEL] + i] = tacc[i]
    e = iset[I_OBS_POSE_ERROR]
    for i in range(3):
        obs[e + i] = tp[i] - pos[i]
    orientation_error_into(tq, quat, obs, e + 3)


@njit(cache=True)
def min_eig_of_estimates(S, n):
    """λ_min over the links of the kernel's φ̂ (NaN if any is not finite), as ``VDCController.min_eig_L``."""
    phi = np.empty((n, 10))
    for i in range(n):
        for c in range(10):
            phi[i, c] = S[i, S_PHI + c]
    eig = min_eig_pseudo_inertias(phi)
    lam = eig[0]
    for i in range(n):
        if eig[i] != eig[i]:
            return eig[i]
        if eig[i] < lam:
            lam = eig[i]
    return lam


#: Scratch floats of one ``strapped_person``: the person's seven torques, a force, a moment and a point.
STRAPPED_SCRATCH = 16


@njit(cache=True)
def strapped_person(
    fn_apply,
    m_addr,
    d_addr,
    n,
    nsub,
    qpos,
    qvel,
    ctrl,
    qfrc,
    htab,
    hpar,
    vth,
    cvel,
    subtree_com,
    body_rootid,
    site_bodyid,
    site_xpos,
    site_xmat,
    cids,
    cK,
    cD,
    prest,
    Rrest,
    twists,
    w,
    inter,
    inter_sq,
    inter_peak,
    tmp,
):
    """The strapped wearer's part of one substep (twin of ``CoupledWearer.substep``): the person's active
    torques (``motor_torque_into`` at their table row ``htab[nsub]`` = [q_int, q̇_int, disturbance], clipped to
    their strength) into their actuators n…n+6, then every coupling's wrench w (from the current kinematics and
    velocities) applied to the exo (+w) and to the person (−w) at the exo site point; w into ``inter`` and w² added
    to ``inter_sq``. ``tmp``: ``STRAPPED_SCRATCH`` floats of scratch, allocated once per env step."""
    h = htab[nsub]
    tau = tmp[0:7]
    q_h, qd_h = qpos[n : n + 7], qvel[n : n + 7]
    motor_torque_into(hpar[0], hpar[1], h[0:7], h[7:14], q_h, qd_h, h[14:21], hpar[4], hpar[3], vth, tau)
    for j in range(7):
        ctrl[n + j] = min(max(tau[j], -hpar[2, j]), hpar[2, j])
    coupling_wrenches_from_state(
        cvel,
        subtree_com,
        body_rootid,
        site_bodyid,
        site_xpos,
        site_xmat,
        cids[:, 0],
        cids[:, 1],
        cK,
        cD,
        prest,
        Rrest,
        twists,
        w,
    )
    force = tmp[7:10]
    torque = tmp[10:13]
    point = tmp[13:16]
    for c in range(cids.shape[0]):
        for i in range(3):
            point[i] = site_xpos[cids[c, 0], i]
            force[i] = w[c, i]
            torque[i] = w[c, 3 + i]
        call_apply_ft(
            fn_apply,
            m_addr,
            d_addr,
            force.ctypes.data,
            torque.ctypes.data,
            point.ctypes.data,
            cids[c, 2],
            qfrc.ctypes.data,
        )
        for i in range(3):
            force[i] = -w[c, i]
            torque[i] = -w[c, 3 + i]
        call_apply_ft(
            fn_apply,
            m_addr,
            d_addr,
            force.ctypes.data,
            torque.ctypes.data,
            point.ctypes.data,
            cids[c, 3],
            qfrc.ctypes.data,
        )
        for i in range(6):
            inter[c, i] = w[c, i]
            inter_sq[c, i] = inter_sq[c, i] + w[c, i] * w[c, i]
        fm = math.sqrt(w[c, 0] * w[c, 0] + w[c, 1] * w[c, 1] + w[c, 2] * w[c, 2])
        if fm > inter_peak[c]:
            inter_peak[c] = fm


@njit(cache=True)
def env_step(
    P,
    iset,
    rset,
    limits,
    scale,
    action,
    out,
    outj,
    base,
    buf,
    cnt,
    htab,
    hpar,
    cids,
    cK,
    cD,
):
    """``iset[I_SKIP]`` substeps of the env; returns the stop code (also ``cnt[CN_STOP]``).

    The long-lived arrays come as addresses in ``P`` (``ADDRESSES``: MjData views, tables, the kernel's arrays,
    their shapes; one int64 array to unbox instead of thirty arrays), ``base`` (4, n) holds the baselines' kp, kd,
    q_r, q̇_r; ``buf`` is the substep record buffer (``buffer_layout``, its fields' offsets in ``iset``). The
    strapped wearer's arrays: ``htab`` (rows, 21) [q_int, q̇_int, disturbance] per substep, ``hpar`` (5, 7) [K, B,
    strength, spastic gain, passive compensation], ``cids`` (nc, 4) int64 [exo site, person's site, exo body,
    person's body], ``cK``, ``cD`` (nc, 6); the buffer's outputs ``interaction``, ``interaction_sq`` (nc, 6),
    ``interaction_peak`` (nc,). The v2 hardware (``iset[I_HARDWARE]``; ``exo_gym.drives``' arrays, stepped in
    place, by address in ``P``): with it the controllers and the observation read the encoders, and the joints get
    what the drives apply (``qfrc_applied``; ``ctrl`` is 0)."""
    n = limits.shape[0]
    a = buf[iset[I_BUF_ACTION] : iset[I_BUF_ACTION] + n]
    ll = buf[iset[I_BUF_LOW_LEVEL_TORQUE] : iset[I_BUF_LOW_LEVEL_TORQUE] + n]
    llbad = buf[iset[I_BUF_BAD_TORQUE] : iset[I_BUF_BAD_TORQUE] + n]
    tau = buf[iset[I_BUF_TORQUE] : iset[I_BUF_TORQUE] + n]
    sat = buf[iset[I_BUF_SATURATED] : iset[I_BUF_SATURATED] + n]
    wrench = buf[iset[I_BUF_HUMAN_WRENCH] : iset[I_BUF_HUMAN_WRENCH] + 6]
    res = buf[iset[I_BUF_RESULTS] : iset[I_BUF_RESULTS] + RSW]
    obs = buf[iset[I_BUF_OBS] : iset[I_BUF_OBS] + iset[I_OBS_SIZE]]
    rows = max(iset[I_NCOUPLING], 1)
    inter = buf[iset[I_BUF_INTERACTION] : iset[I_BUF_INTERACTION] + 6 * rows].reshape((rows, 6))
    inter_sq = buf[iset[I_BUF_INTERACTION_SQ] : iset[I_BUF_INTERACTION_SQ] + 6 * rows].reshape((rows, 6))
    inter_peak = buf[iset[I_BUF_INTERACTION_PEAK] : iset[I_BUF_INTERACTION_PEAK] + rows]
    nw, ns, nt, nh, m = P[P_NV], P[P_NSITE], P[P_ROWS_T], P[P_ROWS_H], P[P_M_SINES]
    nq, nbody = P[P_NQ], P[P_NBODY]
    qpos_all = carray(f64_ptr(P[P_QPOS]), (nq,))
    qvel_all = carray(f64_ptr(P[P_QVEL]), (nq,))
    qacc = carray(f64_ptr(P[P_QACC]), (nq,))
    qpos, qvel = qpos_all[:n], qvel_all[:n]
    ctrl, qfrc = carray(f64_ptr(P[P_CTRL]), (P[P_NU],)), carray(f64_ptr(P[P_QFRC]), (nw,))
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
    m_addr, d_addr = P[P_MODEL], P[P_DATA]
    strapped = iset[I_WEARER] == WEARER_STRAPPED
    nc = iset[I_NCOUPLING]
    if strapped:
        cvel, subtree_com = carray(f64_ptr(P[P_CVEL]), (nbody, 6)), carray(f64_ptr(P[P_SUBTREE_COM]), (nbody, 3))
        body_rootid = carray(i32_ptr(P[P_BODY_ROOTID]), (nbody,))
        site_bodyid = carray(i32_ptr(P[P_SITE_BODYID]), (ns,))
    else:
        cvel, subtree_com = np.zeros((1, 6)), np.zeros((1, 3))
        body_rootid, site_bodyid = np.zeros(1, dtype=np.int32), np.zeros(1, dtype=np.int32)
    prest = np.zeros((max(nc, 1), 3))
    Rrest = np.zeros((max(nc, 1), 9))
    for c in range(nc):
        Rrest[c, 0] = Rrest[c, 4] = Rrest[c, 8] = 1.0
    twists = np.empty((max(nc, 1), 2, 6))
    wc = np.empty((max(nc, 1), 6))
    for c in range(nc):
        inter_peak[c] = 0.0
        for i in range(6):
            inter_sq[c, i] = 0.0
    cnt[CN_INTSUB] = 0
    for j in range(n):  # the action: finite, clipped to [-1, 1]
        if not math.isfinite(action[j]):
            cnt[CN_STOP] = STOP_BAD_ACTION
            return STOP_BAD_ACTION
        a[j] = min(max(action[j], -1.0), 1.0)
    at_ = np.empty(n)
    for j in range(n):
        at_[j] = a[j] * scale[j]
    site, body, kind = iset[I_SITE], iset[I_BODY], iset[I_CTRL]
    dt, maxv = rset[R_DT], rset[R_MAXV]
    w0, w1, w2 = iset[I_WARN0], iset[I_WARN1], iset[I_WARN2]
    pos = np.empty(3)
    quat = np.empty(4)
    q = np.empty(n)
    qd = np.empty(n)
    llv = np.zeros(n)
    total = np.empty(n)
    hw = iset[I_HARDWARE] != 0  # the ideal exo's placeholders are bound too (CompiledStepper), never read
    dhw, dstate = carray(f64_ptr(P[P_DHW]), (n, 6)), carray(f64_ptr(P[P_DSTATE]), (n, 4))
    dfifo, dhead = carray(f64_ptr(P[P_DFIFO]), (P[P_DFIFO_ROWS], n)), carray(i64_ptr(P[P_DHEAD]), (1,))
    dJ, friction = carray(f64_ptr(P[P_DROTOR]), (n,)), carray(f64_ptr(P[P_FRICTION]), (n,))
    enc, noise = carray(f64_ptr(P[P_ENC]), (2, n)), carray(f64_ptr(P[P_ENC_NOISE]), (iset[I_SKIP], n))
    tau_m, theta_m, omega_m, applied = dstate[:, 0], dstate[:, 1], dstate[:, 2], dstate[:, 3]
    tau_in = np.empty(n)
    fc = iset[I_FRICTION_FF] != 0  # FrictionCompensated: its table [F_c, F_v, ε, last feed-forward], in place
    fft = carray(f64_ptr(P[P_FRICTION_FF]), (n, 4))
    at_ff = np.empty(n) if fc else at_  # the controller's torque offset: the action and the last feed-forward
    tqn, jt = np.empty(4), np.empty((3, n))  # the substeps' scratch, allocated once per step
    person_tmp, strapped_tmp = np.empty(PERSON_SCRATCH), np.empty(STRAPPED_SCRATCH)
    nsub = cnt[CN_NSUB]
    satsub = 0
    res[RS_ENERGY] = 0.0
    stop = STOP_OK
    cnt[CN_STBITS] = 0
    for k in range(iset[I_SKIP]):
        s = 0.0
        for v in qpos_all:
            s += v
        sv = 0.0
        for v in qvel_all:
            sv += v
        if not math.isfinite(s + sv):
            stop = STOP_PRE_STATE
            break
        for i in range(3):
            pos[i] = site_xpos[site, i]
        quat_from_mat9(site_xmat[site], quat)
        if hw:  # one reading per control period, before the controller runs (the Python path's BuiltExo.read)
            encoder_read(qpos, rset[R_ENC_RES], rset[R_ENC_ALPHA], dt, noise[k], enc[0], enc[1])
        if kind != CTRL_NONE:
            for j in range(n):
                q[j] = enc[0, j] if hw else qpos[j]
                qd[j] = enc[1, j] if hw else qvel[j]
            if fc:
                for j in range(n):
                    at_ff[j] = at_[j] + fft[j, 3]
            stop = controller_torque_with(
                kind,
                iset[I_ALLOW] != 0,
                iset[I_ADAPT_MOTORS] != 0,
                dt,
                q,
                qd,
                at_ff,
                tpos[nsub],
                tquat[nsub],
                ttwist[nsub],
                taccel[nsub],
                C,
                G,
                S,
                Wk,
                X,
                out,
                outj,
                base[0],
                base[1],
                base[2],
                base[3],
                cnt,
                llv,
                tqn,
                jt,
            )
            if fc and stop == STOP_OK:
                stop = friction_feed_forward(out, fft, llv)
            if stop == STOP_TORQUE:
                for j in range(n):
                    llbad[j] = llv[j]
            if stop != STOP_OK:
                break
        if clip_torque(llv, at_, limits, total, sat):
            satsub += 1
        for j in range(qfrc.shape[0]):
            qfrc[j] = 0.0
        power = 0.0
        if hw:  # the command goes through the drives; what they apply acts on the joints
            drive_step(total, qpos, qvel, dt, rset[R_DRIVE_A], rset[R_BACKLASH], limits, dhw, dfifo, dhead, tau_in,
                       tau_m, dJ, theta_m, omega_m, friction, applied)  # fmt: skip
            for j in range(n):
                ctrl[j] = 0.0
                qfrc[j] = applied[j]
                power += applied[j] * qvel[j]
        else:
            for j in range(n):
                ctrl[j] = total[j]
                power += total[j] * qvel[j]
        res[RS_ENERGY] += abs(power) * dt
        if strapped:
            strapped_person(
                P[P_FN_APPLY_FT],
                m_addr,
                d_addr,
                n,
                nsub,
                qpos_all,
                qvel_all,
                ctrl,
                qfrc,
                htab,
                hpar,
                rset[R_SPASTIC],
                cvel,
                subtree_com,
                body_rootid,
                site_bodyid,
                site_xpos,
                site_xmat,
                cids,
                cK,
                cD,
                prest,
                Rrest,
                twists,
                wc,
                inter,
                inter_sq,
                inter_peak,
                strapped_tmp,
            )
            cnt[CN_INTSUB] += 1
            h = iset[I_HANDLE_COUPLING]
            for i in range(6):
                wrench[i] = wc[h, i]
        elif iset[I_INTENT] != 0:
            person_wrench_with(
                P[P_FN_OBJECT_VELOCITY],
                P[P_FN_APPLY_FT],
                m_addr,
                d_addr,
                iset[I_OBJ_SITE],
                site,
                body,
                nsub * dt,
                rset,
                hpos[nsub],
                hquat[nsub],
                htwist[nsub],
                dfreq,
                dphase,
                damp,
                dtrem,
                pos,
                quat,
                qfrc,
                wrench,
                person_tmp,
            )
        else:
            for i in range(6):
                wrench[i] = 0.0
        for j in range(n):
            ll[j] = llv[j]
            tau[j] = total[j]
        b0, b1, b2 = warn[w0], warn[w1], warn[w2]
        call_step(P[P_FN_STEP2], m_addr, d_addr)
        nsub += 1
        if not state_ok(qpos_all, qvel_all, qacc, maxv):
            stop = STOP_STATE2
            break
        call_step(P[P_FN_STEP1], m_addr, d_addr)
        if warn[w0] != b0 or warn[w1] != b1 or warn[w2] != b2:
            cnt[CN_WB0], cnt[CN_WB0 + 1], cnt[CN_WB0 + 2] = b0, b1, b2
            cnt[CN_WA0], cnt[CN_WA0 + 1], cnt[CN_WA0 + 2] = warn[w0], warn[w1], warn[w2]
            stop = STOP_WARNING
            break
        if not state_ok(qpos_all, qvel_all, qacc, maxv):
            stop = STOP_STATE1
            break
    cnt[CN_NSUB] = nsub
    cnt[CN_SATSUB] = satsub
    cnt[CN_STOP] = stop
    if stop != STOP_OK:
        return stop
    # --- the observation of the state after the step (ExoArmEnv._get_obs) ---
    for i in range(3):
        pos[i] = site_xpos[site, i]
    quat_from_mat9(site_xmat[site], quat)
    if hw:  # the encoders' last reading (the Python path's BuiltExo.joints)
        observation_into(iset, enc[0], enc[1], tpos[nsub], tquat[nsub], ttwist[nsub], taccel[nsub], pos, quat, obs)
    else:
        observation_into(iset, qpos, qvel, tpos[nsub], tquat[nsub], ttwist[nsub], taccel[nsub], pos, quat, obs)
    if kind == CTRL_VDC:
        res[RS_MINEIG] = min_eig_of_estimates(S, n)
    return STOP_OK
