"""The leading wearer (``wearer="leading"``): the strapped wearer (``exo_gym.strapped.wearer.StrappedWearer``: the
same arm, body, couplings, misalignment, strap-in and impedance draws) moving on their own
(``exo_gym.leading.movements``, ``redundancy``) with the adaptive torque law of ``exo_gym.leading.person``, and
beside every episode the same person's free arm (``exo_gym.leading.free_arm``) and
misalignment floor (``exo_gym.leading.floor``).

Draws at reset, every one from the env's ``np_random``, in this order: the leading person's parameters
(``draw_person_params``), the movement plan (``draw_plan``: rest posture first), the task's reset at the rest
posture (its draws are not used by the leading tasks but keep the task's state defined), then the strapped
wearer's body and couplings (``draw_params``) and motor control (``draw_motor``, intent ``reach``).

``human_options``: every key of the strapped wearer but ``intent``/``intent_options`` (``StrappedRanges``,
``MotorRanges``; ``gravity_support``, the start of the share ŝ, defaults to (1, 1) here: before their first
movement a person holds their own arm's whole weight at rest, so the free arm starts in equilibrium and the exo's
effect shows as the share's adaptation, not as a start-up sag), every field of ``MovementRanges`` and of
``PersonRanges``, and ``floor`` (bool, default True: compute the misalignment floor at reset).

The Python path only: ``compiled_tables()`` is None (``python_only_reason``)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import mujoco
import numpy as np

from exo_gym.human.intents import TaskLike
from exo_gym.leading.arm_alone import ArmAlone
from exo_gym.leading.floor import FloorRun, misalignment_floor
from exo_gym.leading.free_arm import FreeArmRun, cached, exo_path, run_key, simulate_free_arm
from exo_gym.leading.movements import MovementPlan, MovementRanges, draw_plan
from exo_gym.leading.person import (
    AdaptivePerson,
    PersonParams,
    PersonRanges,
    draw_person_params,
    dynamics_feedforward,
)
from exo_gym.leading.redundancy import NOMINAL_WEIGHTS, hand_targets, intended_path
from exo_gym.strapped.motor import MotorParams, MotorRanges, disturbance_table, draw_motor
from exo_gym.strapped.params import StrappedParams, StrappedRanges, draw_params
from exo_gym.strapped.wearer import StrappedWearer, hermite

LEADING_PYTHON_ONLY = (
    "the leading wearer (adaptive person, free arm, misalignment floor) runs on the Python path only; its compiled "
    "twin is exo-gym issue 31"
)
SPEED_FRACTION = 0.05
"""A movement starts and ends where the hand's speed crosses this fraction of its peak: 5 % (the drinking-task
protocol's phases start and end at 2 % of the peak velocity, Alt Murphy et al., JoVE 2018, on low-pass filtered
marker data; the simulated hand keeps its tremor and noise, whose speed reaches 2 % of a reach's peak)."""


def _pair(name: str, v: Any) -> tuple[float, float]:
    try:
        lo, hi = float(v[0]), float(v[1])
    except (TypeError, ValueError, IndexError):
        raise ValueError(f"human option {name} must be a pair (lo, hi) of numbers, got {v!r}") from None
    if len(v) != 2:
        raise ValueError(f"human option {name} must be a pair (lo, hi), got {v!r}")
    return lo, hi


@dataclass(frozen=True)
class LeadingConfig:
    """The leading wearer's options (see the module docstring)."""

    intent: str = "reach"  # the strapped wearer's attach builds this intent model; the leading person has their own
    intent_options: Mapping[str, Any] = field(default_factory=dict)
    body: StrappedRanges = field(default_factory=StrappedRanges)
    motor: MotorRanges = field(default_factory=lambda: MotorRanges(gravity_support=(1.0, 1.0)))
    movements: MovementRanges = field(default_factory=MovementRanges)
    person: PersonRanges = field(default_factory=PersonRanges)
    floor: bool = True

    @classmethod
    def from_options(cls, options: Mapping[str, Any] | None) -> LeadingConfig:
        opts = dict(options or {})
        groups = {
            "body": {f.name for f in fields(StrappedRanges)},
            "motor": {f.name for f in fields(MotorRanges)},
            "movements": {f.name for f in fields(MovementRanges)},
            "person": {f.name for f in fields(PersonRanges)},
        }
        allowed = set().union(*groups.values()) | {"floor"}
        unknown = sorted(set(opts) - allowed)
        if unknown:
            raise ValueError(f"unknown human_options {unknown} for the leading wearer; allowed: {sorted(allowed)}")
        plain = {"n_noise_sines", "n_movements", "condition", "elbow_spastic_threshold", "elbow_spastic_max"}

        def pick(group: str) -> dict[str, Any]:
            out: dict[str, Any] = {}
            for k in sorted(groups[group] & set(opts)):
                v = opts[k]
                out[k] = tuple(v) if k == "movements" else v if k in plain else _pair(k, v)
            return out

        motor = pick("motor")
        motor.setdefault("gravity_support", (1.0, 1.0))
        floor = opts.get("floor", True)
        if not isinstance(floor, bool | np.bool_):
            raise ValueError(f"human option floor must be True or False, got {floor!r}")
        return cls(
            body=StrappedRanges(**pick("body")),
            motor=MotorRanges(**motor),
            movements=MovementRanges(**pick("movements")),
            person=PersonRanges(**pick("person")),
            floor=bool(floor),
        )


