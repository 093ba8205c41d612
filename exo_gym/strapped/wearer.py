"""The strapped wearer of ExoArm-v1 as the env composes it: the person's arm (``exo_gym.strapped.compose``) with its
per-episode body and couplings (``params``), strapped in at reset (``strap_in``), moved by their own motor control
(``motor``) toward an intended joint motion, and coupled to the exo by the spring-dampers of ``coupling``.

``human_options`` of the v1 envs (``StrappedConfig``, one flat dict as in v0): ``intent`` (one of
``MOTOR_INTENTS``), ``intent_options`` (of the handle intents, e.g. ``{"lag_range": (0, 0)}``), every field of
``StrappedRanges`` (body, couplings, ``misalignment_mm``) and of ``MotorRanges`` (impedance, ``gravity_support``,
strength, tremor, noise, spasticity).

The intended joint motion (``follow``/``lead``/``reach``/``random``): the intent's handle trajectory (the task's
desired motion, shifted by the lag or lead, or the person's own reach) turned into joint angles by the closed-loop
inverse kinematics of the exo's chain (the same ξ, damping and null-space posture as the controllers' CLIK):
the person intends the joint motion the exo is asked to make, in their own joints (``exo_joint_by_human``; a
motion the exo lacks stays at its start angle). For an exo whose motions are not the person's, the person's own
arm is inverted instead. Misaligned joint centres then put the two chains on different arcs: the cuffs fight.
The table and its interpolation run as numba twins (``exo_gym.compiled.clik_kernel``) of ``clik_table_reference``
and ``hermite_reference`` unless ``twins_problem()`` says why not (the same table to round-off; the CLIK's numpy
loop was most of a reset).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import mujoco
import numpy as np

from controllers.dls import CLIK_GAINS, DLSGains, dls_step, null_space_posture
from controllers.rotations import orientation_error
from controllers.trajectory import PoseTrajectory, sample_many
from exo_gym.human.intents import make_intent
from exo_gym.options import check_range
from exo_gym.strapped.compose import compose_strapped
from exo_gym.strapped.motor import (
    MOTOR_INTENTS,
    PASSIVE_INTENTS,
    STRENGTH_MALE,
    MotorParams,
    MotorRanges,
    motor_torque,
)
from exo_gym.strapped.params import (
    NominalHuman,
    StrappedParams,
    StrappedRanges,
    apply_params,
    coupling_law,
    nonlinear_couplings_reason,
)
from exo_gym.strapped.strap_in import strap_in
from exo_gym.wearers.base import CAP_FRACTION
from exo_gym.wearers.coupled import CoupledWearer

#: Sample time (s) of the intended joint motion's inverse kinematics; the table is interpolated (cubic Hermite) to
#: every physics substep. The intended motions are quintic moves of 1–2 s: 20 ms resolves them.
IK_DT = 0.02

TWINS_ENV = "EXO_GYM_TABLE_TWINS"
"""The environment variable that, set to ``0``, computes the intended-motion table by the numpy references
(``twins_problem``)."""


def _pair(name: str, v: Any) -> tuple[float, float]:
    """A (lo, hi) option as two floats (``exo_gym.options.check_range``: two real numbers, finite, ordered, within
    bounds), or a ValueError naming the option."""
    check_range(name, v)
    return float(v[0]), float(v[1])


@dataclass(frozen=True)
class StrappedConfig:
    """The v1 wearer's options (``human_options``): the intent, and the ranges of ``StrappedRanges`` and
    ``MotorRanges`` by their field names."""

    intent: str = "follow"
    intent_options: Mapping[str, Any] = field(default_factory=dict)
    body: StrappedRanges = field(default_factory=StrappedRanges)
    motor: MotorRanges = field(default_factory=MotorRanges)

    def __post_init__(self) -> None:
        if self.intent not in MOTOR_INTENTS:
            raise ValueError(f"human option intent must be one of {MOTOR_INTENTS} in ExoArm-v1, got {self.intent!r}")
        if self.intent in PASSIVE_INTENTS and self.intent_options:
            raise ValueError(f"intent {self.intent!r} takes no intent_options, got {dict(self.intent_options)}")
        if self.intent not in PASSIVE_INTENTS:
            make_intent(self.intent, self.intent_options)  # checked now, not at the first reset

    @classmethod
    def from_options(cls, options: Mapping[str, Any] | None) -> StrappedConfig:
        """The config of a ``human_options`` dict; unknown keys are a ValueError listing the allowed ones."""
        opts = dict(options or {})
        body_keys = {f.name for f in fields(StrappedRanges)}
        motor_keys = {f.name for f in fields(MotorRanges)}
        top = {"intent", "intent_options"}
        unknown = sorted(set(opts) - body_keys - motor_keys - top)
        if unknown:
            raise ValueError(
                f"unknown human_options {unknown} for the strapped wearer (ExoArm-v1); allowed: "
                f"{sorted(top | body_keys | motor_keys)}"
            )
        ranges = {k: _pair(k, v) for k, v in opts.items() if k in body_keys | motor_keys and k != "n_noise_sines"}
        body = StrappedRanges(**{k: v for k, v in ranges.items() if k in body_keys})
        motor_opts: dict[str, Any] = {k: v for k, v in ranges.items() if k in motor_keys}
        if "n_noise_sines" in opts:
            motor_opts["n_noise_sines"] = opts["n_noise_sines"]
        motor = MotorRanges(**motor_opts)
        return cls(
            intent=opts.get("intent", "follow"),
            intent_options=opts.get("intent_options", {}) or {},
            body=body,
            motor=motor,
        )


def twins_problem() -> str | None:
    """None if the intended-motion table is computed by its numba twins (``exo_gym.compiled.clik_kernel``, the
    default), else why it falls back to the numpy references here (``clik_table_reference``,
    ``hermite_reference``): the environment variable ``EXO_GYM_TABLE_TWINS`` set to ``0``, numba not importable, or
    MuJoCo's C API not usable from compiled code (``clik_kernel.clik_problem``). Both give the same table to
    round-off (``tests/test_clik_table_twin.py``)."""
    if os.environ.get(TWINS_ENV, "1").strip().lower() in ("0", "false", "no", "off"):
        return f"{TWINS_ENV}={os.environ[TWINS_ENV]}"
    try:
        from exo_gym.compiled.clik_kernel import clik_problem
    except ImportError as exc:  # numba or llvmlite missing: the numpy references run
        return f"the compiled kernels cannot be imported ({exc})"
    return clik_problem()


def clik_table(  # noqa: PLR0913  # the CLIK problem: model/data, the joints, the site and its path, start, bounds
    model: mujoco.MjModel,
    data: mujoco.MjData,
    qpos_ids: np.ndarray,
    dof_ids: np.ndarray,
    site: int,
    traj: PoseTrajectory,
    times: np.ndarray,
    q0: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    gains: DLSGains = CLIK_GAINS,
) -> np.ndarray:
    """``clik_table_reference``'s rows (len(times), k), by its numba twin ``exo_gym.compiled.clik_kernel.clik_rows``
    (the same steps and MuJoCo's same C functions; round-off apart) unless ``twins_problem()`` says why not.
    ``data`` is left as the reference leaves it (the joints at the last row but one, its kinematics)."""
    if twins_problem() is not None:
        return clik_table_reference(model, data, qpos_ids, dof_ids, site, traj, times, q0, lower, upper, gains)
    from exo_gym.compiled.clik_kernel import clik_rows, kinematics_addresses
    from exo_gym.compiled.mujoco_capi import data_address, model_address

    pos, quat, twist, _ = sample_many(traj, times)
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    q = np.clip(np.asarray(q0, dtype=float), lower, upper)
    out = np.empty((len(times), len(q)))
    clik_rows(
        kinematics_addresses(),
        model_address(model),
        data_address(data),
        data.qpos,
        data.site_xpos,
        data.site_xmat,
        np.asarray(qpos_ids, dtype=np.int64),
        np.asarray(dof_ids, dtype=np.int64),
        int(site),
        np.ascontiguousarray(pos, dtype=float),
        np.ascontiguousarray(quat, dtype=float),
        np.ascontiguousarray(twist, dtype=float),
        np.ascontiguousarray(times, dtype=float),
        q,
        np.ascontiguousarray(lower),
        np.ascontiguousarray(upper),
        float(gains.xi),
        float(gains.damping),
        float(gains.null_space_gain),
        np.zeros((6, model.nv)),
        out,
    )
    return out


def clik_table_reference(  # noqa: PLR0913  # clik_table's arguments
    model: mujoco.MjModel,
    data: mujoco.MjData,
    qpos_ids: np.ndarray,
    dof_ids: np.ndarray,
    site: int,
    traj: PoseTrajectory,
    times: np.ndarray,
    q0: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    gains: DLSGains = CLIK_GAINS,
) -> np.ndarray:
    """Joint angles (len(times), k) that make ``site`` follow ``traj`` from ``q0``: the CLIK of eq. (36),
    q̇ = J⁺(ẋ_d + ξ e) + (I − J⁺J) k_n (q_pref − q) with q_pref = the range's middle (``controllers.dls``'s step
    and gains, as ``controllers.clik.CLIK``), integrated at the times' spacing (Jacobians from MuJoCo; the joints
    ``qpos_ids``/``dof_ids`` of ``model``, clipped to [lower, upper])."""
    pos, quat, twist, _ = sample_many(traj, times)
    q = np.clip(np.asarray(q0, dtype=float), lower, upper)
    q_pref = 0.5 * (lower + upper)
    out = np.empty((len(times), len(q)))
    jac = np.zeros((6, model.nv))
    cur = np.empty(4)
    e = np.empty(6)
    for r in range(len(times)):
        out[r] = q
        if r == len(times) - 1:
            break
        data.qpos[qpos_ids] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_jacSite(model, data, jac[:3], jac[3:], site)
        e[:3] = pos[r] - data.site_xpos[site]
        mujoco.mju_mat2Quat(cur, data.site_xmat[site])
        e[3:] = orientation_error(quat[r], cur)
        z = null_space_posture(q, q_pref, gains.null_space_gain)
        qd = dls_step(jac[:, dof_ids], twist[r] + gains.xi * e, gains.damping, z)
        q = np.clip(q + (times[r + 1] - times[r]) * qd, lower, upper)
    return out


def hermite(t_rows: np.ndarray, q_rows: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``hermite_reference``'s (q, q̇), by its numba twin ``exo_gym.compiled.clik_kernel.hermite_into`` (the same
    operations in the same order) unless ``twins_problem()`` says why not."""
    if twins_problem() is not None:
        return hermite_reference(t_rows, q_rows, t)
    from exo_gym.compiled.clik_kernel import hermite_into

    t_rows = np.ascontiguousarray(t_rows, dtype=float)
    q_rows = np.ascontiguousarray(q_rows, dtype=float)
    t = np.ascontiguousarray(t, dtype=float)
    q, qd = np.empty((len(t), q_rows.shape[1])), np.empty((len(t), q_rows.shape[1]))
    hermite_into(t_rows, q_rows, t, q, qd)
    return q, qd


