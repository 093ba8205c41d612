r"""The person who leads and reacts to the help: their torque law, its adaptation, and the impaired conditions.

At every physics substep k the person applies, on their own joints (N·m, clipped to their strength),

    τ_fb = K (q_int − q) + B (q̇_int − q̇)                          feedback toward their own intended motion
    τ    = τ_fb + τ_dyn(k) + ŝ ∘ g(q) + d(t) + K_p q + τ_sp(q̇)

- K, B, the tremor and noise d(t), the strength and the start share σ: the strapped wearer's draws
  (``exo_gym.strapped.motor``; B = λK after Tee et al. 2004), K_p q cancels their passive joint springs (a person
  knows their own arm).
- τ_dyn: the feedforward of their own arm's motion along the intention, M(q_int) q̈_int + C(q_int, q̇_int) q̇_int +
  D_p q̇_int (the free arm's inverse dynamics less gravity, tabulated at reset): the person has learnt their own
  arm's dynamics (the internal model of Shadmehr & Mussa-Ivaldi 1994, J. Neurosci. 14:3208–3224).
- ŝ ∘ g(q): the feedforward of their own arm's gravity g(q) (``ArmAlone.gravity``), a per-joint share ŝ that ADAPTS
  during the episode to what the exo provides, by a normalised least-mean-squares rule:

      dŝ_j/dt = η g_j τ_fb,j / (g_j² + ε_j²) − γ ŝ_j,      ŝ(0) = σ,   0 ≤ ŝ_j ≤ ``SHARE_MAX``.

  It is gradient descent on ½ (τ_fb,j / g_j)² (the feedback the person has to supply, an error) plus ½ (γ/η) ŝ_j²
  (effort): the form of Franklin, Burdet et al. 2008 (J. Neurosci. 28:11165–11173: the feedforward of each muscle
  raised by its error and lowered by a constant decay; their V-shaped gains were not reached) and of the
  within-movement adaptation of Crevecoeur, Thonnard & Lefèvre 2020 (eNeuro; ModelDB 261466: θ ← θ + γψε every
  10 ms, γ = 0.1–0.5). Held still at q_int with the exo carrying a share a of g, τ_fb = (1 − a − ŝ) g and ŝ settles
  at ηc(1 − a)/(ηc + γ), c = g²/(g² + ε²): an exo that carries the arm lowers the person's torque, one that loads or
  resists it raises it. η ∈ U(0.5, 1.5) s⁻¹ (stated: the loop ŝ ↔ τ_fb is integral action of gain ≈ ηK on the
  arm's impedance, stable only for η below its B/I, 2–5 s⁻¹ at the shoulder; Crevecoeur's faster rates made the
  free arm oscillate; a time constant of 0.7–2 s adapts within one or two movements), γ ∈ U(0.02, 0.05) s⁻¹
  (stated: slow forgetting, ≤ 1/10 of η), ε_j = 0.2 max_t |g_j(q_int)| + 0.3 N·m (the rule stops where the joint
  carries no weight). The adaptation is per joint (shoulder and elbow learn their own shares); stiffness
  modulation with torque (Tee et al. 2004) is not modelled.
- τ_sp: the ``spastic`` condition's stretch resistance of the elbow flexors, viscous above a velocity threshold,
  on elbow extension (q̇_elbow < 0 stretches the flexors):

      τ_sp = min(k_s (−q̇_elbow − v_th), τ_sp,max)   for q̇_elbow < −v_th, else 0,

  k_s ∈ U(1.5, 2.5) N·m·s/rad: the chord of the resistive torque of 14 chronic hemiplegic elbows, 2.82 ± 0.41 N·m
  at 5 °/s to 6.28 ± 1.01 N·m at 100 °/s (Sci. Rep., PMC5345015), ≈ 2.1 N·m·s/rad; v_th = 0.05 rad/s
  (SpasticMyoElbow, Yu et al., arXiv 2412.04700: "a velocity that won't cause spasticity"); τ_sp,max = 7 N·m
  (the reflex torque's plateau, ≈ 7.2 N·m, McPherson et al. 2019, Exp. Brain Res. 237:121–135).
- ``weak``: strength × U(0.52, 0.73), the paretic/non-paretic ratios of grip (0.52) to elbow extension (0.73)
  after stroke (Mercier & Bourbonnais 2004), and movement times × U(1.5, 2.5) (``movements``).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from exo_gym.leading.arm_alone import ArmAlone
from exo_gym.strapped.motor import MotorParams

CONDITIONS = ("healthy", "weak", "spastic")
ELBOW = 3
SHARE_MAX = 4.0
"""The largest share of their own gravity torque a person feeds forward (an exo's weight on them can ask for more
than 1; the strength clip bounds the total anyway)."""


@dataclass(frozen=True)
class PersonRanges:
    """The leading person's options beyond the strapped wearer's (``human_options``)."""

    condition: str = "healthy"
    adaptation_rate: tuple[float, float] = (0.5, 1.5)  # η, 1/s
    adaptation_decay: tuple[float, float] = (0.02, 0.05)  # γ, 1/s
    weight_scale: tuple[float, float] = (0.5, 2.0)  # × the nominal joint weights of the redundancy resolution
    weak_strength: tuple[float, float] = (0.52, 0.73)  # × strength, weak condition (Mercier & Bourbonnais 2004)
    weak_mt_scale: tuple[float, float] = (1.5, 2.5)  # × movement time, weak condition
    elbow_spastic_gain: tuple[float, float] = (1.5, 2.5)  # N·m·s/rad (PMC5345015's chord ≈ 2.1), spastic condition
    elbow_spastic_threshold: float = 0.05  # rad/s
    elbow_spastic_max: float = 7.0  # N·m (McPherson et al. 2019)

    def __post_init__(self) -> None:
        if self.condition not in CONDITIONS:
            raise ValueError(f"human option condition must be one of {CONDITIONS}, got {self.condition!r}")
        ranges = ("adaptation_rate", "adaptation_decay", "weight_scale", "weak_strength", "weak_mt_scale")
        for name in (*ranges, "elbow_spastic_gain"):
            lo, hi = getattr(self, name)
            if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 <= lo <= hi):
                raise ValueError(f"human option {name} must be (lo, hi) with 0 <= lo <= hi, got {(lo, hi)}")
        for name in ("elbow_spastic_threshold", "elbow_spastic_max"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not (np.isfinite(v) and v >= 0.0):
                raise ValueError(f"human option {name} must be a number >= 0, got {v!r}")
        if self.weight_scale[0] <= 0.0:
            raise ValueError(f"human option weight_scale must be > 0, got {self.weight_scale}")


@dataclass
class PersonParams:
    """One episode's leading person beyond ``MotorParams`` (drawn by ``draw_person_params``)."""

    condition: str = "healthy"
    rate: float = 0.0  # η
    decay: float = 0.0  # γ
    weights: np.ndarray | None = None  # (7,) redundancy weights
    strength_ratio: float = 1.0
    mt_scale: float = 1.0
    spastic_gain: float = 0.0
    spastic_threshold: float = 0.05
    spastic_max: float = 7.0


