"""The env side of the compiled substep loop: which low-level controllers it runs, the packed arrays of an env
(bound once per episode, views into MjData and the task's and the person's tables, no copies) and the
translation of the loop's stop codes into the Python path's failure messages.

Supported: no low-level controller (ExoArm-v0), and a ``ControllerAdapter`` around the numba
``FastVDCController`` (every law of ``controllers.fast.SUPPORTED_LAWS``) or around ``PDGravityController`` /
``ComputedTorqueController`` on the fast kernel. Anything else (the numpy reference backend, a custom low-level
controller) runs on the Python path (``ExoArmEnv.compiled_reason`` says why).
"""

from __future__ import annotations

import warnings
from typing import Any

import mujoco
import numpy as np

from controllers.baselines import ComputedTorqueController, PDGravityController
from controllers.errors import NUMERICAL_ERRORS
from controllers.fast import FastDiagnostics, FastVDCController, out_size
from controllers.fast.layout import CW, GW, SW, WW, XW
from exo_gym.compiled import substep_loop as L
from exo_gym.compiled.mujoco_capi import data_address, function_addresses, model_address

_NOTICE_GIVEN: set[str] = set()


def _address(x: np.ndarray) -> int:
    if x.dtype != np.float64 or not x.flags.c_contiguous:
        raise ValueError("the compiled loop reads MjData arrays that must be C-contiguous float64")
    return int(x.ctypes.data)


def notice_once(reason: str) -> None:
    """One warning per process and reason that the env runs on the Python path."""
    if reason not in _NOTICE_GIVEN:
        _NOTICE_GIVEN.add(reason)
        warnings.warn(f"exo_gym: compiled substep loop unavailable, using the Python path ({reason})", RuntimeWarning,
                      stacklevel=3)  # fmt: skip


def controller_kind(low_level: Any) -> tuple[int, Any, str]:
    """(CTRL_* kind, the kernel object, "") for a supported low-level controller, else (-1, None, why not)."""
    from exo_gym.control import ControllerAdapter

    if low_level is None:
        return L.CTRL_NONE, None, ""
    if type(low_level) is not ControllerAdapter:
        return -1, None, f"custom low-level controller {type(low_level).__name__}"
    c = low_level.controller
    if type(c) is FastVDCController:
        return L.CTRL_VDC, c, ""
    if type(c) in (PDGravityController, ComputedTorqueController) and type(getattr(c, "_kernel", None)) is \
            FastVDCController:  # fmt: skip
        return (L.CTRL_PD if type(c) is PDGravityController else L.CTRL_CT), c._kernel, ""
    return -1, None, f"controller {type(c).__name__} without the numba kernel (backend 'reference' or a custom law)"


_WARNINGS = (int(mujoco.mjtWarning.mjWARN_BADQPOS), int(mujoco.mjtWarning.mjWARN_BADQVEL),
             int(mujoco.mjtWarning.mjWARN_BADQACC))  # fmt: skip


