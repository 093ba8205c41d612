"""The strapped wearer's motor control (ExoArm-v1), in the person's own joint space (docs/design.md, "The strapped
wearer"):

    τ_h = K (q_int − q_h) + B (q̇_int − q̇_h) + d(t) + K_p q_h − τ_spastic(q̇_h),   clipped to the strength limits,

plus σ g_h(q_h), the share σ ∈ [0, 1] (``gravity_support``) of their own arm's weight the person holds, which
MuJoCo adds itself (``body_gravcomp`` = σ on the arm's bodies, routed through the joints' actuators so that the
strength limits bound the total). q_int is the intended joint motion: the intent's handle trajectory (``follow``,
``lead``, ``reach``, ``random`` of ``exo_gym.human.intents``) mapped to the person's joints by inverse kinematics
of their own arm; ``relaxed`` has no active torque (K = B = 0, σ = 0, no tremor or noise: the arm hangs in the
cuffs); a voluntary intent also cancels the person's own passive joint elasticity K_p q_h (springs at rest in the
zero pose; a person knows their own arm, as they hold its weight), so that their only mismatch with the exo is the
intent. ``spastic`` is a relaxed arm with a velocity-dependent resistance above a stretch-velocity threshold (the
rehabilitation case; Lance 1980's definition of spasticity):

    τ_spastic,j = k_s,j (|q̇_j| − v_th) sign(q̇_j)   for |q̇_j| > v_th, else 0.

K (and B = λ K, damping proportional to stiffness as in Tee et al. 2004), the tremor and the noise are drawn per
episode; the disturbance d(t) and the intended motion are tabulated at every physics substep at reset, so the
Python path and the compiled loop read the same table (``motor_torque`` and its numba twin
``exo_gym.compiled.motor.motor_torque_into`` hold the only per-substep arithmetic). The strength limits bound the
active torque (the motors' ``ctrlrange``) and the total with the gravity support (the joints' ``actuatorfrcrange``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from exo_gym.human.params import check_range

MOTOR_INTENTS = ("follow", "lead", "reach", "random", "relaxed", "spastic")
"""The person's motor-control modes in ExoArm-v1: the handle intents of ``exo_gym.human.intents`` and two more."""
PASSIVE_INTENTS = ("relaxed", "spastic")
"""The modes without a voluntary motion (no impedance toward an intended motion, no gravity support)."""


def motor_torque(  # noqa: PLR0913  # the operands of the torque law, as its numba twin takes them
    K: np.ndarray,
    B: np.ndarray,
    q_int: np.ndarray,
    qd_int: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    dist: np.ndarray,
    passive_comp: np.ndarray,
    spastic_gain: np.ndarray,
    spastic_threshold: float,
) -> np.ndarray:
    """The person's active joint torques (before the strength clip, without the gravity support): the reference
    of the numba twin, in the same operation order."""
    tau = K * (q_int - q) + B * (qd_int - qd) + dist + passive_comp * q
    over = np.abs(qd) - spastic_threshold
    return tau - np.where(over > 0.0, spastic_gain * over * np.sign(qd), 0.0)


def disturbance_table(  # noqa: PLR0913  # disturbance_table_reference's arguments
    ts: np.ndarray,
    freqs: np.ndarray,
    phases: np.ndarray,
    amps: np.ndarray,
    tremor_amp: np.ndarray,
    tremor_freq: float,
    tremor_phase: float,
) -> np.ndarray:
    """``disturbance_table_reference`` by its numba twin (``exo_gym.compiled.clik_kernel.disturbance_table_twin``,
    equal to round-off: tests/test_clik_table_twin.py) unless ``exo_gym.strapped.wearer.twins_problem`` gives a
    reason, then by the reference."""
    from exo_gym.strapped.wearer import twins_problem  # here: the wearer module imports this one

    if twins_problem() is not None:
        return disturbance_table_reference(ts, freqs, phases, amps, tremor_amp, tremor_freq, tremor_phase)
    from exo_gym.compiled.clik_kernel import disturbance_table_twin

    return disturbance_table_twin(ts, freqs, phases, amps, tremor_amp, tremor_freq, tremor_phase)


