"""Controllers of the "wearer leads" tasks (issue 29): the person moves on their own and the exo follows unfelt
(transparency) or carries part of the person's load (assistance). Plain numpy (no gymnasium, no exo_gym), so the
same objects run on recorded data and on the hardware.

Interface. Every controller has ``reset()`` and ``compute(q, qd, wrenches) -> tau``: q, q̇ (n,) the exo's joints,
``wrenches`` (c, 6) one reading [f; n] per coupling, proximal to distal (upper-arm cuff, forearm cuff, handle; a
model with the handle only has c = 1): the wrench the PERSON applies ON THE EXO at the coupling, expressed in the
exo-side coupling site's frame, the moment about the site. The controllers are built from one ``Chain`` per
coupling, in the same order, each ending at its coupling site (a chain to a proximal cuff has k ≤ n joints and
acts on q[:k]; the last chain, the handle's, has all n joints and is the exo's chain). No target, no intent: what
the person wants is read from these wrenches only.

Sign convention (one for the project): the joint torque the person exerts on the exo through coupling c is

    τ_c = J_cᵀ [R_c f_c; R_c n_c]                                                                      (1)

with R_c the site frame's rotation to the world and J_c the site's world-frame geometric Jacobian [linear;
angular] (``coupling_joint_torque``; checked against MuJoCo's ``mj_applyFT`` in the tests). A push along +x on the
handle is a force +x on the exo, and every admittance here moves its reference along +x.

The controllers:

* ``ZeroTorque``: τ = 0, the unpowered exo (the person carries and drags everything).
* ``GravityFrictionCompensation``: τ = Ĝ(q) + τ̂_f(q̇_f), the exo's own nominal gravity plus the feed-forward of
  its identified friction at a filtered measured velocity, so that the exo "disappears" as far as its own weight
  and friction go (the feed-forward compensation of a transparent exo; Just et al., at-Automatisierungstechnik
  2018, compare it with a disturbance observer on ARMin IV+; Bona & Indri, IEEE CDC 2005 for the friction model).
* ``GravityAssistance(fraction)``: the above plus ``fraction`` × the gravity torque of a NOMINAL person's arm
  (de Leva 1996 segments) fixed to the exo's links; the controller does not know the drawn person.
* ``Admittance`` (the handle's F/T reading, a task-space mass–damper) and ``JointAdmittance`` (every coupling,
  a joint-space mass–damper driven by Σ_c τ_c of eq. 1): the virtual dynamics is integrated into a joint
  reference that a joint PD plus the compensation above tracks (Keemink, van der Kooij & Stienen, "Admittance
  control for physical human–robot interaction", IJRR 37(11), 2018, doi:10.1177/0278364918768950: the measured
  force sets the reference of a motion controller through virtual model dynamics).
* ``AdmittanceVDC``: a VDC controller tracking the Cartesian reference (``CartesianTarget``) that a task-space
  admittance generates from the handle wrench.

``make_leading_controller`` builds any of them by name (``LEADING_CONTROLLERS``).

Gains and their reasons (all options). The virtual dynamics M ẍ_r + D ẋ_r = f has the time constant τ_v = M/D:
0.1 s by default, an order below the 0.9–1.4 s of a healthy person's sub-movements in daily activities (de los
Reyes-Guzmán et al., J NeuroEng Rehabil 7:41, 2010, Table 2: reach 1.04 s, glass to mouth 0.91 s), so the
reference lags the person's push by about 0.1 s; its bandwidth 1/τ_v = 10 rad/s stays below the joint PD's
(√(k_p/M_ii) = 29–332 rad/s on the bundled exo at mid-range with the pd-gravity baseline's k_p = 300 N·m/rad; the
motion loop's bandwidth is one of the factors of an admittance's coupled stability Keemink et al. 2018 analyse), and
one sample of delay at 1 kHz costs ω·Δt = 0.01 rad ≈ 0.6° of phase at 10 rad/s. The damping D sets the force of
a steady motion, f = D v: D = 15 N·s/m asks ≈ 10 N at the 0.63–0.72 m/s peak hand speeds of the same table (de los
Reyes-Guzmán 2010), M = D τ_v = 1.5 kg; rotation D = 0.05 N·m·s/rad (0.1 N·m at 2 rad/s of the wrist),
J = 0.005 kg·m². The mass–damper is integrated exactly for a force held over the sample (zero-order hold): stable
for every M, D > 0 and exact at the samples, which the tests use. These defaults are reasoned, not tuned on the
leading tasks (whose envs did not exist when they were chosen); they are options of every class.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from controllers.baselines import joint_gain, mass_matrix
from controllers.chain import Chain
from controllers.dls import CLIK_GAINS, damped_pinv
from controllers.friction import FrictionModel
from controllers.rotations import mat_from_rotvec, quat_from_mat
from controllers.trajectory import CartesianTarget

# --------------------------------------------------------------------------------------------------------------
# Kinematics of the couplings
# --------------------------------------------------------------------------------------------------------------


def truncated_chain(chain: Chain, k: int, R_site: np.ndarray, p_site: np.ndarray) -> Chain:
    """The chain of the first ``k`` joints of ``chain`` ending at a site fixed in link k−1 (0-based), at placement
    (``R_site``, ``p_site``) in that link's frame {B_{k−1}}: the chain to a proximal coupling (a cuff)."""
    if not 1 <= k <= chain.n:
        raise ValueError(f"k must be in 1..{chain.n}, got {k}")
    fixed_R = np.concatenate([chain.fixed_R[:k], np.asarray(R_site, dtype=float)[None]])
    fixed_p = np.concatenate([chain.fixed_p[:k], np.asarray(p_site, dtype=float)[None]])
    lower = None if chain.lower is None else chain.lower[:k]
    upper = None if chain.upper is None else chain.upper[:k]
    return Chain(
        chain.axes[:k], chain.anchors[:k], fixed_R, fixed_p, chain.joint_names[:k], lower, upper, chain.gravity_up
    )