def hermite_reference(t_rows: np.ndarray, q_rows: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(q, q̇) at the times ``t`` of the cubic Hermite spline through the rows (slopes: central differences); times
    outside the rows hold the end rows at rest."""
    h = t_rows[1] - t_rows[0]
    slope = np.gradient(q_rows, h, axis=0)
    slope[0] = slope[-1] = 0.0
    tc = np.clip(t, t_rows[0], t_rows[-1])
    k = np.clip(((tc - t_rows[0]) / h).astype(int), 0, len(t_rows) - 2)
    s = ((tc - t_rows[k]) / h)[:, None]
    p0, p1, m0, m1 = q_rows[k], q_rows[k + 1], slope[k] * h, slope[k + 1] * h
    s2, s3 = s * s, s * s * s
    q = (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * m1
    qd = ((6 * s2 - 6 * s) * p0 + (3 * s2 - 4 * s + 1) * m0 + (-6 * s2 + 6 * s) * p1 + (3 * s2 - 2 * s) * m1) / h
    inside = ((t >= t_rows[0]) & (t <= t_rows[-1]))[:, None]
    return q, np.where(inside, qd, 0.0)


class StrappedWearer(CoupledWearer):
    """The person strapped into the exo (see the module docstring; ``wearer="strapped"``, ExoArm-v1's): ``reset``
    draws and straps them in, ``active_torque(k, q, q̇)`` is their motor control at substep k, ``couple`` applies
    the couplings."""

    name = "strapped"
    mode = "strapped"  # the compiled loop's strapped twin (``compiled_tables``)

    def configure(self, options: Mapping[str, Any]) -> StrappedConfig:
        config = StrappedConfig.from_options(options)
        reason = nonlinear_couplings_reason(config.body)  # the grasp's slip, the straps' stiffening: Python only
        if reason is not None:
            self.python_only_reason = reason
        return config

    def compose(self, path: str) -> mujoco.MjModel:
        self.strapped = compose_strapped(path)
        return self.strapped.model

    def attach(self, env: Any) -> None:
        super().attach(env)
        m, idx = self.model, self.index
        self._nominal = NominalHuman(m, idx)
        if m.ngravcomp == 0:
            raise ValueError("the model has no body with gravity compensation (compose it with compose_strapped)")
        m.jnt_actgravcomp[idx.human_joints] = 1  # the gravity support counts in the person's joint torque
        m.jnt_actfrclimited[idx.human_joints] = 1
        self._bodies = np.array([idx.human_bodies[s] for s in ("upper_arm", "forearm", "hand")])

    def _write_body(self, p: StrappedParams) -> None:
        apply_params(self.model, self.index, p, self._nominal, self._scratch)

    def _write_motor(self, motor: MotorParams, p: StrappedParams, voluntary: bool) -> None:
        m, idx = self.model, self.index
        if voluntary:
            motor.passive_comp = p.joint_stiffness.copy()
        m.body_gravcomp[self._bodies] = motor.gravity_support
        m.actuator_ctrlrange[idx.human_actuators] = np.stack([-motor.strength, motor.strength], axis=1)
        m.jnt_actfrcrange[idx.human_joints] = np.stack([-motor.strength, motor.strength], axis=1)
        # the couplings that can let go (None: off), their grip scaled by this person's strength, no slip yet
        self.law = coupling_law(p, idx, float(motor.strength[0] / STRENGTH_MALE[0]))

    def _strap_in(self, q_exo: np.ndarray, data: mujoco.MjData) -> np.ndarray:
        return strap_in(self.model, data, self.index, q_exo, self._sites, ik=not self.strapped.bundled)

    def _intended(
        self, traj: PoseTrajectory, delay: float, q0_exo: np.ndarray, q_h0: np.ndarray, t: np.ndarray, data: Any
    ) -> tuple[np.ndarray, np.ndarray]:
        idx, s = self.index, self._scratch
        duration = float(t[-1]) if len(t) else 0.0
        rows = np.arange(int(np.ceil((duration + abs(delay)) / IK_DT)) + 2) * IK_DT - max(delay, 0.0)
        if np.any(idx.exo_joint_by_human >= 0):  # the exo makes (some of) the person's motions
            site = int(idx.exo_sites[list(idx.couplings).index("handle")])
            q_exo = clik_table(
                self.model, s, idx.exo_qpos, idx.exo_dof, site, traj, rows, q0_exo, self.exo_lower, self.exo_upper
            )
            has = idx.exo_joint_by_human >= 0
            q_rows = np.repeat(q_h0[None, :], len(rows), axis=0)
            q_rows[:, has] = q_exo[:, idx.exo_joint_by_human[has]]
            q_rows = np.clip(q_rows, self.lower, self.upper)
        else:
            s.qpos[idx.exo_qpos] = q0_exo
            site = int(idx.human_sites[list(idx.couplings).index("handle")])
            q_rows = clik_table(
                self.model, s, idx.human_qpos, idx.human_dof, site, traj, rows, q_h0, self.lower, self.upper
            )
        # the person intends x(t − delay): the table's row r holds the pose at rows[r] + delay
        return hermite(rows + delay, q_rows, t)

    def active_torque(self, k: int, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The person's active joint torques at substep k (the reference of the compiled loop's twin), clipped to
        their strength."""
        mp = self.motor
        tau = motor_torque(
            mp.stiffness,
            mp.damping,
            self.q_int[k],
            self.qd_int[k],
            q,
            qd,
            self.dist[k],
            mp.passive_comp,
            mp.spastic_gain,
            mp.spastic_threshold,
        )
        return np.clip(tau, -mp.strength, mp.strength)

    def drive(self, k: int, data: mujoco.MjData) -> None:
        idx = self.index
        data.ctrl[idx.human_actuators] = self.active_torque(k, data.qpos[idx.human_qpos], data.qvel[idx.human_dof])

    def at_cap(self, data: mujoco.MjData, rec: Any) -> bool:
        """A joint torque at the person's strength (``MotorParams.strength``, the actuators' range)."""
        tau = data.qfrc_actuator[self.index.human_dof]
        return bool((np.abs(tau) >= CAP_FRACTION * self.motor.strength).any())  # the method: np.any costs 3x

    def _body_summary(self) -> dict[str, Any]:
        p = self.params
        return {"sex": p.sex, "body_mass_kg": p.body_mass, "arm_mass_kg": float(np.sum(p.segment_mass))}

    def compiled_tables(self) -> StrappedWearer | None:
        """The wearer itself (the compiled loop's tables), or None when the couplings can let go
        (``python_only_reason`` says why)."""
        return None if nonlinear_couplings_reason(self.config.body) else self
