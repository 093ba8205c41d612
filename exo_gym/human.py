"""The simulated wearer (DESIGN.md section 2), an object the env composes (dm_control style).

Two parts, both drawn per episode from the env's ``np_random`` (a ``numpy.random.Generator`` passed in; no
global RNG):

**Payload.** The wearer's upper arm, forearm and hand are the jointless bodies ``human_upper_arm``,
``human_forearm`` and ``human_hand`` of the MJCF, fixed to the exo's upper-arm, forearm and handle links
(their local z axis is the segment's long axis, their origin the proximal joint). At reset their
``body_mass``, ``body_ipos`` and ``body_inertia`` are written from de Leva (1996, Table 4): segment mass =
mass fraction × body mass (body mass uniform in 47–100 kg, sex male/female with probability ½), CoM at the
de Leva fraction of the segment length from the proximal joint, segment length = de Leva's mean length for
the sex × U(0.9, 1.1) (±10 %), and the principal moments of inertia about the CoM from de Leva's radii of
gyration (sagittal → local x, transverse → local y, longitudinal → local z): I = m (r·L)².
``mujoco.mj_setConst`` is called afterwards. The original model values are kept and restored for
``mode="none"`` (where the payload is removed: zero mass) and on ``restore_model``.

**Intent wrench** at the handle (world frame, about the handle point):

    f = K_h (p_h − p) + B_h (v_h − v) + tremor(t) + noise_f(t),      ‖f‖ ≤ max_force
    n = K_w 2 e_o(Q_h, Q) + B_w (ω_h − ω) + noise_n(t),              ‖n‖ ≤ max_torque

where (p_h, Q_h, v_h, ω_h) is the motion the person intends: the desired trajectory delayed by a reaction
lag of 150–250 ms ("follow"), advanced by a lead of 0–300 ms ("lead"), or the person's own independent
minimum-jerk (quintic) reach through waypoints drawn like the task's ("reach"). e_o is the paper's eq. (38)
(≈ ½ rotation vector, hence the factor 2 so K_w is in N·m/rad). The tremor is a sinusoid of 8–12 Hz and
0.1–0.5 N amplitude along a random unit direction; the band-limited noise is, per axis, a sum of
``n_noise_sines`` sinusoids with frequencies uniform in 1–5 Hz and random phases, scaled to a vector RMS of
0.5–3 N (force) and 0.02–0.1 N·m (torque). Everything is drawn at reset, so the wrench is a deterministic
function of time and state given the draw.

Modes: ``"none"`` (no payload, zero wrench), ``"passive"`` (payload only, zero wrench), ``"intent"``
(payload + wrench; the default).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields

import mujoco
import numpy as np

from controllers.rotations import orientation_error
from controllers.trajectory import CartesianTarget, PoseTrajectory, SampledTrajectory

HUMAN_MODES = ("none", "passive", "intent")
INTENT_KINDS = ("follow", "lead", "reach")
SEGMENTS = ("upper_arm", "forearm", "hand")
SEGMENT_BODIES = ("human_upper_arm", "human_forearm", "human_hand")

# de Leva (1996), Table 4 (adjustments of Zatsiorsky-Seluyanov). Per sex, per segment (upper arm, forearm,
# hand): mass fraction of body mass, CoM from the proximal joint as a fraction of segment length, radii of
# gyration (sagittal, transverse, longitudinal) as fractions of segment length, mean segment length (m).
DE_LEVA: dict[str, dict[str, np.ndarray]] = {
    "male": {
        "mass_fraction": np.array([0.0271, 0.0162, 0.0061]),
        "com_fraction": np.array([0.5772, 0.4574, 0.7900]),
        "gyration": np.array([[0.285, 0.269, 0.158], [0.276, 0.265, 0.121], [0.628, 0.513, 0.401]]),
        "length": np.array([0.2817, 0.2689, 0.0862]),
    },
    "female": {
        "mass_fraction": np.array([0.0255, 0.0138, 0.0056]),
        "com_fraction": np.array([0.5754, 0.4559, 0.7474]),
        "gyration": np.array([[0.278, 0.260, 0.148], [0.261, 0.257, 0.094], [0.531, 0.454, 0.335]]),
        "length": np.array([0.2751, 0.2643, 0.0780]),
    },
}


@dataclass(frozen=True)
class HumanConfig:
    """Ranges the human is drawn from (DESIGN.md section 2). Pass overrides as ``human_options``."""

    # Default "follow" (calibrated, issue 4): the wearer follows the exo's motion with a 150–250 ms reaction
    # lag, the paper's scenario; with VDC-NAL and the paper's gains the RMS handle force is ~7 N (DESIGN.md:
    # 5–20 N while tracking). "reach" (an independent reach toward another target) stays available, but it
    # is a conflict, not tracking: it drives the force to the 50 N clip (RMS ~45 N) and is not in the default.
    # "random" draws uniformly over INTENT_KINDS (reach included).
    intent: str = "follow"  # "random" (uniform over INTENT_KINDS) or one of INTENT_KINDS
    body_mass_range: tuple[float, float] = (47.0, 100.0)
    segment_length_scale: tuple[float, float] = (0.9, 1.1)
    stiffness_range: tuple[float, float] = (100.0, 1000.0)  # N/m
    damping_range: tuple[float, float] = (5.0, 40.0)  # N·s/m
    wrist_stiffness_range: tuple[float, float] = (0.5, 3.0)  # N·m/rad
    wrist_damping_range: tuple[float, float] = (0.02, 0.1)  # N·m·s/rad
    lag_range: tuple[float, float] = (0.15, 0.25)  # s, "follow"
    lead_range: tuple[float, float] = (0.0, 0.3)  # s, "lead"
    tremor_freq_range: tuple[float, float] = (8.0, 12.0)  # Hz
    tremor_amp_range: tuple[float, float] = (0.1, 0.5)  # N
    noise_band: tuple[float, float] = (1.0, 5.0)  # Hz
    noise_rms_range: tuple[float, float] = (0.5, 3.0)  # N (vector RMS)
    noise_torque_rms_range: tuple[float, float] = (0.02, 0.1)  # N·m (vector RMS)
    n_noise_sines: int = 8
    max_force: float = 50.0  # N, bound on ‖f‖
    max_torque: float = 3.0  # N·m, bound on ‖n‖

    def __post_init__(self) -> None:
        if self.intent not in ("random", *INTENT_KINDS):
            raise ValueError(f"human intent must be 'random' or one of {INTENT_KINDS}, got {self.intent!r}")
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name.endswith("_range") or f.name in ("segment_length_scale", "noise_band"):
                if len(v) != 2 or not (0.0 <= v[0] <= v[1]) or not np.all(np.isfinite(v)):
                    raise ValueError(f"human option {f.name} must be (lo, hi) with 0 <= lo <= hi, got {v}")
        if self.n_noise_sines < 1:
            raise ValueError(f"human option n_noise_sines must be >= 1, got {self.n_noise_sines}")
        if not (self.max_force > 0.0 and self.max_torque > 0.0):
            raise ValueError(f"max_force and max_torque must be > 0, got {self.max_force}, {self.max_torque}")


@dataclass
class HumanParams:
    """One episode's draw (all SI units)."""

    mode: str
    sex: str = "male"
    body_mass: float = 0.0
    segment_length: np.ndarray = field(default_factory=lambda: np.zeros(3))
    segment_mass: np.ndarray = field(default_factory=lambda: np.zeros(3))
    segment_com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    segment_inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    intent: str = "none"
    time_shift: float = 0.0  # s; > 0 the person lags the desired motion, < 0 leads it
    stiffness: float = 0.0
    damping: float = 0.0
    wrist_stiffness: float = 0.0
    wrist_damping: float = 0.0
    tremor_freq: float = 0.0
    tremor_amp: float = 0.0
    tremor_dir: np.ndarray = field(default_factory=lambda: np.zeros(3))
    tremor_phase: float = 0.0
    noise_rms: float = 0.0
    noise_torque_rms: float = 0.0
    noise_freqs: np.ndarray = field(default_factory=lambda: np.zeros((6, 1)))
    noise_phases: np.ndarray = field(default_factory=lambda: np.zeros((6, 1)))
    noise_amps: np.ndarray = field(default_factory=lambda: np.zeros(6))

    def summary(self) -> dict[str, float | str]:
        """Scalar summary for the reset ``info``."""
        d = asdict(self)
        out: dict[str, float | str] = {k: d[k] for k in ("mode", "sex", "intent")}
        for k in ("body_mass", "time_shift", "stiffness", "damping", "wrist_stiffness", "wrist_damping",
                  "tremor_freq", "tremor_amp", "noise_rms", "noise_torque_rms"):
            out[k] = float(d[k])
        for i, s in enumerate(SEGMENTS):
            out[f"{s}_mass"] = float(self.segment_mass[i])
            out[f"{s}_length"] = float(self.segment_length[i])
        return out