def check_chains(chains: Sequence[Chain]) -> tuple[Chain, ...]:
    """The coupling chains as a tuple, after checking that there is at least one and that every chain is a leading
    part of the last one (the exo's, ending at the handle): the same first k ≤ n joints (to 1e-12)."""
    chains = tuple(chains)
    if not chains or not all(isinstance(c, Chain) for c in chains):
        raise ValueError("chains must be one or more Chain objects, one per coupling, proximal to distal")
    full = chains[-1]
    for i, c in enumerate(chains):
        k = c.n
        same = k <= full.n and all(
            np.allclose(getattr(c, a)[:k], getattr(full, a)[:k], rtol=0.0, atol=1e-12)
            for a in ("axes", "anchors", "fixed_R", "fixed_p")
        )
        if not same:
            raise ValueError(f"chain {i} is not the first {k} joints of the last (the handle's) chain")
    return chains


def check_wrenches(wrenches: np.ndarray, n_couplings: int) -> np.ndarray:
    """``wrenches`` as a finite (c, 6) array (a (6,) reading is taken as c = 1), else a ValueError."""
    w = np.asarray(wrenches, dtype=float)
    if w.shape == (6,) and n_couplings == 1:
        w = w[None]
    if w.shape != (n_couplings, 6) or not np.all(np.isfinite(w)):
        raise ValueError(f"wrenches must be {n_couplings} finite readings [f; n] of shape ({n_couplings}, 6), got {w}")
    return w


def world_wrench(R_site: np.ndarray, reading: np.ndarray) -> np.ndarray:
    """A site-frame reading [f; n] rotated to the world: [R f; R n] (the moment stays about the site)."""
    return np.concatenate([R_site @ reading[:3], R_site @ reading[3:]])


@dataclass(frozen=True)
class Poses:
    """World poses of one chain at q (no velocities): link frames {B_i} (``R_body`` (n, 3, 3), ``p_body`` (n, 3)),
    joint axes ``axis`` (n, 3) and anchor points ``anchor`` (n, 3), the end-effector site (``R_ee``, ``p_ee``)."""

    R_body: np.ndarray
    p_body: np.ndarray
    axis: np.ndarray
    anchor: np.ndarray
    R_ee: np.ndarray
    p_ee: np.ndarray

    def site(self, chain: Chain) -> tuple[np.ndarray, np.ndarray]:
        """(R, p) in the world of the end-effector site of ``chain``, a leading part (k joints) of the posed chain:
        its placement {T_k} in link k−1's frame, composed with that link's pose."""
        k = chain.n
        R, p = self.R_body[k - 1], self.p_body[k - 1]
        return R @ chain.fixed_R[k], p + R @ chain.fixed_p[k]

    def jacobian(self, p_site: np.ndarray, k: int) -> np.ndarray:
        """6×k world-frame geometric Jacobian [linear; angular] of a point p_site fixed in link k−1:
        column j = [a_j × (p − o_j); a_j] (j < k)."""
        a = self.axis[:k]
        return np.concatenate([np.cross(a, p_site - self.anchor[:k]).T, a.T])


@dataclass(frozen=True)
class _Rodrigues:
    """Per-joint constants of Rot(a_i, q) = 1 + sin q K_i + (1 − cos q) K_i², K_i = (a_i×), precomputed once per
    chain, and whether each joint's anchor is off its frame's origin."""

    K: np.ndarray  # (n, 3, 3)
    K2: np.ndarray  # (n, 3, 3)
    offset: np.ndarray  # (n,) bool

    @classmethod
    def of(cls, chain: Chain) -> _Rodrigues:
        K = np.zeros((chain.n, 3, 3))
        x, y, z = chain.axes.T
        K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -z, y, -x
        K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = z, -y, x
        return cls(K, K @ K, np.any(chain.anchors != 0.0, axis=1))


_RODRIGUES: dict[int, tuple[Chain, _Rodrigues]] = {}


def _rodrigues(chain: Chain) -> _Rodrigues:
    """The ``_Rodrigues`` constants of ``chain`` (cached by identity; the chain is kept alive with them)."""
    hit = _RODRIGUES.get(id(chain))
    if hit is None or hit[0] is not chain:
        hit = (chain, _Rodrigues.of(chain))
        _RODRIGUES[id(chain)] = hit
    return hit[1]


def poses(chain: Chain, q: np.ndarray) -> Poses:
    """The world poses of ``chain`` at q: the pose part of ``controllers.chain.forward_kinematics`` (the same frames;
    the tests hold them equal to round-off), without its velocity pass and with each joint's rotation from
    precomputed Rodrigues constants: a few times faster (the controllers call it at every 1 kHz step)."""
    n = chain.n
    rod = _rodrigues(chain)
    R_body, p_body = np.empty((n, 3, 3)), np.empty((n, 3))
    axis, anchor = np.empty((n, 3)), np.empty((n, 3))
    R, p = np.eye(3), np.zeros(3)
    sin, one_minus_cos = np.sin(q), 1.0 - np.cos(q)
    eye = np.eye(3)
    for i in range(n):
        p = p + R @ chain.fixed_p[i]
        R = R @ chain.fixed_R[i]
        axis[i] = R @ chain.axes[i]
        Rj = eye + sin[i] * rod.K[i] + one_minus_cos[i] * rod.K2[i]
        if rod.offset[i]:
            anchor[i] = p + R @ chain.anchors[i]
            p = p + R @ (chain.anchors[i] - Rj @ chain.anchors[i])
        else:
            anchor[i] = p
        R = R @ Rj
        R_body[i], p_body[i] = R, p
    return Poses(R_body, p_body, axis, anchor, R @ chain.fixed_R[n], p + R @ chain.fixed_p[n])


