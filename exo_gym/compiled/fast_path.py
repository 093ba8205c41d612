"""The env side of the compiled substep loop: which low-level controllers it runs, the packed arrays of one env
(bound once per episode: views into MjData and the task's and the person's tables, no copies) and the translation of
the loop's stop codes into the Python path's failure messages.

``CompiledStepper`` talks to the env only through ``exo_gym.stepping``: it reads the frozen ``StepConfig`` and writes
the ``SubstepRecord``; the model, data, observation layout, low-level controller, task table and person are given.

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
from controllers.friction import FrictionCompensated
from exo_gym.compiled import loop_layout as L
from exo_gym.compiled.mujoco_capi import data_address, function_addresses, model_address
from exo_gym.compiled.substep_loop import env_step
from exo_gym.observation import ObservationLayout
from exo_gym.stepping import BAD_WARNINGS, StepConfig, SubstepRecord, state_failure, warning_failure

_NOTICE_GIVEN: set[str] = set()
#: The strapped wearer's arrays of a payload wearer (v0): one dummy row each.
_NO_STRAPPED = (
    np.zeros((1, 21)),
    np.zeros((5, 7)),
    np.zeros((0, 4), dtype=np.int64),
    np.zeros((1, 6)),
    np.zeros((1, 6)),
)


def _no_hardware(n: int, frame_skip: int) -> tuple[np.ndarray, ...]:
    """The ideal exo's (v0, v1) placeholders of the hardware's arrays, bound once so the loop never allocates them:
    the drives' parameters and state, an empty delay ring, its head, the rotors, the reading, the noise, the
    friction."""
    return (
        np.zeros((n, 6)),
        np.zeros((n, 4)),
        np.zeros((0, n)),
        np.zeros(1, dtype=np.int64),
        np.ones(n),
        np.zeros((2, n)),
        np.zeros((frame_skip, n)),
        np.zeros(n),
    )


def _readings(stop: int, substeps: int) -> int:
    """The encoder readings a step stopped by ``stop`` took after ``substeps`` completed physics steps (the Python
    path reads once per substep after its finite-state check, before the controller): none for a refused action,
    one more than the completed substeps when the controller failed after its reading."""
    if stop == L.STOP_BAD_ACTION:
        return 0
    return substeps + (1 if stop in (L.STOP_CONTROLLER, L.STOP_TORQUE) else 0)


def _address(x: np.ndarray) -> int:
    if x.dtype != np.float64 or not x.flags.c_contiguous:
        raise ValueError("the compiled loop reads MjData arrays that must be C-contiguous float64")
    return int(x.ctypes.data)


def notice_once(reason: str) -> None:
    """One warning per process and reason that the env runs on the Python path."""
    if reason not in _NOTICE_GIVEN:
        _NOTICE_GIVEN.add(reason)
        msg = f"exo_gym: compiled substep loop unavailable, using the Python path ({reason})"
        warnings.warn(msg, RuntimeWarning, stacklevel=3)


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
    if type(c) is FrictionCompensated and type(c.controller) is FastVDCController:
        return L.CTRL_VDC, c.controller, ""  # the feed-forward: friction_table(low_level)
    baseline = type(c) in (PDGravityController, ComputedTorqueController)
    kernel = getattr(c, "_kernel", None)
    if baseline and type(kernel) is FastVDCController:
        return (L.CTRL_PD if type(c) is PDGravityController else L.CTRL_CT), kernel, ""
    return -1, None, f"controller {type(c).__name__} without the numba kernel (backend 'reference' or a custom law)"


def friction_table(low_level: Any) -> np.ndarray | None:
    """The (n, 4) table of a friction-compensated VDC controller under ``low_level`` (``FrictionCompensated``),
    which the loop steps in place; None for any other controller."""
    c = getattr(low_level, "controller", None)
    return c.table if type(c) is FrictionCompensated else None


def _kernel_arrays(kernel: Any) -> tuple[np.ndarray, ...]:
    if kernel is None:
        return np.zeros((1, CW)), np.zeros(GW), np.zeros((1, SW)), np.zeros((1, WW)), np.zeros(XW)
    return kernel._C, kernel._G, kernel._S, kernel._Wk, kernel._X


class CompiledStepper:
    """The compiled path of one env: ``bind()`` after every reset, ``step()`` per env step (None: not possible
    for this step, e.g. past the end of the tabulated episode; the env then takes the Python path)."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        config: StepConfig,
        obs_layout: ObservationLayout,
        low_level: Any,
        kind: int,
        kernel: Any,
        n_couplings: int = 0,
    ) -> None:
        self.kind, self.kernel, self.low_level, self.config = kind, kernel, low_level, config
        self._data = data
        n = config.n
        self.n = n
        if not (model.nq == model.nv == model.nu >= n and data.site_xpos.shape[1] == 3):
            raise ValueError("the compiled loop needs nq == nv == nu (hinge chains, one motor per joint)")
        P = np.zeros(L.PW, dtype=np.int64)
        P[L.P_MODEL], P[L.P_DATA] = model_address(model), data_address(data)
        P[L.P_FN_STEP1 : L.P_FN_OBJECT_VELOCITY + 1] = function_addresses()
        views = {
            L.P_QPOS: data.qpos,
            L.P_QVEL: data.qvel,
            L.P_QACC: data.qacc,
            L.P_CTRL: data.ctrl,
            L.P_QFRC: data.qfrc_applied,
            L.P_XPOS: data.site_xpos,
            L.P_XMAT: data.site_xmat,
        }
        for k, v in views.items():
            P[k] = _address(v)
        warn = data.warning.number  # a strided view: the counts inside mjData's mjWarningStat structs
        if warn.dtype != np.int32 or warn.ndim != 1 or warn.strides[0] % 4:
            raise ValueError("MjData.warning.number is not an int32 view")
        stride = warn.strides[0] // 4
        P[L.P_WARN], P[L.P_NWARN] = warn.ctypes.data, (warn.shape[0] - 1) * stride + 1
        P[L.P_NV], P[L.P_NSITE] = model.nv, model.nsite
        P[L.P_NQ], P[L.P_NU], P[L.P_NBODY] = model.nq, model.nu, model.nbody
        ints = (model.body_rootid, model.site_bodyid)
        if any(x.dtype != np.int32 or not x.flags.c_contiguous for x in ints):
            raise ValueError("MjModel.body_rootid / site_bodyid are not C-contiguous int32")
        P[L.P_CVEL], P[L.P_SUBTREE_COM] = _address(data.cvel), _address(data.subtree_com)
        P[L.P_BODY_ROOTID], P[L.P_SITE_BODYID] = ints[0].ctypes.data, ints[1].ctypes.data
        self.P = P
        self._keep: tuple = (views, warn, ints, data.cvel, data.subtree_com)
        iset = np.zeros(L.IW, dtype=np.int64)
        iset[L.I_SITE], iset[L.I_BODY], iset[L.I_SKIP] = config.site, config.site_body, config.frame_skip
        iset[L.I_CTRL] = kind
        iset[L.I_WARN0], iset[L.I_WARN1], iset[L.I_WARN2] = (w * stride for w in BAD_WARNINGS)
        iset[L.I_OBJ_SITE] = int(mujoco.mjtObj.mjOBJ_SITE)
        obs = {
            L.I_OBS_QPOS: obs_layout.qpos,
            L.I_OBS_QVEL: obs_layout.qvel,
            L.I_OBS_TPOS: obs_layout.target_pos,
            L.I_OBS_TQUAT: obs_layout.target_quat,
            L.I_OBS_TTWIST: obs_layout.target_twist,
            L.I_OBS_TACCEL: obs_layout.target_accel,
            L.I_OBS_POSE_ERROR: obs_layout.pose_error,
        }
        for k, s in obs.items():
            iset[k] = s.start
        if kind == L.CTRL_VDC:
            iset[L.I_ALLOW] = int(low_level.allow_inconsistent)
            iset[L.I_ADAPT_MOTORS] = int(kernel.adapt_motors)
        ff = friction_table(low_level) if kind == L.CTRL_VDC else None
        iset[L.I_FRICTION_FF] = int(ff is not None)
        self.friction_ff = ff if ff is not None else np.zeros((n, 4))  # held: the loop reads it by address
        if self.friction_ff.shape != (n, 4) or self.friction_ff.dtype != np.float64:
            raise ValueError("the friction feed-forward's table must be (n, 4) float64")
        P[L.P_FRICTION_FF] = _address(self.friction_ff)
        self.iset = iset
        self.rset = np.zeros(L.RW)
        self.rset[L.R_DT], self.rset[L.R_MAXV] = config.dt, config.max_joint_velocity
        self.kernel_arrays = _kernel_arrays(kernel)
        self._bind_kernel()
        self._out_size = out_size(n) if kernel is not None else 1
        self.outj = np.zeros(self._out_size)
        self.base = low_level.controller if kind in (L.CTRL_PD, L.CTRL_CT) else None
        self.base_arrays = np.zeros((4, n))  # kp, kd, q_r, q̇_r
        if self.base is not None:
            self.base_arrays[0], self.base_arrays[1] = self.base.kp, self.base.kd
        self.qr, self.qdr = self.base_arrays[2], self.base_arrays[3]
        self.n_couplings = n_couplings
        self.buffer = L.buffer_layout(n, obs_layout.size, n_couplings)
        self.buf = np.zeros(self.buffer.width)
        self.fields = {name: self.buf[self.buffer.slice(name)] for name, _ in self.buffer.fields}
        rows6 = (max(n_couplings, 1), 6)
        self.inter = self.fields["interaction"].reshape(rows6)
        self.inter_sq = self.fields["interaction_sq"].reshape(rows6)
        self.inter_peak = self.fields["interaction_peak"]
        buffer_offsets = {
            L.I_BUF_ACTION: "action",
            L.I_BUF_LOW_LEVEL_TORQUE: "low_level_torque",
            L.I_BUF_BAD_TORQUE: "bad_torque",
            L.I_BUF_TORQUE: "torque",
            L.I_BUF_SATURATED: "saturated",
            L.I_BUF_HUMAN_WRENCH: "human_wrench",
            L.I_BUF_RESULTS: "results",
            L.I_BUF_OBS: "obs",
            L.I_BUF_INTERACTION: "interaction",
            L.I_BUF_INTERACTION_SQ: "interaction_sq",
            L.I_BUF_INTERACTION_PEAK: "interaction_peak",
        }
        for k, name in buffer_offsets.items():  # the loop slices its one buffer argument at these
            self.iset[k] = self.buffer.offset(name)
        self.iset[L.I_OBS_SIZE] = obs_layout.size
        self.iset[L.I_NCOUPLING] = n_couplings
        self.strapped = _NO_STRAPPED
        self._hardware: tuple = ()
        self._encoders: Any = None
        self._placeholders = _no_hardware(n, config.frame_skip)  # the ideal exo's: read by no substep
        self._point_at_hardware(*self._placeholders)
        self.cnt = np.zeros(L.CNW, dtype=np.int64)
        self.tables: tuple | None = None
        self._rows = 0

    def __deepcopy__(self, memo: dict) -> None:
        """Not copied: the copy's addresses would point into the original's memory (the env rebuilds it)."""
        return None

    def _bind_kernel(self) -> None:
        arrays = self.kernel_arrays
        slots = (L.P_C, L.P_G, L.P_S, L.P_WK, L.P_X)
        for k, x, ndim in zip(slots, arrays, (2, 1, 2, 2, 1), strict=True):
            if x.dtype != np.float64 or not x.flags.c_contiguous or x.ndim != ndim:
                raise ValueError("the kernel's packed arrays must be C-contiguous float64")
            self.P[k] = x.ctypes.data
        C, S = arrays[0], arrays[2]
        if arrays[3].shape[0] != C.shape[0] or arrays[1].shape != (GW,) or arrays[4].shape != (XW,):
            raise ValueError("the kernel's packed arrays do not have the layout of controllers.fast.layout")
        self.P[L.P_ROWS_C], self.P[L.P_ROWS_S] = C.shape[0], S.shape[0]

    def bind(self, task_table: Any, human: Any) -> None:
        """Point at this episode's tabulated target and person (after the env's reset)."""
        self.iset[L.I_INTENT] = int(human.mode == "intent")
        rows = task_table.n
        strapped = human.mode == "strapped"
        self.iset[L.I_WEARER] = L.WEARER_STRAPPED if strapped else L.WEARER_PAYLOAD
        self.strapped = _NO_STRAPPED
        if strapped:
            idx, mp = human.index, human.motor
            strap_table = np.ascontiguousarray(np.hstack([human.q_int, human.qd_int, human.dist]), dtype=np.float64)
            hpar = np.ascontiguousarray(
                np.stack([mp.stiffness, mp.damping, mp.strength, mp.spastic_gain, mp.passive_comp])
            )
            cids = np.ascontiguousarray(
                np.stack([idx.exo_sites, idx.human_sites, idx.exo_site_bodies, idx.human_site_bodies], axis=1),
                dtype=np.int64,
            )
            K, D = np.ascontiguousarray(human.K, dtype=np.float64), np.ascontiguousarray(human.D, dtype=np.float64)
            if (
                strap_table.shape[1] != 21
                or cids.shape[0] != self.n_couplings
                or K.shape != D.shape != (cids.shape[0], 6)
            ):
                raise ValueError("the strapped wearer's tables do not have the compiled loop's shapes")
            if not (
                np.array_equal(idx.human_qpos, self.n + np.arange(7))
                and np.array_equal(idx.human_actuators, self.n + np.arange(7))
            ):
                raise ValueError("the compiled loop needs the person's joints and motors right after the exo's")
            self.strapped = (strap_table, hpar, cids, K, D)
            self.iset[L.I_HANDLE_COUPLING] = list(idx.couplings).index("handle")
            self.rset[L.R_SPASTIC] = mp.spastic_threshold
            rows = min(rows, strap_table.shape[0])
        if human.mode == "intent":
            p, cfg = human.params, human.config
            r = self.rset
            r[L.R_KH], r[L.R_BH], r[L.R_KW], r[L.R_BW] = p.stiffness, p.damping, p.wrist_stiffness, p.wrist_damping
            r[L.R_FMAX], r[L.R_TMAX] = cfg.max_force, cfg.max_torque
            it = human.intended_table
            if it is None or human.tabulated_substeps < 1:
                self.tables = None
                return
            rows = min(rows, it.n, human.tabulated_substeps)
            trem = np.array([p.tremor_amp, p.tremor_freq, p.tremor_phase, *p.tremor_dir], dtype=np.float64)
            htab = (it.pos, it.quat, it.twist, p.noise_freqs, p.noise_phases, p.noise_amps, trem)
        else:
            htab = (
                np.zeros((1, 3)),
                np.zeros((1, 4)),
                np.zeros((1, 6)),
                np.zeros((6, 1)),
                np.zeros((6, 1)),
                np.zeros(6),
                np.zeros(6),
            )
        t = task_table
        tables = tuple(np.ascontiguousarray(x, dtype=np.float64) for x in (t.pos, t.quat, t.twist, t.accel, *htab))
        slots = (
            L.P_TPOS,
            L.P_TQUAT,
            L.P_TTWIST,
            L.P_TACCEL,
            L.P_HPOS,
            L.P_HQUAT,
            L.P_HTWIST,
            L.P_DFREQ,
            L.P_DPHASE,
            L.P_DAMP,
            L.P_DTREM,
        )
        for k, x in zip(slots, tables, strict=True):
            self.P[k] = x.ctypes.data
        self.P[L.P_ROWS_T], self.P[L.P_ROWS_H] = tables[0].shape[0], tables[4].shape[0]
        self.P[L.P_M_SINES] = tables[7].shape[1]
        if tables[7].shape != tables[8].shape or tables[7].shape[0] != 6:
            raise ValueError("the person's noise frequencies and phases must both be (6, m)")
        self.tables = tables  # held: the loop reads them by address
        self._rows = rows

    def bind_hardware(self, drives: Any, encoders: Any, model: mujoco.MjModel) -> None:
        """Point at this episode's drives and encoders (``exo_gym.drives``, after their reset; None, None: the ideal
        exo). The loop steps their own arrays in place, so either path can take the next step."""
        n = self.n
        if drives is None:
            self.iset[L.I_HARDWARE] = 0
            if self._hardware[0] is not self._placeholders[0]:  # bound to them once, not at every reset
                self._point_at_hardware(*self._placeholders)
            self._encoders = None
            return
        noise = np.zeros((self.config.frame_skip, n))
        friction = model.dof_frictionloss[:n]
        self._point_at_hardware(drives.hw, drives.state, drives.fifo, drives.head, drives.J_m, encoders.reading,
                                noise, friction)  # fmt: skip
        self.iset[L.I_HARDWARE] = 1
        r = self.rset
        r[L.R_DRIVE_A], r[L.R_BACKLASH] = drives._a, drives.params.backlash
        r[L.R_ENC_RES], r[L.R_ENC_ALPHA] = encoders.resolution, encoders._alpha
        self._encoders = encoders

    def _point_at_hardware(self, *arrays: np.ndarray) -> None:
        """The hardware's arrays (``_no_hardware``'s order) into ``P`` by address, their shapes checked; held, since
        the loop reads them by address."""
        hw, state, fifo, head, rotor, reading, noise, friction = arrays
        n = self.n
        slots = {
            L.P_DHW: (hw, (n, 6)),
            L.P_DSTATE: (state, (n, 4)),
            L.P_DFIFO: (fifo, (fifo.shape[0], n)),
            L.P_DROTOR: (rotor, (n,)),
            L.P_ENC: (reading, (2, n)),
            L.P_ENC_NOISE: (noise, (self.config.frame_skip, n)),
            L.P_FRICTION: (friction, (n,)),
        }
        for k, (x, shape) in slots.items():
            if x.shape != shape:
                raise ValueError(f"the drives' and encoders' arrays do not have the compiled loop's shapes: {x.shape}")
            self.P[k] = _address(x)
        if head.dtype != np.int64 or head.shape != (1,):
            raise ValueError("Drives.head must be one int64")
        self.P[L.P_DHEAD], self.P[L.P_DFIFO_ROWS] = head.ctypes.data, fifo.shape[0]
        self._hardware = (hw, state, fifo, rotor, reading, noise, friction, head)

    def step(
        self, action: np.ndarray, limits: np.ndarray, scale: np.ndarray, data: mujoco.MjData, record: SubstepRecord
    ) -> tuple[np.ndarray | None, np.ndarray] | None:
        """One env step from ``record.nsub`` on: (observation or None when the step failed, clipped action), with
        ``record`` updated; None when the compiled path cannot take this step."""
        if self.tables is None or record.nsub + self.config.frame_skip >= self._rows or data is not self._data:
            return None
        kernel = self.kernel
        if kernel is not None and (kernel._S is not self.kernel_arrays[2] or kernel._Wk is not self.kernel_arrays[3]):
            self.kernel_arrays = _kernel_arrays(kernel)
            self._bind_kernel()
        base = self.base
        cnt = self.cnt
        cnt[L.CN_NSUB] = record.nsub
        if base is not None:
            cnt[L.CN_HASQR] = 0 if base.q_r is None else 1
            if base.q_r is not None:
                self.qr[:] = base.q_r
            self.qdr[:] = base.qd_r
        out = np.empty(self._out_size)
        limits = np.ascontiguousarray(limits, dtype=np.float64)  # read per step: they may be changed
        scale = np.ascontiguousarray(scale, dtype=np.float64)
        if limits.shape != (self.n,) or scale.shape != (self.n,):
            raise ValueError(f"torque limits and action scale must have shape ({self.n},)")
        f = self.fields
        enc = self._encoders
        noisy = enc is not None and enc._noise > 0.0 and enc._rng is not None
        if noisy:  # the Python path's draws, in its order (one row per reading); undone below where it reads fewer
            saved = enc._rng.bit_generator.state
            self._hardware[5][:] = enc._rng.normal(0.0, enc._noise, self._hardware[5].shape)
        nsub0 = record.nsub
        stop = env_step(
            self.P,
            self.iset,
            self.rset,
            limits,
            scale,
            action,
            out,
            self.outj,
            self.base_arrays,
            self.buf,
            cnt,
            *self.strapped,
        )
        if noisy and stop != L.STOP_OK:  # the env's generator as the Python path leaves it: only the rows read
            read = _readings(stop, int(cnt[L.CN_NSUB]) - nsub0)
            enc._rng.bit_generator.state = saved
            if read:
                enc._rng.normal(0.0, enc._noise, (read, self.n))
        if stop == L.STOP_BAD_ACTION:
            bad = np.flatnonzero(~np.isfinite(action))
            raise ValueError(f"action has non-finite entries at indices {bad.tolist()}: {action[bad].tolist()}")
        c = cnt.tolist()  # the counters as Python ints, read once
        if base is not None:
            base.q_r = self.qr.copy() if c[L.CN_HASQR] else None
            base.qd_r = self.qdr.copy()
        if kernel is not None:
            if c[L.CN_STBITS] and self.kind == L.CTRL_VDC:
                kernel._status(c[L.CN_STBITS])  # the κ warning (once per controller), a bad estimate index
            if stop != L.STOP_CONTROLLER:
                if self.kind == L.CTRL_VDC:
                    kernel.last = FastDiagnostics(out, self.n, False)
                else:
                    kernel.last = FastDiagnostics(self.outj.copy(), self.n, True)
        record.nsub = c[L.CN_NSUB]
        record.saturated_substeps = c[L.CN_SATSUB]
        record.saturated = f["saturated"] != 0.0
        record.low_level_torque = f["low_level_torque"].copy()
        record.torque = f["torque"].copy()
        record.human_wrench = f["human_wrench"].copy()
        record.energy = float(f["results"][L.RS_ENERGY])
        if self.n_couplings:
            record.interaction = self.inter.copy()
            record.interaction_sq = self.inter_sq.copy()
            record.interaction_peak = self.inter_peak[: self.n_couplings].copy()
            record.interaction_substeps = c[L.CN_INTSUB]
        a = f["action"].copy()
        if stop != L.STOP_OK:
            record.failure = self._failure_text(stop, data, record)
            return None, a
        return f["obs"].copy(), a

    @property
    def min_eig(self) -> float | None:
        """λ_min(L̂) of the VDC kernel after the last completed step (None for other controllers)."""
        return float(self.fields["results"][L.RS_MINEIG]) if self.kind == L.CTRL_VDC else None

    def _failure_text(self, stop: int, data: mujoco.MjData, record: SubstepRecord) -> str:
        maxv = self.config.max_joint_velocity
        if stop == L.STOP_PRE_STATE:
            return record.failure or state_failure(data, maxv)
        if stop in (L.STOP_STATE1, L.STOP_STATE2):
            return state_failure(data, maxv)
        if stop == L.STOP_WARNING:
            c = self.cnt
            return warning_failure(tuple(c[L.CN_WB0 : L.CN_WB0 + 3]), tuple(c[L.CN_WA0 : L.CN_WA0 + 3]))
        if stop == L.STOP_TORQUE:
            ll = self.fields["bad_torque"]
            bad = np.flatnonzero(~np.isfinite(ll))
            return (
                f"low-level controller returned a non-finite torque at joints {(bad + 1).tolist()}: {ll[bad].tolist()}"
            )
        # STOP_CONTROLLER: the kernel's status, raised or reported exactly as the Python path does
        try:
            self.kernel._status(int(self.cnt[L.CN_STATUS]))
        except NUMERICAL_ERRORS as exc:
            return f"low-level controller: {type(exc).__name__}: {exc}"
        broken = self.low_level.failure()
        return f"low-level controller: {broken or 'an estimate is not valid'}"