def draw_person_params(rng: np.random.Generator, r: PersonRanges, nominal_weights: np.ndarray) -> PersonParams:
    """Every draw, in this order, whatever the condition (the stream does not depend on it): η, γ, the weights'
    log-uniform factors (7), the weak strength ratio, the weak time scale, the spastic gain."""
    p = PersonParams(
        condition=r.condition,
        spastic_threshold=float(r.elbow_spastic_threshold),
        spastic_max=float(r.elbow_spastic_max),
    )
    p.rate = float(rng.uniform(*r.adaptation_rate))
    p.decay = float(rng.uniform(*r.adaptation_decay))
    p.weights = nominal_weights * np.exp(rng.uniform(np.log(r.weight_scale[0]), np.log(r.weight_scale[1]), size=7))
    ratio, mt = float(rng.uniform(*r.weak_strength)), float(rng.uniform(*r.weak_mt_scale))
    ks = float(rng.uniform(*r.elbow_spastic_gain))
    if r.condition == "weak":
        p.strength_ratio, p.mt_scale = ratio, mt
    if r.condition == "spastic":
        p.spastic_gain = ks
    return p


def dynamics_feedforward(arm: ArmAlone, q: np.ndarray, qd: np.ndarray, dt: float) -> np.ndarray:
    """τ_dyn (len(q), 7): M(q) q̈ + C(q, q̇) q̇ + D_p q̇ along the tabulated intention (q, q̇ at spacing ``dt``;
    q̈ by central differences), the arm alone's inverse dynamics less gravity and the passive springs."""
    m, d = arm.model, mujoco.MjData(arm.model)
    qdd = np.gradient(qd, dt, axis=0)
    out = np.empty_like(q)
    for k in range(len(q)):
        d.qpos[arm.qpos], d.qvel[arm.dof], d.qacc[arm.dof] = q[k], qd[k], qdd[k]
        mujoco.mj_inverse(m, d)
        out[k] = d.qfrc_inverse[arm.dof] - m.jnt_stiffness[arm.joints] * q[k]  # qfrc_passive's −K_p q taken out
        # qfrc_inverse = M q̈ + bias − passive; the bias at (q, q̇) holds gravity too: take g(q) out
        out[k] -= arm.gravity(q[k])
    return out


class AdaptivePerson:
    """The torque law of the module docstring for one simulation (the exo episode or the free arm), with its own
    adapting share ŝ. ``torque(k, q, q̇)`` returns the clipped torque of substep k and
    advances ŝ by one substep."""

    def __init__(  # noqa: PLR0913  # the law's tables and parameters
        self,
        arm: ArmAlone,
        motor: MotorParams,
        person: PersonParams,
        q_int: np.ndarray,
        qd_int: np.ndarray,
        tau_dyn: np.ndarray,
        dist: np.ndarray,
        g_ref: np.ndarray,
        dt: float,
    ) -> None:
        self.arm, self.motor, self.person = arm, motor, person
        self.q_int, self.qd_int, self.tau_dyn, self.dist = q_int, qd_int, tau_dyn, dist
        self.eps2 = (0.2 * g_ref + 0.3) ** 2
        self.dt = float(dt)
        self.share = np.full(7, motor.gravity_support)
        self.last_feedback = np.zeros(7)

    def torque(self, k: int, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        mp, pp = self.motor, self.person
        fb = mp.stiffness * (self.q_int[k] - q) + mp.damping * (self.qd_int[k] - qd)
        g = self.arm.gravity(q)
        tau = fb + self.tau_dyn[k] + self.share * g + self.dist[k] + mp.passive_comp * q
        if pp.spastic_gain > 0.0 and qd[ELBOW] < -pp.spastic_threshold:
            tau[ELBOW] += min(pp.spastic_gain * (-qd[ELBOW] - pp.spastic_threshold), pp.spastic_max)
        ds = pp.rate * g * fb / (g * g + self.eps2) - pp.decay * self.share
        self.share = np.clip(self.share + self.dt * ds, 0.0, SHARE_MAX)
        self.last_feedback = fb
        return np.clip(tau, -mp.strength, mp.strength)