def coupling_joint_torque(
    chains: Sequence[Chain], q: np.ndarray, wrenches: np.ndarray, ps: Poses | None = None
) -> np.ndarray:
    """τ_ext = Σ_c J_c(q[:k_c])ᵀ [R_c f_c; R_c n_c] (eq. 1 of the module), (n,) with n the last chain's joints: the
    joint torque the person exerts on the exo through all couplings (``ps``: the last chain's poses at q, if known)."""
    full = chains[-1]
    ps = poses(full, q) if ps is None else ps
    tau = np.zeros(full.n)
    for chain, w in zip(chains, wrenches, strict=True):
        R, p = ps.site(chain)
        tau[: chain.n] += ps.jacobian(p, chain.n).T @ world_wrench(R, w)
    return tau


# --------------------------------------------------------------------------------------------------------------
# Gravity of the exo and of a nominal person
# --------------------------------------------------------------------------------------------------------------


def gravity_torque(
    chain: Chain, q: np.ndarray, masses: np.ndarray, first_moments: np.ndarray, ps: Poses | None = None
) -> np.ndarray:
    """The joint torque that holds point loads of mass m_i with first moment h_i = m_i c_i (c_i the centre of mass
    in link i's frame {B_i}) against gravity at rest:

        G_j(q) = a_jᵀ [ Σ_{i≥j} (m_i c_i − m_i o_j) × g_up ],   c_i, a_j, o_j in the world,

    a_j the axis and o_j a point of joint j, g_up the chain's upward gravity: the static part of Newton–Euler
    inverse dynamics (= ``inverse_dynamics(chain, q, 0, 0, φ, ·)``, which the tests hold it equal to, and MuJoCo's
    ``qfrc_bias`` at q̇ = 0), without its velocity and inertia passes. ``ps``: the chain's poses at q, if known."""
    ps = poses(chain, q) if ps is None else ps
    m = np.asarray(masses, dtype=float)
    H = m[:, None] * ps.p_body + np.einsum("ijk,ik->ij", ps.R_body, np.asarray(first_moments, dtype=float))
    S_m = np.cumsum(m[::-1])[::-1]
    S_H = np.cumsum(H[::-1], axis=0)[::-1]
    lever = S_H - S_m[:, None] * ps.anchor
    return np.einsum("ij,ij->i", ps.axis, np.cross(lever, chain.gravity_up))


DE_LEVA_ARM: dict[str, dict[str, tuple[float, float, float]]] = {
    "male": {
        "mass_fraction": (0.0271, 0.0162, 0.0061),
        "com_fraction": (0.5772, 0.4574, 0.7900),
        "length": (0.2817, 0.2689, 0.0862),
    },
    "female": {
        "mass_fraction": (0.0255, 0.0138, 0.0056),
        "com_fraction": (0.5754, 0.4559, 0.7474),
        "length": (0.2751, 0.2643, 0.0780),
    },
}
"""The arm's segments (upper arm, forearm, hand) of de Leva P., "Adjustments to Zatsiorsky–Seluyanov's segment
inertia parameters", J Biomech 29(9):1223–1230, 1996, Table 4: mass as a fraction of body mass, centre of mass from
the proximal joint centre (shoulder, elbow, wrist) as a fraction of the segment length, and the mean segment length
(m; the hand to the third metacarpale). The same table as the env's wearer (which may not be imported here)."""

BUNDLED_SEGMENT_PLACEMENT: tuple[tuple[int, int], ...] = ((2, 2), (3, 0), (6, 0))
"""Where the bundled 7-DoF exo (exo_gym's exo_arm.xml) holds each segment (upper arm, forearm, hand): (link index,
the axis of that link's frame along the segment, from the proximal joint at the frame's origin) = upper_arm_link's z
from the shoulder centre, forearm_link's x from the elbow, handle_link's x from the wrist: the frames of the v0
payload bodies human_upper_arm, human_forearm, human_hand of that file."""