class LeadingWearer(StrappedWearer):
    """The strapped person who leads (see the module docstring). After reset: ``plan``, ``person_params``,
    ``q_int``/``qd_int`` (the intended path at every substep), ``free`` (``FreeArmRun``), ``floor``
    (``FloorRun`` or None), ``person_exo`` (the torque law of the exo episode)."""

    name = "leading"
    python_only_reason = LEADING_PYTHON_ONLY
    config: LeadingConfig  # type: ignore[assignment]

    def configure(self, options: Mapping[str, Any]) -> LeadingConfig:  # type: ignore[override]
        return LeadingConfig.from_options(options)

    def attach(self, env: Any) -> None:
        super().attach(env)
        self.arm = ArmAlone(self.model, self.index)
        self.dt = float(self.model.opt.timestep)
        idx = self.index
        has = idx.exo_joint_by_human >= 0
        # the targets stay inside the person's and the exo's ranges (the exo must be able to follow)
        self.target_lower, self.target_upper = self.lower.copy(), self.upper.copy()
        self.target_lower[has] = np.maximum(self.lower[has], self.exo_lower[idx.exo_joint_by_human[has]])
        self.target_upper[has] = np.minimum(self.upper[has], self.exo_upper[idx.exo_joint_by_human[has]])
        self.plan = MovementPlan(rest=np.zeros(7))
        self.person_params = PersonParams()
        self.free: FreeArmRun | None = None
        self.intended_hand: tuple[np.ndarray, np.ndarray] = (np.zeros(1), np.zeros((1, 3)))
        self.floor: FloorRun | None = None
        self.person_exo: AdaptivePerson | None = None
        self._tau_dyn: np.ndarray = np.zeros((1, 7))
        self._g_ref: np.ndarray = np.zeros(7)
        self._clear_step_sums()

    def compiled_tables(self) -> None:
        return None

    # -- reset ---------------------------------------------------------------------------------------------------
    def reset(
        self, rng: np.random.Generator, task: Any, data: mujoco.MjData, noise: float, n_substeps: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """The person's parameters and movements, the exo at their rest posture (at rest), then the person. The
        env's ``reset_noise_scale`` is not used: the exo is strapped on at the person's drawn rest posture."""
        cfg, idx = self.config, self.index
        self.person_params = draw_person_params(rng, cfg.person, NOMINAL_WEIGHTS)
        self.plan = draw_plan(rng, cfg.movements, self.target_lower, self.target_upper, self.person_params.mt_scale)
        q_exo = exo_path(idx, self.plan.rest[None, :], np.zeros(idx.n_exo))[0]
        q_exo = np.clip(q_exo, self.exo_lower, self.exo_upper)
        task.reset(rng, q_exo)
        self.draw_person(rng, task, q_exo, data, n_substeps)
        return data.qpos.copy(), np.zeros(self.model.nv)

    def draw_person(
        self, rng: np.random.Generator, task: TaskLike, q0_exo: np.ndarray, data: mujoco.MjData, n_substeps: int
    ) -> np.ndarray:
        cfg, idx, pp = self.config, self.index, self.person_params
        p = draw_params(rng, idx, cfg.body)
        self._write_body(p)
        motor = draw_motor(rng, cfg.motor, "reach", p.sex)
        motor.strength = motor.strength * pp.strength_ratio
        self._write_motor(motor, p, True)
        q_h0 = self._strap_in(q0_exo, data)
        self.params, self.motor = p, motor
        self.K, self.D = p.rows(idx)
        self.arm.copy_from(self.model)
        hand_targets(self.arm, self.plan)
        t = np.arange(n_substeps) * self.dt
        weights = NOMINAL_WEIGHTS if pp.weights is None else pp.weights
        rows_t, rows_q, rows_x = intended_path(self.arm, self.plan, q_h0, weights, float(t[-1]))
        self.intended_hand = (rows_t, rows_x)
        self.q_int, self.qd_int = hermite(rows_t, rows_q, t)
        self.dist = disturbance_table(
            t,
            motor.noise_freqs,
            motor.noise_phases,
            motor.noise_amps,
            motor.tremor_amp,
            motor.tremor_freq,
            motor.tremor_phase,
        )
        key = run_key(
            self.arm.model.body_pos,
            self.arm.model.body_mass,
            self.arm.model.body_inertia,
            self.arm.model.body_ipos,
            self.arm.model.site_pos,
            self.arm.model.body_quat,
            self.arm.model.site_quat,
            self.arm.model.jnt_stiffness,
            self.arm.model.jnt_range,
            self.arm.model.dof_damping,
            rows_q,
            self.dist[:: max(1, n_substeps // 64)],
            motor.stiffness,
            motor.damping,
            motor.strength,
            [motor.gravity_support, pp.rate, pp.decay, pp.spastic_gain, pp.spastic_threshold, pp.spastic_max],
            [self.dt, n_substeps],
        )
        self._tau_dyn, self._g_ref = cached("ffwd", key, lambda: self._feedforward())  # type: ignore[misc]
        self.free = cached(  # type: ignore[assignment]
            "free", key, lambda: simulate_free_arm(self.arm, self.new_person(), q_h0, n_substeps)
        )
        self.floor = None
        if cfg.floor:
            free = self.free
            assert free is not None
            fkey = run_key(key, self.model.body_pos, self.model.site_pos, self.model.site_quat, self.K, q0_exo)
            lo, hi = self.exo_lower, self.exo_upper
            self.floor = cached(  # type: ignore[assignment]
                "floor", fkey, lambda: misalignment_floor(self.model, idx, self.K, free.q, self.dt, q0_exo, lo, hi)
            )
        self._floor_total = self.floor.total_at_substeps(n_substeps) if self.floor is not None else np.zeros(n_substeps)
        self.person_exo = self.new_person()
        self._hand_log: list[np.ndarray] = []
        self._clear_step_sums()
        return q_h0

    def _feedforward(self) -> tuple[np.ndarray, np.ndarray]:
        tau_dyn = dynamics_feedforward(self.arm, self.q_int, self.qd_int, self.dt)
        stride = max(1, len(self.q_int) // 200)
        g_ref = np.max(np.abs([self.arm.gravity(q) for q in self.q_int[::stride]]), axis=0)
        return tau_dyn, g_ref

    def new_person(self) -> AdaptivePerson:
        """A fresh torque law of this episode's person (ŝ = σ)."""
        return AdaptivePerson(
            self.arm,
            self.motor,
            self.person_params,
            self.q_int,
            self.qd_int,
            self._tau_dyn,
            self.dist,
            self._g_ref,
            self.dt,
        )

    def _write_motor(self, motor: MotorParams, p: StrappedParams, voluntary: bool) -> None:
        super()._write_motor(motor, p, voluntary)
        self.model.body_gravcomp[self._bodies] = 0.0  # the person's gravity feedforward is their own (ŝ ∘ g)

    # -- every substep -------------------------------------------------------------------------------------------
    def active_torque(self, k: int, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        assert self.person_exo is not None, "reset the env first"
        return self.person_exo.torque(k, q, qd)

    def drive(self, k: int, data: mujoco.MjData) -> None:
        idx = self.index
        tau = self.active_torque(k, data.qpos[idx.human_qpos], data.qvel[idx.human_dof])
        data.ctrl[idx.human_actuators] = tau
        free, floor = self.free, self.floor
        assert free is not None
        kk = min(k, len(free.torque) - 1)
        self._sum_effort += float(tau @ tau)
        self._sum_free += float(free.torque[kk] @ free.torque[kk])
        if floor is not None:
            self._sum_floor += float(self._floor_total[kk]) ** 2

    def substep(self, k: int, data: mujoco.MjData, pos: np.ndarray, quat: np.ndarray, rec: Any) -> np.ndarray:
        if rec.interaction_substeps == 0:
            self._clear_step_sums()
        return super().substep(k, data, pos, quat, rec)

    def _clear_step_sums(self) -> None:
        self._sum_effort = self._sum_free = self._sum_floor = 0.0

    # -- every step ----------------------------------------------------------------------------------------------
    def hand(self, data: mujoco.MjData) -> np.ndarray:
        """The person's hand point now (world, m)."""
        return data.site_xpos[int(self.index.human_sites[self.handle_coupling])].copy()

    def step_quantities(self, data: mujoco.MjData, rec: Any) -> dict[str, float]:
        """The step's leading quantities (the reward terms' inputs; all in ``info["leading"]``): RMS over the step's
        substeps of the person's joint torque ‖τ‖ (N·m) with the exo and on the free arm, of the couplings' force
        √Σ_c‖f_c‖² (N) and of the misalignment floor's; the hand's distance (m) and the joints' RMS deviation (rad)
        from the free arm now."""
        n = max(rec.interaction_substeps, 1)
        force_sq = float(rec.interaction_sq[:, :3].sum()) / n
        free = self.free
        assert free is not None
        k = min(rec.nsub, len(free.hand) - 1)
        hand = self.hand(data)
        self._hand_log.append(hand)
        q = data.qpos[self.index.human_qpos]
        return {
            "effort": float(np.sqrt(self._sum_effort / n)),
            "free_effort": float(np.sqrt(self._sum_free / n)),
            "force": float(np.sqrt(force_sq)),
            "floor_force": float(np.sqrt(self._sum_floor / n)) if self.floor is not None else float("nan"),
            "hand_deviation": float(np.linalg.norm(hand - free.hand[k])),
            "joint_deviation": float(np.sqrt(np.mean((q - free.q[k]) ** 2))),
        }

    def intent_deviation(self, hand: np.ndarray, dt: float) -> float:
        """m: the RMS distance of the hand rows ``hand`` (every ``dt`` from t = 0) from the person's intended hand
        path x_d(t) (the minimum-jerk path of ``redundancy.intended_path``)."""
        t_rows, x_rows = self.intended_hand
        t = np.arange(len(hand)) * dt
        x_d = np.stack([np.interp(t, t_rows, x_rows[:, i]) for i in range(3)], axis=1)
        return float(np.sqrt(np.mean(np.sum((hand - x_d) ** 2, axis=1))))

    def movement_times(self, hand: np.ndarray, dt: float) -> np.ndarray:
        """(m,) s: each movement's duration as the kinematic protocols measure it, from the hand's speed rising above
        ``SPEED_FRACTION`` (5 %) of the movement's peak speed to its first fall below it after the peak (the phase
        definitions of the drinking-task protocol, Alt Murphy et al., JoVE 2018; de los Reyes-Guzmán 2010), the
        hand rows ``hand`` every ``dt`` from t = 0 and each movement searched between its planned start and the
        next one's; nan if the speed does not fall back within that window."""
        plan, out = self.plan, np.full(len(self.plan.starts), np.nan)
        speed = np.linalg.norm(np.diff(hand, axis=0), axis=1) / dt
        t = (np.arange(len(speed)) + 0.5) * dt
        for i, t0 in enumerate(plan.starts):
            t1 = plan.starts[i + 1] if i + 1 < len(plan.starts) else np.inf
            win = np.flatnonzero((t >= t0 - 0.1) & (t < t1))
            if len(win) < 3:
                continue
            v = speed[win]
            peak = int(np.argmax(v))
            thr = SPEED_FRACTION * v[peak]
            before = np.flatnonzero(v[:peak] < thr)
            after = np.flatnonzero(v[peak:] < thr)
            if len(after) == 0:
                continue
            onset = before[-1] + 1 if len(before) else 0
            out[i] = t[win[peak + after[0]]] - t[win[onset]]
        return out

    def summary(self) -> dict[str, Any]:
        out = super().summary()
        pp, plan = self.person_params, self.plan
        out.update(
            {
                "wearer": self.name,
                "condition": pp.condition,
                "movements": list(plan.kinds),
                "movement_durations_s": plan.durations.tolist(),
                "adaptation_rate": pp.rate,
                "adaptation_decay": pp.decay,
                "strength_ratio": pp.strength_ratio,
                "elbow_spastic_gain": pp.spastic_gain,
            }
        )
        return out
