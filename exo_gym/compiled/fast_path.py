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

    def __init__(self, env: Any, kind: int, kernel: Any) -> None:
        self.env, self.kind, self.kernel = env, kind, kernel
        m, d = env.model, env.data
        n = env.model.nu
        self.n = n
        self._data = d
        self.addr = np.array([model_address(m), data_address(d), *function_addresses()], dtype=np.int64)
        self.views = (d.qpos, d.qvel, d.qacc, d.ctrl, d.qfrc_applied, d.site_xpos, d.site_xmat, d.warning.number)
        cfg = np.zeros(L.CFW)
        cfg[L.CF_DT] = float(m.opt.timestep)
        cfg[L.CF_MAXV] = env._max_joint_velocity
        cfg[L.CF_SITE], cfg[L.CF_BODY] = env._site, env._site_body
        cfg[L.CF_SKIP] = env.frame_skip
        cfg[L.CF_CTRL] = kind
        cfg[L.CF_WPOS], cfg[L.CF_WORI], cfg[L.CF_WCTRL] = env._pos_error_weight, env._ori_error_weight, \
            env._ctrl_cost_weight  # fmt: skip
        cfg[L.CF_SPOS], cfg[L.CF_SORI] = env._success_pos_threshold, env._success_ori_threshold
        cfg[L.CF_WARN0], cfg[L.CF_WARN1], cfg[L.CF_WARN2] = _WARNINGS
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
        self._out_size = size
        self.outj = np.zeros(size)
        base = env.low_level_controller.controller if kind in (L.CTRL_PD, L.CTRL_CT) else None
        self.base = base
        self.kp = np.ascontiguousarray(base.kp, dtype=np.float64) if base is not None else np.zeros(n)
        self.kd = np.ascontiguousarray(base.kd, dtype=np.float64) if base is not None else np.zeros(n)
        self.qr, self.qdr = np.zeros(n), np.zeros(n)
        self.a, self.ll, self.llbad, self.tau = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
        self.wrench, self.sat = np.zeros(6), np.zeros(n)
        self.obs = np.zeros(env.obs_layout.size)
        self.res = np.zeros(L.RSW)
        self.cnt = np.zeros(L.CNW, dtype=np.int64)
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
            z = np.zeros((1, 6))
            htab = (z[:, :3], z[:, :4], z, z, z, z[0], np.zeros(6))
        self.tables = tuple(np.ascontiguousarray(x) for x in (task.pos, task.quat, task.twist, task.accel, *htab))
        self._rows = rows

    def step(self, action: np.ndarray) -> tuple | None:
        env = self.env
        if self.tables is None or env._nsub + env.frame_skip >= self._rows or env.data is not self._data:
            return None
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
        stop = L.env_step(self.addr, *self.views, self.cfg, limits, scale, action, *self.tables,
                          *self.kernel_arrays, out, self.outj, self.kp, self.kd, self.qr, self.qdr, self.a, self.ll,
                          self.llbad, self.tau, self.wrench, self.sat, self.obs, self.res, cnt)  # fmt: skip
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