def disturbance_table_reference(
    ts: np.ndarray,
    freqs: np.ndarray,
    phases: np.ndarray,
    amps: np.ndarray,
    tremor_amp: np.ndarray,
    tremor_freq: float,
    tremor_phase: float,
) -> np.ndarray:
    """Tremor + band-limited noise in joint space at the times ``ts``: (len(ts), k) for k joints.

    ``freqs``, ``phases``: (k, m) sinusoids per joint; ``amps`` (k,) their per-joint amplitude; ``tremor_amp``
    (k,) the tremor's amplitude per joint (one 8–12 Hz oscillator, as physiological tremor is one rhythm
    projected on every joint)."""
    ts = np.asarray(ts, dtype=float)
    arg = 2.0 * np.pi * freqs[None, :, :] * ts[:, None, None] + phases[None, :, :]
    out = amps * np.sin(arg).sum(axis=2)
    tremor = np.sin(2.0 * np.pi * tremor_freq * ts + tremor_phase)
    return out + tremor[:, None] * tremor_amp


#: Baseline active joint stiffness near rest (N·m/rad), in the exo's joint order: shoulder flexion, abduction,
#: humeral rotation, elbow, pronation, wrist flexion, deviation (Davidson & Charles 2017, Ann. Biomed. Eng.
#: 45:1133–1147, after Drake & Charles 2014 for the forearm and wrist). During movement the stiffness grows with
#: the joint torque and co-contraction (Gomi & Osu 1998, J. Neurosci. 18:8965–8978; Bennett 1993), to 10–60
#: N·m/rad at the shoulder and elbow: ``stiffness_scale`` multiplies this vector.
STIFFNESS_BASE = np.array([10.8, 5.5, 7.5, 8.7, 0.76, 0.99, 2.92])
#: Maximal voluntary isometric joint torque of adult men (N·m), same order: shoulder, elbow and forearm from the
#: ranges of Holzbaur et al. 2007 (J. Biomech. 40:742–749) and Harbo et al. 2012, wrist flexion and deviation from
#: Delp et al. 1996 (J. Biomech. 29:1371–1375: 12.2 and 9.5–11.0 N·m). Women: ``FEMALE_STRENGTH`` × these
#: (men 1.5–2× women, Danneskiold-Samsøe et al. 2009).
STRENGTH_MALE = np.array([60.0, 55.0, 40.0, 70.0, 11.0, 12.0, 10.0])
FEMALE_STRENGTH = 0.55
#: Joints 0–3 (shoulder, elbow) are proximal, 4–6 (pronation, wrist) distal: the tremor, noise and spastic gains
#: of the distal joints are ``DISTAL_SCALE`` × the proximal ones (their lever and muscles are an order smaller).
N_PROXIMAL = 4
DISTAL_SCALE = 0.2
PROXIMAL = np.arange(7) < N_PROXIMAL


@dataclass(frozen=True)
class MotorRanges:
    """The ranges the person's motor control is drawn from per episode (sources in docs/design.md §8 and above)."""

    stiffness_scale: tuple[float, float] = (1.0, 4.0)  # × STIFFNESS_BASE (movement: 10–45 N·m/rad at the shoulder)
    damping_time: tuple[float, float] = (0.03, 0.08)  # s: B = λ K (Tee et al. 2004; λ = 0.05 s, Selen et al. 2009)
    gravity_support: tuple[float, float] = (0.0, 1.0)  # σ: share of their arm's weight the person holds
    strength_scale: tuple[float, float] = (0.75, 1.25)  # × STRENGTH_MALE (× FEMALE_STRENGTH for women)
    tremor_freq_range: tuple[float, float] = (8.0, 12.0)  # Hz, physiological tremor (Lakie et al. 2015: 6–12 Hz)
    tremor_amp_range: tuple[float, float] = (0.01, 0.1)  # N·m at the shoulder and elbow (hand 0.0015–0.035 g)
    noise_band: tuple[float, float] = (1.0, 5.0)  # Hz
    noise_rms_range: tuple[float, float] = (0.02, 0.1)  # N·m RMS per proximal joint (Harris & Wolpert 1998)
    n_noise_sines: int = 8
    spastic_threshold: tuple[float, float] = (0.35, 1.75)  # rad/s stretch-velocity threshold (20–100 °/s)
    spastic_gain: tuple[float, float] = (0.1, 1.0)  # N·m·s/rad above the threshold (McCrea et al. 2003)

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "n_noise_sines":
                continue
            check_range(f.name, getattr(self, f.name))
        if self.gravity_support[1] > 1.0:
            raise ValueError(f"human option gravity_support must lie in [0, 1], got {self.gravity_support}")
        if isinstance(self.n_noise_sines, bool) or not isinstance(self.n_noise_sines, int | np.integer):
            raise ValueError(f"human option n_noise_sines must be an integer, got {self.n_noise_sines!r}")
        if not 1 <= self.n_noise_sines <= 64:
            raise ValueError(f"human option n_noise_sines must be in 1…64, got {self.n_noise_sines}")


