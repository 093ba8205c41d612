"""What the strapped-in wearers of v1 share (``CoupledWearer``): the person's arm as its own chain beside the exo,
coupled to it at an upper-arm cuff, a forearm cuff and the handle (``exo_gym.strapped.coupling``), drawn the same
way every episode (body and couplings, the intent, the motor control, tremor and noise) and reported the same way
(every coupling's wrench, its RMS and peak over the step, the person's torque).

The subclasses say how their arm is composed and moved: ``exo_gym.strapped.wearer.StrappedWearer`` (torque-driven
joints) and ``exo_gym.myoarm.wearer.MyoArmWearer`` (MyoSuite's muscles)."""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from exo_gym.human.intents import Intent, TaskLike, make_intent
from exo_gym.human.params import HumanParams
from exo_gym.strapped.compose import StrappedModel, exo_spec_v1
from exo_gym.strapped.coupling import CouplingLaw, apply_couplings
from exo_gym.strapped.motor import PASSIVE_INTENTS, MotorParams, disturbance_table, draw_motor
from exo_gym.strapped.params import StrappedParams, draw_params
from exo_gym.strapped.strap_in import HumanSites
from exo_gym.wearers.base import Wearer

if TYPE_CHECKING:
    from exo_gym.stepping import SubstepRecord
    from exo_gym.strapped.wearer import StrappedConfig