class CompiledStepper:
    """The compiled path of one env: ``bind()`` after every reset, ``step(a)`` per env step (None: not possible
    for this step, e.g. past the end of the tabulated episode; the env then takes the Python path)."""

    layout = L
    """The loop's module (its CF_/RS_/CN_ indices), for the env."""

    def __init__(self, env: Any, kind: int, kernel: Any) -> None:
        self.env, self.kind, self.kernel = env, kind, kernel
        m, d = env.model, env.data
        n = env.model.nu
        self.n = n
        self._data = d
        P = np.zeros(L.PW, dtype=np.int64)
        P[L.P_M:L.P_FV + 1] = (model_address(m), data_address(d), *function_addresses())
        views = (d.qpos, d.qvel, d.qacc, d.ctrl, d.qfrc_applied, d.site_xpos, d.site_xmat)
        for k, v in zip(range(L.P_QPOS, L.P_XMAT + 1), views, strict=True):
            P[k] = _address(v)
        warn = d.warning.number  # a strided view: the counts inside mjData's mjWarningStat structs
        if warn.dtype != np.int32 or warn.ndim != 1 or warn.strides[0] % 4:
            raise ValueError("MjData.warning.number is not an int32 view")
        self._warn_stride = warn.strides[0] // 4
        P[L.P_WARN], P[L.P_NWARN] = warn.ctypes.data, (warn.shape[0] - 1) * self._warn_stride + 1
        if not (m.nq == m.nv == n and d.site_xpos.shape[1] == 3):
            raise ValueError("the compiled loop needs nq == nv == nu (a hinge chain)")
        P[L.P_NV], P[L.P_NSITE] = m.nv, m.nsite
        self.P = P
        self._keep: tuple = (views, warn)
        cfg = np.zeros(L.CFW)
        cfg[L.CF_DT] = float(m.opt.timestep)
        cfg[L.CF_MAXV] = env._max_joint_velocity
        cfg[L.CF_SITE], cfg[L.CF_BODY] = env._site, env._site_body
        cfg[L.CF_SKIP] = env.frame_skip
        cfg[L.CF_CTRL] = kind
        cfg[L.CF_WPOS], cfg[L.CF_WORI], cfg[L.CF_WCTRL] = env._pos_error_weight, env._ori_error_weight, \
            env._ctrl_cost_weight  # fmt: skip
        cfg[L.CF_SPOS], cfg[L.CF_SORI] = env._success_pos_threshold, env._success_ori_threshold
        cfg[L.CF_WARN0], cfg[L.CF_WARN1], cfg[L.CF_WARN2] = (w * self._warn_stride for w in _WARNINGS)
        cfg[L.CF_OBJ_SITE] = int(mujoco.mjtObj.mjOBJ_SITE)
        if kind == L.CTRL_VDC:
            adapter = env.low_level_controller
            cfg[L.CF_ALLOW] = 1.0 if adapter.allow_inconsistent else 0.0
            cfg[L.CF_ADAPTM] = 1.0 if kernel.adapt_motors else 0.0
        self.cfg = cfg
        if kernel is not None:
            self.kernel_arrays = (kernel._C, kernel._G, kernel._S, kernel._Wk, kernel._X)
            size = out_size(n)
        else:
            self.kernel_arrays = (np.zeros((1, CW)), np.zeros(GW), np.zeros((1, SW)), np.zeros((1, WW)), np.zeros(XW))
            size = 1
        self._bind_kernel()
        self._out_size = size
        self.outj = np.zeros(size)
        base = env.low_level_controller.controller if kind in (L.CTRL_PD, L.CTRL_CT) else None
        self.base = base
        self.base_arrays = np.zeros((4, n))  # kp, kd, q_r, q̇_r
        if base is not None:
            self.base_arrays[0], self.base_arrays[1] = base.kp, base.kd
        self.qr, self.qdr = self.base_arrays[2], self.base_arrays[3]
        size = env.obs_layout.size
        self.buf = np.zeros(5 * n + 6 + L.RSW + size)
        self.a, self.ll, self.llbad, self.tau = (self.buf[k * n:(k + 1) * n] for k in range(4))
        self.sat, self.wrench = self.buf[4 * n:5 * n], self.buf[5 * n:5 * n + 6]
        self.res, self.obs = self.buf[5 * n + 6:5 * n + 6 + L.RSW], self.buf[5 * n + 6 + L.RSW:]
        self.cnt = np.zeros(L.CNW, dtype=np.int64)

    def __deepcopy__(self, memo: dict) -> None:
        """Not copied: the copy's addresses would point into the original's memory (the env rebuilds it)."""
        return None

    def _bind_kernel(self) -> None:
        arrays = self.kernel_arrays
        for k, (x, ndim) in zip(range(L.P_C, L.P_X + 1), zip(arrays, (2, 1, 2, 2, 1), strict=True), strict=True):
            if x.dtype != np.float64 or not x.flags.c_contiguous or x.ndim != ndim:
                raise ValueError("the kernel's packed arrays must be C-contiguous float64")
            self.P[k] = x.ctypes.data
        C, S = arrays[0], arrays[2]
        if arrays[3].shape[0] != C.shape[0] or arrays[1].shape != (GW,) or arrays[4].shape != (XW,):
            raise ValueError("the kernel's packed arrays do not have the layout of controllers.fast.layout")
        self.P[L.P_ROWS_C], self.P[L.P_ROWS_S] = C.shape[0], S.shape[0]
        self.tables: tuple | None = None
        self._rows = 0

    def bind(self) -> None:
        """Point at this episode's tabulated target and person (after ``env.reset``)."""
        env = self.env
        task = env.task.table
        human = env.human
        self.cfg[L.CF_INTENT] = 1.0 if human.mode == "intent" else 0.0
        rows = task.n
        if human.mode == "intent":
            p, cfg = human.params, human.config
            self.cfg[L.CF_KH], self.cfg[L.CF_BH] = p.stiffness, p.damping
            self.cfg[L.CF_KW], self.cfg[L.CF_BW] = p.wrist_stiffness, p.wrist_damping
            self.cfg[L.CF_FMAX], self.cfg[L.CF_TMAX] = cfg.max_force, cfg.max_torque
            it = human.intended_table
            if it is None or human.tabulated_substeps < 1:
                self.tables = None
                return
            rows = min(rows, it.n, human.tabulated_substeps)
            trem = np.array([p.tremor_amp, p.tremor_freq, p.tremor_phase, *p.tremor_dir], dtype=np.float64)
            htab = (it.pos, it.quat, it.twist, p.noise_freqs, p.noise_phases, p.noise_amps, trem)
        else:
            htab = (np.zeros((1, 3)), np.zeros((1, 4)), np.zeros((1, 6)), np.zeros((6, 1)), np.zeros((6, 1)),
                    np.zeros(6), np.zeros(6))  # fmt: skip
        tables = tuple(np.ascontiguousarray(x, dtype=np.float64) for x in (task.pos, task.quat, task.twist,
                                                                          task.accel, *htab))  # fmt: skip
        for k, x in zip(range(L.P_TPOS, L.P_DTREM + 1), tables, strict=True):
            self.P[k] = x.ctypes.data
        self.P[L.P_ROWS_T], self.P[L.P_ROWS_H] = tables[0].shape[0], tables[4].shape[0]
        self.P[L.P_M_SINES] = tables[7].shape[1]
        if tables[7].shape != tables[8].shape or tables[7].shape[0] != 6:
            raise ValueError("the person's noise frequencies and phases must both be (6, m)")
        self.tables = tables  # held: the loop reads them by address
        self._rows = rows

    def step(self, action: np.ndarray) -> tuple | None:
        env = self.env
        if self.tables is None or env._nsub + env.frame_skip >= self._rows or env.data is not self._data:
            return None
        if self.kernel is not None and (self.kernel._S is not self.kernel_arrays[2] or self.kernel._Wk is not
                                        self.kernel_arrays[3]):  # fmt: skip
            self.kernel_arrays = (self.kernel._C, self.kernel._G, self.kernel._S, self.kernel._Wk, self.kernel._X)
            self._bind_kernel()
        base = self.base
        cnt = self.cnt
        cnt[L.CN_NSUB] = env._nsub
        if base is not None:
            if base.q_r is None:
                cnt[L.CN_HASQR] = 0
            else:
                cnt[L.CN_HASQR] = 1
                self.qr[:] = base.q_r
            self.qdr[:] = base.qd_r
        out = np.empty(self._out_size)
        limits = np.ascontiguousarray(env.torque_limits, dtype=np.float64)  # read per step: they may be changed
        scale = np.ascontiguousarray(env._action_scale, dtype=np.float64)
        if limits.shape != (self.n,) or scale.shape != (self.n,):
            raise ValueError(f"torque limits and action scale must have shape ({self.n},)")
        stop = L.env_step(self.P, self.cfg, limits, scale, action, out, self.outj, self.base_arrays, self.buf, cnt)
        if stop == L.STOP_BAD_ACTION:
            bad = np.flatnonzero(~np.isfinite(action))
            raise ValueError(f"action has non-finite entries at indices {bad.tolist()}: {action[bad].tolist()}")
        if base is not None:
            base.q_r = self.qr.copy() if cnt[L.CN_HASQR] else None
            base.qd_r = self.qdr.copy()
        kernel = self.kernel
        if kernel is not None:
            if cnt[L.CN_STBITS] and self.kind == L.CTRL_VDC:
                kernel._status(int(cnt[L.CN_STBITS]))  # the κ warning (once per controller), a bad estimate index
            if stop != L.STOP_CONTROLLER:
                if self.kind == L.CTRL_VDC:
                    kernel.last = FastDiagnostics(out, self.n, False)
                else:
                    kernel.last = FastDiagnostics(self.outj.copy(), self.n, True)
        env._nsub = int(cnt[L.CN_NSUB])
        env._saturated_substeps = int(cnt[L.CN_SATSUB])
        env._saturated = self.sat != 0.0
        env._ll_torque, env._torque, env._human_wrench = self.ll.copy(), self.tau.copy(), self.wrench.copy()
        a = self.a.copy()
        if stop != L.STOP_OK:
            env._failure = self._failure_text(stop)
            return None, a
        return self.obs.copy(), a

    def _failure_text(self, stop: int) -> str:
        env = self.env
        if stop == L.STOP_PRE_STATE:
            return env._failure or env._state_failure()
        if stop in (L.STOP_STATE1, L.STOP_STATE2):
            return env._state_failure()
        if stop == L.STOP_WARNING:
            c = self.cnt
            names = [nm for nm, x, y in zip(("BADQPOS", "BADQVEL", "BADQACC"), c[L.CN_WA0:L.CN_WA0 + 3],
                                            c[L.CN_WB0:L.CN_WB0 + 3], strict=True) if x != y]  # fmt: skip
            return f"simulation diverged: MuJoCo warning {', '.join(names)}"
        if stop == L.STOP_TORQUE:
            ll = self.llbad
            bad = np.flatnonzero(~np.isfinite(ll))
            return (f"low-level controller returned a non-finite torque at joints {(bad + 1).tolist()}: "
                    f"{ll[bad].tolist()}")  # fmt: skip
        # STOP_CONTROLLER: the kernel's status, raised or reported exactly as the Python path does
        try:
            self.kernel._status(int(self.cnt[L.CN_STATUS]))
        except NUMERICAL_ERRORS as exc:
            return f"low-level controller: {type(exc).__name__}: {exc}"
        broken = env.low_level_controller.failure()
        return f"low-level controller: {broken or 'an estimate is not valid'}"