class Human:
    """The wearer: payload writer and intent-wrench generator."""

    def __init__(self, model: mujoco.MjModel, mode: str = "intent", config: HumanConfig | None = None) -> None:
        if mode not in HUMAN_MODES:
            raise ValueError(f"human must be one of {HUMAN_MODES}, got {mode!r}")
        self.model = model
        self.mode = mode
        self.config = config or HumanConfig()
        self._intended_table: SampledTrajectory | None = None
        self._disturbance_table: np.ndarray | None = None
        ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in SEGMENT_BODIES]
        if min(ids) < 0:
            missing = [b for b, i in zip(SEGMENT_BODIES, ids, strict=True) if i < 0]
            raise ValueError(f"model lacks the human payload bodies {missing}")
        self.body_ids = np.array(ids)
        self._orig = {
            "body_mass": model.body_mass[self.body_ids].copy(),
            "body_ipos": model.body_ipos[self.body_ids].copy(),
            "body_iquat": model.body_iquat[self.body_ids].copy(),
            "body_inertia": model.body_inertia[self.body_ids].copy(),
        }
        self._scratch = mujoco.MjData(model)
        self.params = HumanParams(mode=mode)
        self._desired: Callable[[float], CartesianTarget] | None = None
        self._own_plan: PoseTrajectory | None = None
        self._zero = np.zeros(6)

    # --- model payload -------------------------------------------------------------------------------
    def restore_model(self) -> None:
        """Put back the payload values the MJCF had."""
        for k, v in self._orig.items():
            getattr(self.model, k)[self.body_ids] = v
        mujoco.mj_setConst(self.model, self._scratch)

    def _write_payload(self, p: HumanParams) -> None:
        m = self.model
        for i, b in enumerate(self.body_ids):
            m.body_mass[b] = p.segment_mass[i]
            m.body_ipos[b] = (0.0, 0.0, p.segment_com[i])
            m.body_iquat[b] = (1.0, 0.0, 0.0, 0.0)
            m.body_inertia[b] = p.segment_inertia[i]
        mujoco.mj_setConst(m, self._scratch)

    # --- reset -------------------------------------------------------------------------------------
    def reset(
        self,
        rng: np.random.Generator,
        desired: Callable[[float], CartesianTarget] | None = None,
        plan_own_reach: Callable[[np.random.Generator], PoseTrajectory] | None = None,
        desired_trajectory: PoseTrajectory | None = None,
        n_substeps: int | None = None,
    ) -> HumanParams:
        """Draw this episode's human and write the payload into the model.

        ``desired(t)`` is the task's desired motion; ``plan_own_reach(rng)`` makes the person's own quintic
        reach (used when the intent is "reach"). With ``desired_trajectory`` (the PoseTrajectory behind
        ``desired``) and ``n_substeps``, the intended motion and the tremor/noise are tabulated at every physics
        substep t_k = k·timestep of the episode (the same numbers, computed once instead of every substep).
        """
        cfg = self.config
        p = HumanParams(mode=self.mode)
        if self.mode == "none":
            p.segment_length = DE_LEVA["male"]["length"].copy()
            p.segment_com = DE_LEVA["male"]["com_fraction"] * p.segment_length
            self._write_payload(p)  # zero mass and inertia: no payload
            self.params = p
            return p
        p.sex = "male" if rng.random() < 0.5 else "female"
        table = DE_LEVA[p.sex]
        p.body_mass = float(rng.uniform(*cfg.body_mass_range))
        p.segment_length = table["length"] * rng.uniform(*cfg.segment_length_scale, size=3)
        p.segment_mass = table["mass_fraction"] * p.body_mass
        p.segment_com = table["com_fraction"] * p.segment_length
        p.segment_inertia = p.segment_mass[:, None] * (table["gyration"] * p.segment_length[:, None]) ** 2
        self._write_payload(p)
        if self.mode == "intent":
            p.intent = cfg.intent if cfg.intent != "random" else INTENT_KINDS[int(rng.integers(len(INTENT_KINDS)))]
            if p.intent == "follow":
                p.time_shift = float(rng.uniform(*cfg.lag_range))
            elif p.intent == "lead":
                p.time_shift = -float(rng.uniform(*cfg.lead_range))
            p.stiffness = float(rng.uniform(*cfg.stiffness_range))
            p.damping = float(rng.uniform(*cfg.damping_range))
            p.wrist_stiffness = float(rng.uniform(*cfg.wrist_stiffness_range))
            p.wrist_damping = float(rng.uniform(*cfg.wrist_damping_range))
            p.tremor_freq = float(rng.uniform(*cfg.tremor_freq_range))
            p.tremor_amp = float(rng.uniform(*cfg.tremor_amp_range))
            u = rng.normal(size=3)
            p.tremor_dir = u / np.linalg.norm(u)
            p.tremor_phase = float(rng.uniform(0.0, 2.0 * np.pi))
            n = cfg.n_noise_sines
            p.noise_rms = float(rng.uniform(*cfg.noise_rms_range))
            p.noise_torque_rms = float(rng.uniform(*cfg.noise_torque_rms_range))
            p.noise_freqs = rng.uniform(*cfg.noise_band, size=(6, n))
            p.noise_phases = rng.uniform(0.0, 2.0 * np.pi, size=(6, n))
            # n unit sinusoids have RMS sqrt(n/2); split the vector RMS equally over the 3 axes.
            per_axis = np.array([p.noise_rms] * 3 + [p.noise_torque_rms] * 3) / np.sqrt(3.0)
            p.noise_amps = per_axis / np.sqrt(n / 2.0)
            self._desired = desired
            self._own_plan = None
            if p.intent == "reach":
                if plan_own_reach is None:
                    raise ValueError("intent 'reach' needs plan_own_reach")
                self._own_plan = plan_own_reach(rng)
            elif desired is None:
                raise ValueError(f"intent {p.intent!r} needs the desired motion")
        self.params = p
        self._intended_table = None
        self._disturbance_table = None
        if self.mode == "intent" and n_substeps is not None:
            dt = float(self.model.opt.timestep)
            if self._own_plan is not None:
                self._intended_table = SampledTrajectory(self._own_plan, dt, n_substeps)
            elif desired_trajectory is not None:
                self._intended_table = SampledTrajectory(desired_trajectory, dt, n_substeps, shift=p.time_shift)
            self._disturbance_table = self.disturbance(np.arange(n_substeps) * dt)
        return p

    # --- wrench ------------------------------------------------------------------------------------
    def intended(self, t: float) -> CartesianTarget:
        """The motion the person intends at time t."""
        if self._intended_table is not None:
            return self._intended_table.sample(t)
        if self._own_plan is not None:
            return self._own_plan.sample(t)
        assert self._desired is not None
        return self._desired(t - self.params.time_shift)

    def disturbance(self, t: float | np.ndarray) -> np.ndarray:
        """Tremor + band-limited noise, [f; n] (6,) at time t (or (len(t), 6) for an array of times)."""
        p = self.params
        t_arr = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.zeros((t_arr.size, 6))
        if self.mode != "intent":
            return out[0] if np.ndim(t) == 0 else out
        arg = 2.0 * np.pi * p.noise_freqs[None, :, :] * t_arr[:, None, None] + p.noise_phases[None, :, :]
        out[:] = p.noise_amps * np.sin(arg).sum(axis=2)
        tremor = p.tremor_amp * np.sin(2.0 * np.pi * p.tremor_freq * t_arr + p.tremor_phase)
        out[:, :3] += tremor[:, None] * p.tremor_dir
        return out[0] if np.ndim(t) == 0 else out

    def _disturbance_at(self, t: float) -> np.ndarray:
        table = self._disturbance_table
        if table is not None:
            k = int(round(t / self.model.opt.timestep))
            if 0 <= k < len(table) and abs(k * self.model.opt.timestep - t) <= 1e-9 * self.model.opt.timestep:
                return table[k]
        return self.disturbance(t)

    def wrench(self, t: float, pos: np.ndarray, quat: np.ndarray, twist: np.ndarray) -> np.ndarray:
        """The wrench [f; n] (world frame, about the handle point) for handle pose (pos, quat), twist [v; ω]."""
        if self.mode != "intent":
            return self._zero.copy()
        p, cfg = self.params, self.config
        h = self.intended(t)
        w = self._disturbance_at(t)
        f = p.stiffness * (h.pos - pos) + p.damping * (h.twist[:3] - twist[:3]) + w[:3]
        e_o = orientation_error(h.quat, quat)
        n = 2.0 * p.wrist_stiffness * e_o + p.wrist_damping * (h.twist[3:] - twist[3:]) + w[3:]
        fn, nn = math.sqrt(float(f @ f)), math.sqrt(float(n @ n))
        if fn > cfg.max_force:
            f *= cfg.max_force / fn
        if nn > cfg.max_torque:
            n *= cfg.max_torque / nn
        return np.concatenate([f, n])