class CoupledWearer(Wearer):
    """A person strapped into the exo at couplings (see the module docstring). Subclasses implement ``configure``
    (the options), ``compose`` (setting ``strapped``), ``drive`` (the person's actuators at a substep) and the
    hooks of ``draw_person``; ``env.human`` is the wearer itself."""

    version = "v1"
    human_modes = ("intent",)
    strapped: StrappedModel

    def __init__(self, human: str = "intent", options: Mapping[str, Any] | None = None) -> None:
        if human != "intent":
            raise ValueError(
                f"human must be 'intent' with the strapped wearer (ExoArm-v1), got {human!r}; a passive wearer: "
                "human_options={'intent': 'relaxed'}"
            )
        super().__init__(human, options)
        self.config = self.configure(self.options)

    @abstractmethod
    def configure(self, options: Mapping[str, Any]) -> StrappedConfig:
        """The wearer's options (``human_options``) checked."""

    # -- the model -----------------------------------------------------------------------------------------------
    @abstractmethod
    def compose(self, path: str) -> mujoco.MjModel:
        """Compose the exo with the person's arm (setting ``strapped``, the model and its index)."""

    def exo_model(self, model: mujoco.MjModel, path: str, timestep: float) -> mujoco.MjModel:
        exo = exo_spec_v1(path)[0].compile()
        exo.opt.timestep = timestep
        return exo

    def n_exo(self, model: mujoco.MjModel) -> int:
        return int(self.strapped.index.n_exo)

    def attach(self, env: Any) -> None:
        """The fields both arms have: the composed model and its index, the person's sites and a scratch
        ``MjData``, the intent model, this episode's (still empty) draws and tables, the joint ranges."""
        self.model = self.strapped.model
        self.index = idx = self.strapped.index
        m = self.model
        self._sites = HumanSites(m, idx)
        self._scratch = mujoco.MjData(m)
        passive = self.config.intent in PASSIVE_INTENTS
        self.intent_model = None if passive else make_intent(self.config.intent, self.config.intent_options)
        self.params = StrappedParams()
        self.motor = MotorParams()
        self.K = np.zeros((len(idx.couplings), 6))
        self.D = np.zeros((len(idx.couplings), 6))
        self.law: CouplingLaw | None = None  # the couplings that can let go (the subclasses' ``_write_motor``)
        self.q_int = np.zeros((1, 7))
        self.qd_int = np.zeros((1, 7))
        self.dist = np.zeros((1, 7))
        self.lower, self.upper = m.jnt_range[idx.human_joints].T.copy()
        self.exo_lower, self.exo_upper = m.jnt_range[idx.exo_qpos].T.copy()
        self.couplings = self.measured_couplings = tuple(idx.couplings)
        self.coupling_sites = tuple(int(x) for x in idx.exo_sites)
        self.handle_coupling = list(idx.couplings).index("handle")
        self._exo_range = env.controller_model.jnt_range.T

    # -- reset ---------------------------------------------------------------------------------------------------
    def reset(
        self, rng: np.random.Generator, task: Any, data: mujoco.MjData, noise: float, n_substeps: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """The exo's start as v0's (its n joints), the task, then the person strapped in there, at rest."""
        n, s = self.strapped.index.n_exo, noise
        lo, hi = self._exo_range
        q_exo = np.clip(task.sample_qpos(rng) + rng.uniform(-s, s, size=n), lo, hi)
        qd_exo = rng.uniform(-s, s, size=n)
        task.reset(rng, q_exo)
        self.draw_person(rng, task, q_exo, data, n_substeps)
        qpos, qvel = data.qpos.copy(), np.zeros(self.model.nv)
        qvel[:n] = qd_exo
        return qpos, qvel

    def draw_person(
        self, rng: np.random.Generator, task: TaskLike, q0_exo: np.ndarray, data: mujoco.MjData, n_substeps: int
    ) -> np.ndarray:
        """Draw this episode's person (body and couplings, then the intent, then the motor control), write them into
        the model, strap them in at the exo's start angles ``q0_exo`` (``data`` is left in that state) and tabulate
        the intended joint motion and the disturbance at the ``n_substeps`` substeps. Returns the person's start
        angles (7,)."""
        cfg, idx = self.config, self.index
        p = draw_params(rng, idx, cfg.body)
        self._write_body(p)
        intent_name, hp = cfg.intent, HumanParams(mode="strapped")
        intent: Intent | None = None
        if self.intent_model is not None:
            intent = self.intent_model.choose(rng)
            intent_name = intent.name
            intent.draw(rng, hp)
        motor = draw_motor(rng, cfg.motor, intent_name, p.sex)
        motor.time_shift = hp.time_shift
        self._write_motor(motor, p, intent is not None)
        q_h0 = self._strap_in(q0_exo, data)
        t = np.arange(n_substeps) * float(self.model.opt.timestep)
        if intent is None:
            self.q_int = np.repeat(q_h0[None, :], n_substeps, axis=0)
            self.qd_int = np.zeros((n_substeps, 7))
        else:
            trajectory, delay = intent.motion(rng, task, q0_exo, hp)
            self.q_int, self.qd_int = self._intended(trajectory, delay, q0_exo, q_h0, t, data)
        self.dist = self._joint_order(
            disturbance_table(
                t,
                motor.noise_freqs,
                motor.noise_phases,
                motor.noise_amps,
                motor.tremor_amp,
                motor.tremor_freq,
                motor.tremor_phase,
            )
        )
        self.params, self.motor = p, motor
        self.K, self.D = p.rows(idx)
        self._settle(data)
        return q_h0

    @abstractmethod
    def _write_body(self, p: StrappedParams) -> None:
        """Write the drawn body and misalignment into the model."""

    @abstractmethod
    def _write_motor(self, motor: MotorParams, p: StrappedParams, voluntary: bool) -> None:
        """Write the drawn motor control into the model or the wearer, before the strap-in."""

    @abstractmethod
    def _strap_in(self, q_exo: np.ndarray, data: mujoco.MjData) -> np.ndarray:
        """Strap the person in at the exo's angles ``q_exo``; returns their start angles (7,)."""

    @abstractmethod
    def _intended(
        self, traj: Any, delay: float, q0_exo: np.ndarray, q_h0: np.ndarray, t: np.ndarray, data: mujoco.MjData
    ) -> tuple[np.ndarray, np.ndarray]:
        """The intended joint motion (q, q̇) at the substeps' times ``t``."""

    def _joint_order(self, table: np.ndarray) -> np.ndarray:
        """A table of the exo's joint order in the person's (default: the same)."""
        return table

    def _settle(self, data: mujoco.MjData) -> None:
        """After the draws: put the person's actuators in their start state (default: nothing)."""

    # -- every substep and step ----------------------------------------------------------------------------------
    @abstractmethod
    def drive(self, k: int, data: mujoco.MjData) -> None:
        """Set the person's actuators at substep ``k``."""

    def couple(self, data: mujoco.MjData) -> np.ndarray:
        """Add every coupling's wrench to ``data.qfrc_applied`` (zeroed by the caller) and return them (nc, 6): what
        the person applies on the exo at each exo coupling site (world frame, moment about the site); by the
        episode's ``CouplingLaw`` when the options turn the grasp's limit or the straps' stiffening on."""
        return apply_couplings(self.model, data, self.index, self.K, self.D, self.law)

    def substep(self, k: int, data: mujoco.MjData, pos: np.ndarray, quat: np.ndarray, rec: SubstepRecord) -> np.ndarray:
        """The person's actuators, the couplings into ``qfrc_applied``; records the couplings' wrenches (and their
        squares, for the step's RMS); returns the handle coupling's wrench."""
        self.drive(k, data)
        wrenches = self.couple(data)
        rec.interaction = wrenches
        rec.interaction_sq = rec.interaction_sq + wrenches * wrenches
        rec.interaction_peak = np.maximum(rec.interaction_peak, np.sqrt(np.sum(wrenches[:, :3] ** 2, axis=1)))
        rec.interaction_substeps += 1
        return wrenches[self.handle_coupling].copy()

    def interaction(self, rec: SubstepRecord) -> np.ndarray:
        return rec.interaction

    def joint_torque(self, data: mujoco.MjData) -> np.ndarray:
        """(7,) the person's torque on their joints in the last substep (``info["human_torque"]``)."""
        return data.qfrc_actuator[self.index.human_dof]  # indexing by an array already copies

    def info(self, info: dict[str, Any], data: mujoco.MjData, rec: SubstepRecord) -> None:
        names = self.measured_couplings
        rms = np.sqrt(rec.interaction_sq / max(rec.interaction_substeps, 1))
        # the rows of one copy (the record not shared), the peaks as Python floats: the same values, fewer calls
        info["interaction_wrench"] = dict(zip(names, rec.interaction.copy(), strict=False))
        info["interaction_rms"] = dict(zip(names, rms, strict=False))
        info["interaction_peak"] = dict(zip(names, rec.interaction_peak.tolist(), strict=False))
        info["human_torque"] = self.joint_torque(data)
        if self.law is not None and self.law.grasp is not None:
            info["grasp_slip"] = self.law.info()

    def summary(self) -> dict[str, Any]:
        """The drawn person in a few numbers (``info["human"]`` of reset)."""
        p, mp = self.params, self.motor
        return {
            "wearer": self.name,
            "intent": mp.intent,
            "time_shift_s": mp.time_shift,
            **self._body_summary(),
            "shoulder_misalignment_mm": 1e3 * float(np.linalg.norm(p.shoulder_offset)),
            "elbow_misalignment_mm": 1e3 * float(np.linalg.norm(p.elbow_offset)),
            **self._strap_summary(),
            "gravity_support": mp.gravity_support,
            "couplings": list(self.index.couplings),
        }

    def _body_summary(self) -> dict[str, Any]:
        """The summary's keys of the person's body."""
        return {}

    def _strap_summary(self) -> dict[str, Any]:
        """The summary's keys of the strap-in."""
        return {}