@dataclass(frozen=True)
class ArmLoad:
    """A person's arm as point masses fixed to the exo's links: ``links`` (s,) link indices, ``masses`` (s,) kg,
    ``coms`` (s, 3) each segment's centre of mass in its link's frame {B_i} (m)."""

    links: tuple[int, ...]
    masses: np.ndarray
    coms: np.ndarray

    def __post_init__(self) -> None:
        m, c = np.asarray(self.masses, dtype=float), np.asarray(self.coms, dtype=float)
        s = len(self.links)
        if m.shape != (s,) or c.shape != (s, 3) or not (np.all(np.isfinite(m)) and np.all(np.isfinite(c))):
            raise ValueError(f"an arm of {s} segments needs masses ({s},) and coms ({s}, 3), got {m.shape}, {c.shape}")
        if np.any(m < 0.0):
            raise ValueError(f"segment masses must be >= 0, got {m}")
        object.__setattr__(self, "masses", m)
        object.__setattr__(self, "coms", c)

    @classmethod
    def de_leva(
        cls,
        body_mass: float = 75.0,
        sex: str = "male",
        placement: Sequence[tuple[int, int]] = BUNDLED_SEGMENT_PLACEMENT,
    ) -> ArmLoad:
        """The nominal arm of a person of ``body_mass`` kg from de Leva (1996, Table 4, ``DE_LEVA_ARM``), each
        segment on the link and along the axis ``placement`` gives (default: the bundled exo's). 75 kg: a
        central value of the envs' body masses (uniform on 47–100 kg, mean 73.5 kg; docs/design.md §5), whose
        male segments weigh 2.03 / 1.22 / 0.46 kg."""
        if sex not in DE_LEVA_ARM:
            raise ValueError(f"sex must be one of {tuple(DE_LEVA_ARM)}, got {sex!r}")
        if not (np.isfinite(body_mass) and body_mass > 0.0):
            raise ValueError(f"body_mass must be > 0 kg, got {body_mass}")
        table = DE_LEVA_ARM[sex]
        placement = tuple(placement)
        if len(placement) != 3:
            raise ValueError(f"placement needs (link, axis) for the 3 segments, got {placement}")
        coms = np.zeros((3, 3))
        for s, (_, axis) in enumerate(placement):
            coms[s, axis] = table["com_fraction"][s] * table["length"][s]
        masses = body_mass * np.asarray(table["mass_fraction"])
        return cls(tuple(int(link) for link, _ in placement), masses, coms)

    def link_loads(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """(masses (n,), first moments (n, 3)) per link of an n-joint chain: the segments summed onto their links."""
        if self.links and (min(self.links) < 0 or max(self.links) >= n):
            raise ValueError(f"segment links {self.links} are not links of a {n}-joint chain")
        m, h = np.zeros(n), np.zeros((n, 3))
        for link, ms, c in zip(self.links, self.masses, self.coms, strict=True):
            m[link] += ms
            h[link] += ms * c
        return m, h


# --------------------------------------------------------------------------------------------------------------
# The controllers
# --------------------------------------------------------------------------------------------------------------


class ZeroTorque:
    """τ = 0: the unpowered exo, whose weight, inertia and friction the person carries (the reference every
    transparent controller has to beat)."""

    def __init__(self, chains: Sequence[Chain]) -> None:
        self.chains = check_chains(chains)
        self.chain = self.chains[-1]

    def reset(self) -> None:
        """Nothing to reset (no state)."""

    def compute(self, q: np.ndarray, qd: np.ndarray, wrenches: np.ndarray) -> np.ndarray:
        self.chain.check_q(q)
        self.chain.check_q(qd, "qd")
        check_wrenches(wrenches, len(self.chains))
        return np.zeros(self.chain.n)


class VelocityFilter:
    """First-order low-pass of the measured joint velocity, q̇_f ← q̇_f + α (q̇ − q̇_f), α = Δt / (T_f + Δt) (the
    backward-Euler discretisation of 1/(T_f s + 1)); the first sample after ``reset`` starts it at q̇."""

    def __init__(self, n: int, time_constant: float, dt: float) -> None:
        if not (np.isfinite(time_constant) and time_constant >= 0.0 and np.isfinite(dt) and dt > 0.0):
            raise ValueError(f"need time_constant >= 0 s and dt > 0 s, got {time_constant}, {dt}")
        self.n, self.alpha = n, dt / (time_constant + dt)
        self.value: np.ndarray | None = None

    def reset(self) -> None:
        self.value = None

    def update(self, qd: np.ndarray) -> np.ndarray:
        self.value = qd.copy() if self.value is None else self.value + self.alpha * (qd - self.value)
        return self.value


class GravityFrictionCompensation:
    """The exo's own weight and friction compensated:

        τ = Ĝ(q) + τ̂_f(q̇_f),   τ̂_f(q̇) = F_c tanh(q̇/ε) + F_v q̇,

    Ĝ the nominal gravity (inverse dynamics at q̇ = q̈ = 0 with the nominal φ, ``gravity_torque``), τ̂_f the
    identified friction (``controllers.friction.FrictionModel``; Bona & Indri, IEEE CDC 2005) at the measured
    velocity low-passed with ``velocity_filter`` seconds (q̇_f, ``VelocityFilter``). The measured velocity, not a
    reference one: the person leads and the controller has no reference. The filter (default 5 ms, a 32 Hz corner,
    an order above the movements: 99.9 % of the velocity's energy of a 0.9 s minimum-jerk move lies below 2 Hz)
    takes the encoder's difference noise off the feed-forward at a lag of about 5 ms. ε (the FrictionModel's,
    0.1 rad/s by default: two counts of a 17-bit encoder per 1 ms sample, the smallest speed the velocity estimate
    resolves) fades the Coulomb term in below the speed the measurement resolves, so that quantisation noise at
    rest does not flip ±F_c. ``friction=None``: gravity only.

    Cancelling friction with the measured velocity is positive velocity feedback: an identified F_v or F_c above
    the drive's true one leaves a net negative damping or a push along the motion (the person's arm and the joint
    limits bound it); pass a scaled FrictionModel to compensate part of it.
    """

    def __init__(
        self,
        chains: Sequence[Chain],
        phi_nominal: np.ndarray,
        friction: FrictionModel | None = None,
        *,
        dt: float = 1e-3,
        velocity_filter: float = 0.005,
    ) -> None:
        self.chains = check_chains(chains)
        self.chain = chain = self.chains[-1]
        phi = np.asarray(phi_nominal, dtype=float)
        if phi.shape != (chain.n, 10) or not np.all(np.isfinite(phi)):
            raise ValueError(f"phi_nominal must be finite of shape ({chain.n}, 10), got {phi.shape}")
        if friction is not None and friction.coulomb.shape != (chain.n,):
            raise ValueError(f"the friction model has {friction.coulomb.shape[0]} joints, the exo {chain.n}")
        self.phis, self.friction = phi, friction
        self.dt = float(dt)
        self.filter = VelocityFilter(chain.n, velocity_filter, self.dt)
        self._masses, self._first_moments = phi[:, 0].copy(), phi[:, 1:4].copy()

    def reset(self) -> None:
        self.filter.reset()

    def exo_gravity(self, q: np.ndarray, ps: Poses | None = None) -> np.ndarray:
        """Ĝ(q) (n,): the torque that holds the exo's own nominal links at rest (``ps``: the poses at q, if known)."""
        return gravity_torque(self.chain, q, self._masses, self._first_moments, ps)

    def friction_feed_forward(self, qd: np.ndarray) -> np.ndarray:
        """τ̂_f (n,) at a velocity (zero without a friction model)."""
        return np.zeros(self.chain.n) if self.friction is None else self.friction.torque(qd)

    def _check(self, q: np.ndarray, qd: np.ndarray, wrenches: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.chain.check_q(q), self.chain.check_q(qd, "qd"), check_wrenches(wrenches, len(self.chains))

    def _compensation(self, q: np.ndarray, qd: np.ndarray, ps: Poses) -> np.ndarray:
        return self.exo_gravity(q, ps) + self.friction_feed_forward(self.filter.update(qd))

    def compute(self, q: np.ndarray, qd: np.ndarray, wrenches: np.ndarray) -> np.ndarray:
        q, qd, _ = self._check(q, qd, wrenches)
        return self._compensation(q, qd, poses(self.chain, q))


class GravityAssistance(GravityFrictionCompensation):
    """Gravity assistance of a fraction of the person's arm:

        τ = Ĝ(q) + τ̂_f(q̇_f) + a G_p(q),

    G_p the torque that holds a NOMINAL person's arm (``ArmLoad``, default ``ArmLoad.de_leva()``: a 75 kg man's
    de Leva 1996 segments, the upper arm on the upper-arm link, the forearm on the forearm link, the hand on the
    handle link, as the bundled exo holds them) at the exo's configuration, ``fraction`` a: 0 is
    ``GravityFrictionCompensation``, 1 carries the nominal arm's whole weight, a < 0 is a resisting exo (for tests
    and for the effort's response). The controller does not know the drawn person: the nominal arm stands for
    them, as a clinician's anthropometric estimate would."""

    def __init__(  # noqa: PLR0913  (the compensation's operands plus the assistance's fraction and nominal arm)
        self,
        chains: Sequence[Chain],
        phi_nominal: np.ndarray,
        friction: FrictionModel | None = None,
        *,
        fraction: float = 0.5,
        arm: ArmLoad | None = None,
        dt: float = 1e-3,
        velocity_filter: float = 0.005,
    ) -> None:
        super().__init__(chains, phi_nominal, friction, dt=dt, velocity_filter=velocity_filter)
        if not np.isfinite(fraction):
            raise ValueError(f"fraction must be finite, got {fraction}")
        self.fraction = float(fraction)
        self.arm = arm if arm is not None else ArmLoad.de_leva()
        self._arm_masses, self._arm_moments = self.arm.link_loads(self.chain.n)

    def person_gravity(self, q: np.ndarray, ps: Poses | None = None) -> np.ndarray:
        """G_p(q) (n,): the torque that holds the nominal arm at rest on the exo's joints."""
        return gravity_torque(self.chain, q, self._arm_masses, self._arm_moments, ps)

    def compute(self, q: np.ndarray, qd: np.ndarray, wrenches: np.ndarray) -> np.ndarray:
        q, qd, _ = self._check(q, qd, wrenches)
        ps = poses(self.chain, q)
        return self._compensation(q, qd, ps) + self.fraction * self.person_gravity(q, ps)


class MassDamper:
    """The virtual dynamics M ẍ + D ẋ = f, diagonal (m axes), integrated exactly over one sample of a force held
    constant (zero-order hold): with τ_v = M/D and β = exp(−Δt/τ_v),

        ẋ⁺ = β ẋ + (1 − β) f/D,   Δx = (f/D) Δt + (ẋ − f/D) τ_v (1 − β),   ẍ⁺ = (f − D ẋ⁺)/M,

    so a constant force from rest gives ẋ(t) = (f/D)(1 − e^{−t/τ_v}) at every sample (time constant τ_v, steady
    velocity f/D). Stable for every M, D > 0 and Δt."""

    def __init__(self, mass: np.ndarray, damping: np.ndarray, dt: float) -> None:
        M, D = np.asarray(mass, dtype=float), np.asarray(damping, dtype=float)
        if (
            M.ndim != 1
            or M.shape != D.shape
            or not (np.all(np.isfinite(M) & (M > 0)) and np.all(np.isfinite(D) & (D > 0)))
        ):
            raise ValueError(f"mass and damping must be positive finite (m,) arrays of one m, got {mass}, {damping}")
        if not (np.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be > 0 s, got {dt}")
        self.mass, self.damping, self.dt = M, D, float(dt)
        self.tau = M / D
        self.beta = np.exp(-self.dt / self.tau)
        self.velocity = np.zeros(M.shape[0])
        self.acceleration = np.zeros(M.shape[0])

    def reset(self) -> None:
        self.velocity = np.zeros_like(self.velocity)
        self.acceleration = np.zeros_like(self.acceleration)

    def step(self, force: np.ndarray) -> np.ndarray:
        """Advance one sample under ``force``; returns the displacement Δx over it (velocity, acceleration kept)."""
        v_inf = force / self.damping
        dx = v_inf * self.dt + (self.velocity - v_inf) * self.tau * (1.0 - self.beta)
        self.velocity = self.beta * self.velocity + (1.0 - self.beta) * v_inf
        self.acceleration = (force - self.damping * self.velocity) / self.mass
        return dx


@dataclass(frozen=True)
class TaskAdmittanceGains:
    """The task-space virtual dynamics at the handle (reasons in the module's docstring): translational mass
    ``mass`` kg and damping ``damping`` N·s/m, rotational inertia ``inertia`` kg·m² and damping ``rot_damping``
    N·m·s/rad (τ_v = 0.1 s both)."""

    mass: float = 1.5
    damping: float = 15.0
    inertia: float = 0.005
    rot_damping: float = 0.05

    def vectors(self) -> tuple[np.ndarray, np.ndarray]:
        """(M (6,), D (6,)) for [v; ω]."""
        return (
            np.array([self.mass] * 3 + [self.inertia] * 3, dtype=float),
            np.array([self.damping] * 3 + [self.rot_damping] * 3, dtype=float),
        )


@dataclass(frozen=True)
class TrackingGains:
    """The joint PD that tracks an admittance's reference: τ_PD = K_p (q_r − q) + K_d (q̇_r − q̇), K_d = 2 ζ
    √(K_p M̂_ii(q_mid)) (the pd-gravity baseline's form and defaults, ``controllers.baselines``). ``max_lag``
    (rad): the reference is held within ±max_lag of the measured q per joint (the anti-windup of a reference the
    exo cannot follow, at a torque limit or against the person; None: no leash); the reference also stays inside
    the joint limits."""

    kp: float | np.ndarray = 300.0
    zeta: float | np.ndarray = 0.7
    max_lag: float | None = 0.2


class _AdmittanceBase(GravityFrictionCompensation):
    """The joint-reference tracker shared by the admittances: τ = Ĝ(q) + τ̂_f(q̇_r) + K_p (q_r − q) + K_d (q̇_r − q̇).
    The friction feed-forward is taken at the reference velocity q̇_r here (smooth and known within the step, the
    rationale of ``controllers.friction``), not at the measured one."""

    def __init__(  # noqa: PLR0913  (the compensation's operands plus the tracker's)
        self,
        chains: Sequence[Chain],
        phi_nominal: np.ndarray,
        motor_inertia: np.ndarray,
        friction: FrictionModel | None,
        tracking: TrackingGains,
        dt: float,
    ) -> None:
        super().__init__(chains, phi_nominal, friction, dt=dt)
        c = self.chain
        self.motor_inertia = np.asarray(motor_inertia, dtype=float)
        if self.motor_inertia.shape != (c.n,) or np.any(~np.isfinite(self.motor_inertia)):
            raise ValueError(f"motor_inertia must be {c.n} finite numbers (kg·m²), got {motor_inertia}")
        self.kp = joint_gain(tracking.kp, c.n, "kp")
        zeta = joint_gain(tracking.zeta, c.n, "zeta")
        self.q_mid = self.mid_range(c)
        Md = np.diag(mass_matrix(c, self.phis, self.motor_inertia, self.q_mid))
        self.kd = 2.0 * zeta * np.sqrt(self.kp * Md)
        if tracking.max_lag is not None and not (np.isfinite(tracking.max_lag) and tracking.max_lag > 0.0):
            raise ValueError(f"max_lag must be None or > 0 rad, got {tracking.max_lag}")
        self.max_lag = tracking.max_lag
        self.lower = np.full(c.n, -np.inf) if c.lower is None else np.asarray(c.lower, dtype=float)
        self.upper = np.full(c.n, np.inf) if c.upper is None else np.asarray(c.upper, dtype=float)
        self.q_r: np.ndarray | None = None
        self.qd_r = np.zeros(c.n)

    @staticmethod
    def mid_range(chain: Chain) -> np.ndarray:
        """The middle of every joint's range (0 for an unlimited joint): the posture the gains are set at."""
        lo = np.zeros(chain.n) if chain.lower is None else np.where(np.isfinite(chain.lower), chain.lower, 0.0)
        hi = np.zeros(chain.n) if chain.upper is None else np.where(np.isfinite(chain.upper), chain.upper, 0.0)
        return 0.5 * (lo + hi)

    def reset(self) -> None:
        super().reset()
        self.q_r = None
        self.qd_r = np.zeros(self.chain.n)

    def _advance(self, q: np.ndarray, dq: np.ndarray, qd_r: np.ndarray) -> None:
        """q_r ← q_r + Δq, inside the joint limits and the leash around q; q̇_r ← qd_r (zero where clipped)."""
        assert self.q_r is not None
        q_new = self.q_r + dq
        lo, hi = self.lower, self.upper
        if self.max_lag is not None:
            lo, hi = np.maximum(lo, q - self.max_lag), np.minimum(hi, q + self.max_lag)
        clipped = np.clip(q_new, lo, hi)
        self.qd_r = np.where(clipped == q_new, qd_r, 0.0)
        self.q_r = clipped

    def _track(self, q: np.ndarray, qd: np.ndarray, ps: Poses) -> np.ndarray:
        assert self.q_r is not None
        return (
            self.exo_gravity(q, ps)
            + self.friction_feed_forward(self.qd_r)
            + self.kp * (self.q_r - q)
            + self.kd * (self.qd_r - qd)
        )


class Admittance(_AdmittanceBase):
    """Admittance on the handle's F/T reading (the last coupling), in task space:

        M_v ẍ_r + D_v ẋ_r = w_h,   w_h = [R_h f_h; R_h n_h] (world, the moment about the handle site),

    integrated exactly per sample (``MassDamper``) to the reference twist ẋ_r, mapped to the joint reference by
    the damped least squares of the project (``controllers.dls``) at the reference posture,

        Δq_r = J(q_r)⁺ Δx_r + (1 − J⁺J) k_null (q − q_r) Δt,

    whose null-space part lets the reference follow the measured posture (the handle does not sense the elbow's
    swivel, which the person sets through the cuffs, so the admittance must not hold one: k_null = 200 1/s, a 5 ms
    follower, k_null Δt = 0.2 < 1 for the discrete step; a slow follower would make the PD a stiff spring against
    the swivel), and tracked by the joint PD and the compensation (``_AdmittanceBase``). The reference starts at
    the measured q on the first call after ``reset``; the reference of step k already holds that step's force (it
    is the pose the exo should reach when the torque acts, one sample on)."""

    def __init__(  # noqa: PLR0913  (the tracker's operands plus the virtual dynamics)
        self,
        chains: Sequence[Chain],
        phi_nominal: np.ndarray,
        motor_inertia: np.ndarray,
        friction: FrictionModel | None = None,
        *,
        gains: TaskAdmittanceGains | None = None,
        tracking: TrackingGains | None = None,
        null_gain: float = 200.0,
        dt: float = 1e-3,
    ) -> None:
        super().__init__(chains, phi_nominal, motor_inertia, friction, tracking or TrackingGains(), dt)
        self.gains = gains or TaskAdmittanceGains()
        self.virtual = MassDamper(*self.gains.vectors(), self.dt)
        if not (np.isfinite(null_gain) and 0.0 <= null_gain * self.dt <= 1.0):
            raise ValueError(f"null_gain must be in [0, 1/dt] 1/s (a stable discrete follower), got {null_gain}")
        self.null_gain, self.dls_damping = float(null_gain), CLIK_GAINS.damping  # the project's λ

    def reset(self) -> None:
        super().reset()
        self.virtual.reset()

    def compute(self, q: np.ndarray, qd: np.ndarray, wrenches: np.ndarray) -> np.ndarray:
        q, qd, w = self._check(q, qd, wrenches)
        if self.q_r is None:
            self.q_r = q.copy()
        ps = poses(self.chain, q)
        dx = self.virtual.step(world_wrench(ps.R_ee, w[-1]))
        ref = poses(self.chain, self.q_r)
        J = ref.jacobian(ref.p_ee, self.chain.n)
        dls = damped_pinv(J, self.dls_damping)
        z = self.null_gain * (q - self.q_r)
        self._advance(q, dls.step(dx, z * self.dt), dls.step(self.virtual.velocity, z))
        return self._track(q, qd, ps)


class JointAdmittance(_AdmittanceBase):
    """Admittance on every coupling (the cuffs and the handle), in joint space:

        M_q q̈_r + D_q q̇_r = τ_ext,   τ_ext = Σ_c J_c(q)ᵀ [R_c f_c; R_c n_c]   (eq. 1 of the module),

    integrated exactly per sample (``MassDamper``) to q_r and tracked by the joint PD and the compensation.
    Diagonal M_q, D_q (N·m·s²/rad, N·m·s/rad); by default the task-space gains at the handle seen at the joints,
    D_q = diag(J_hᵀ D_v J_h) and M_q = diag(J_hᵀ M_v J_h) at the middle of the joint ranges: τ_v = 0.1 s on every
    joint, and each joint moved alone renders ``Admittance``'s D_v at the handle (all joints together render a
    heavier hand: on the bundled exo a 6 N handle push moves the handle about a quarter as far as ``Admittance``)."""

    def __init__(  # noqa: PLR0913  (the tracker's operands plus the virtual dynamics)
        self,
        chains: Sequence[Chain],
        phi_nominal: np.ndarray,
        motor_inertia: np.ndarray,
        friction: FrictionModel | None = None,
        *,
        joint_mass: np.ndarray | None = None,
        joint_damping: np.ndarray | None = None,
        tracking: TrackingGains | None = None,
        dt: float = 1e-3,
    ) -> None:
        super().__init__(chains, phi_nominal, motor_inertia, friction, tracking or TrackingGains(), dt)
        Mv, Dv = TaskAdmittanceGains().vectors()
        mid = poses(self.chain, self.q_mid)
        J = mid.jacobian(mid.p_ee, self.chain.n)
        Mq = np.einsum("ij,i,ij->j", J, Mv, J) if joint_mass is None else joint_gain(joint_mass, self.chain.n, "M_q")
        Dq = (
            np.einsum("ij,i,ij->j", J, Dv, J)
            if joint_damping is None
            else joint_gain(joint_damping, self.chain.n, "D_q")
        )
        self.virtual = MassDamper(Mq, Dq, self.dt)

    def reset(self) -> None:
        super().reset()
        self.virtual.reset()

    def compute(self, q: np.ndarray, qd: np.ndarray, wrenches: np.ndarray) -> np.ndarray:
        q, qd, w = self._check(q, qd, wrenches)
        if self.q_r is None:
            self.q_r = q.copy()
        ps = poses(self.chain, q)
        dq = self.virtual.step(coupling_joint_torque(self.chains, q, w, ps))
        self._advance(q, dq, self.virtual.velocity)
        return self._track(q, qd, ps)


class AdmittanceVDC:
    """VDC with an admittance outer loop: the task-space mass–damper at the handle (``MassDamper``,
    ``TaskAdmittanceGains``) integrates the handle wrench into a Cartesian reference (p_r, R_r, ẋ_r, ẍ_r) that the
    VDC controller tracks as its ``CartesianTarget`` (CLIK, eq. 36, then the VDC recursion):

        M_v ẍ_r + D_v ẋ_r = [R_h f_h; R_h n_h],   p_r ← p_r + Δp,   R_r ← exp(Δθ×) R_r,

    Δp, Δθ the exact displacement of the sample (the angular one about a world axis). It starts at the measured
    handle pose on the first call after ``reset``. ``vdc``: any VDC controller of ``controllers.registry.make_vdc``
    (or exo_gym's ``make_controller``, with its friction compensation), whose chain ends at the handle; it keeps its
    own adaptation.

    Source: the paper's group's follow-up, Hejrati et al., "Desired Impedance Allocation for Robotic Systems", 2025,
    arXiv:2505.01308 (abstract): VDC had been limited to first-order impedance allocation, neglecting the desired
    inertia; they realise a second-order impedance within VDC "by redefining the required end-effector velocity and
    introducing a required acceleration and a pseudo-impedance term", validated on a 7-DoF haptic exoskeleton, with
    inertia "enabling stable interaction with environments up to 70 % stiffer". This class is the simpler classical
    form of that idea (the desired inertia and damping as an outer admittance loop whose reference VDC tracks), not
    their allocation inside VDC's required velocities.
    """

    def __init__(self, vdc: Any, *, gains: TaskAdmittanceGains | None = None, dt: float | None = None) -> None:
        self.vdc = vdc
        self.chain: Chain = vdc.chain
        self.gains = gains or TaskAdmittanceGains()
        self.dt = float(vdc.dt if dt is None else dt)
        self.virtual = MassDamper(*self.gains.vectors(), self.dt)
        self.p_r: np.ndarray | None = None
        self.R_r = np.eye(3)
        self.target: CartesianTarget | None = None

    def reset(self) -> None:
        self.vdc.reset()
        self.virtual.reset()
        self.p_r, self.R_r, self.target = None, np.eye(3), None

    def compute(self, q: np.ndarray, qd: np.ndarray, wrenches: np.ndarray) -> np.ndarray:
        q, qd = self.chain.check_q(q), self.chain.check_q(qd, "qd")
        w = np.asarray(wrenches, dtype=float)
        w = check_wrenches(w, 1 if w.ndim == 1 else w.shape[0])
        kin = poses(self.chain, q)
        if self.p_r is None:
            self.p_r, self.R_r = kin.p_ee.copy(), kin.R_ee.copy()
        dx = self.virtual.step(world_wrench(kin.R_ee, w[-1]))
        self.p_r = self.p_r + dx[:3]
        self.R_r = mat_from_rotvec(dx[3:]) @ self.R_r
        self.target = CartesianTarget(
            self.p_r.copy(), quat_from_mat(self.R_r), self.virtual.velocity.copy(), self.virtual.acceleration.copy()
        )
        return np.asarray(self.vdc.compute(q, qd, self.target))


# --------------------------------------------------------------------------------------------------------------
# By name
# --------------------------------------------------------------------------------------------------------------

LEADING_CONTROLLERS: tuple[str, ...] = (
    "zero-torque",
    "gravity-friction",
    "gravity-assistance",
    "admittance-handle",
    "admittance-couplings",
    "admittance-vdc",
)
"""The controllers of the leading tasks, by name (``make_leading_controller``)."""


def make_leading_controller(  # noqa: PLR0913  (the exo's description plus the controller's options)
    name: str,
    chains: Sequence[Chain],
    phi_nominal: np.ndarray,
    motor_inertia: np.ndarray,
    friction: FrictionModel | None = None,
    *,
    dt: float = 1e-3,
    **options: Any,
) -> Any:
    """The controller ``name`` of ``LEADING_CONTROLLERS`` on the coupling chains (proximal to distal, the handle's
    last) with the exo's nominal φ (n, 10), motor inertias (n,) and identified friction. ``options`` go to the
    class: ``fraction``/``arm`` (gravity-assistance), ``gains``/``tracking``/``null_gain`` (admittance-handle),
    ``joint_mass``/``joint_damping``/``tracking`` (admittance-couplings), ``vdc`` (required) and ``gains``
    (admittance-vdc); ``velocity_filter`` (the compensations)."""
    if name == "zero-torque":
        return ZeroTorque(chains, **options)
    if name == "gravity-friction":
        return GravityFrictionCompensation(chains, phi_nominal, friction, dt=dt, **options)
    if name == "gravity-assistance":
        return GravityAssistance(chains, phi_nominal, friction, dt=dt, **options)
    if name == "admittance-handle":
        return Admittance(chains, phi_nominal, motor_inertia, friction, dt=dt, **options)
    if name == "admittance-couplings":
        return JointAdmittance(chains, phi_nominal, motor_inertia, friction, dt=dt, **options)
    if name == "admittance-vdc":
        if "vdc" not in options:
            raise ValueError("admittance-vdc needs vdc=<a VDC controller on the handle's chain>")
        return AdmittanceVDC(options.pop("vdc"), dt=dt, **options)
    raise ValueError(f"unknown leading controller {name!r}; choose one of {LEADING_CONTROLLERS}")