@dataclass
class MotorParams:
    """One episode's motor control of the person (SI units, joints in the exo's order)."""

    intent: str = "relaxed"
    time_shift: float = 0.0  # s, of the intended motion (> 0: a lag)
    stiffness: np.ndarray = field(default_factory=lambda: np.zeros(7))
    damping: np.ndarray = field(default_factory=lambda: np.zeros(7))
    gravity_support: float = 0.0
    strength: np.ndarray = field(default_factory=lambda: np.zeros(7))
    tremor_freq: float = 0.0
    tremor_phase: float = 0.0
    tremor_amp: np.ndarray = field(default_factory=lambda: np.zeros(7))
    noise_freqs: np.ndarray = field(default_factory=lambda: np.zeros((7, 1)))
    noise_phases: np.ndarray = field(default_factory=lambda: np.zeros((7, 1)))
    noise_amps: np.ndarray = field(default_factory=lambda: np.zeros(7))
    spastic_threshold: float = 0.0
    spastic_gain: np.ndarray = field(default_factory=lambda: np.zeros(7))
    passive_comp: np.ndarray = field(default_factory=lambda: np.zeros(7))  # K_p cancelled (voluntary intents)


def draw_motor(rng: np.random.Generator, r: MotorRanges, intent: str, sex: str) -> MotorParams:
    """Draw the motor control of an episode (always every draw, in this order, so the stream does not depend on the
    intent): stiffness scale, damping time, gravity support, strength scale, tremor, noise, spasticity. A passive
    intent (``relaxed``, ``spastic``) then zeroes the voluntary parts (K, B, σ, tremor, noise); only ``spastic``
    keeps its velocity-dependent resistance."""
    p = MotorParams(intent=intent)
    p.stiffness = STIFFNESS_BASE * rng.uniform(*r.stiffness_scale)
    p.damping = rng.uniform(*r.damping_time) * p.stiffness
    p.gravity_support = float(rng.uniform(*r.gravity_support))
    p.strength = STRENGTH_MALE * (1.0 if sex == "male" else FEMALE_STRENGTH) * rng.uniform(*r.strength_scale)
    scale = np.where(PROXIMAL, 1.0, DISTAL_SCALE)
    p.tremor_freq = float(rng.uniform(*r.tremor_freq_range))
    p.tremor_phase = float(rng.uniform(0.0, 2.0 * np.pi))
    p.tremor_amp = rng.uniform(*r.tremor_amp_range) * scale * rng.choice([-1.0, 1.0], size=7)
    m = int(r.n_noise_sines)
    p.noise_freqs = rng.uniform(*r.noise_band, size=(7, m))
    p.noise_phases = rng.uniform(0.0, 2.0 * np.pi, size=(7, m))
    p.noise_amps = rng.uniform(*r.noise_rms_range) * scale / np.sqrt(m / 2.0)  # m unit sines: RMS sqrt(m/2)
    p.spastic_threshold = float(rng.uniform(*r.spastic_threshold))
    p.spastic_gain = rng.uniform(*r.spastic_gain) * scale
    if intent in PASSIVE_INTENTS:
        p.stiffness, p.damping = np.zeros(7), np.zeros(7)
        p.gravity_support = 0.0
        p.tremor_amp, p.noise_amps = np.zeros(7), np.zeros(7)
    if intent != "spastic":
        p.spastic_gain = np.zeros(7)
    return p
