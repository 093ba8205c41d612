"""The straps and the grasp as explicit 6-D spring-dampers between the exo and the person (docs/design.md,
"The strapped wearer (v1)"; the numba twin is ``exo_gym.compiled.coupling``).

A coupling joins an exo site (pose p_e, R_e, twist [v_e; ω_e]) and a site on the person (p_h, R_h, [v_h; ω_h]),
all in the world frame, the twists taken at each site's own point. Stiffness K and damping D (6 each:
translation x, y, z, rotation x, y, z) act in the coupling frame, the exo site's frame. With the rest pose of
the person's site in the exo site frame (p_r, R_r; the identity after strap-in places the person's sites on the
exo's):

    e_p = R_eᵀ (p_h − p_e) − p_r                  e_θ = log(R_eᵀ R_h R_rᵀ)   (rotation vector)
    f_c = K_t ∘ e_p + D_t ∘ R_eᵀ (v_h − v_e)      n_c = K_r ∘ e_θ + D_r ∘ R_eᵀ (ω_h − ω_e)
    wrench on the exo  w = [R_e f_c; R_e n_c]     (world frame, moment about the exo site point)

The person receives −w about the same point (both applied with ``mujoco.mj_applyFT`` at p_e), so the two
generalized forces are one wrench with opposite signs and Newton's third law holds exactly. Stiffness in N/m and
N·m/rad, as the interfaces are measured (Schiebl et al. 2025, Sensors 25(15):4605); MuJoCo's soft weld could
not be given anisotropic stiffness in these units, and the wrench reported here is exactly the one applied.

Couplings that can let go (``CouplingLaw``, options of the strapped wearers, off on the ExoArm ids; docs/design.md
§8): the handle grasp limited by the grip, f_axial ≤ μG along the bar, 1.85 μG across it, μGD about it, beyond
which it slips with its spring's rest point moving along (an elasto-plastic, Coulomb-like contact); the cuffs
stiffening exponentially with their deflection, k(δ) = k0 e^{|δ|/δ0} per translational axis (Schiebl et al. 2025),
capped at 3 k0. The compiled twin has neither: a wearer with them runs on the Python path.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from exo_gym.strapped.compose import StrappedIndex


def rotation_log(R: np.ndarray) -> np.ndarray:
    """Rotation vector θ (|θ| ≤ π) with exp([θ×]) = R, via MuJoCo's quaternion conversion."""
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).reshape(9))
    theta = np.empty(3)
    mujoco.mju_quat2Vel(theta, q, 1.0)
    return theta


def coupling_wrench(  # noqa: PLR0913  # the spring-damper's operands: two site poses and twists, K, D, rest pose
    p_exo: np.ndarray,
    R_exo: np.ndarray,
    v_exo: np.ndarray,
    p_hum: np.ndarray,
    R_hum: np.ndarray,
    v_hum: np.ndarray,
    K: np.ndarray,
    D: np.ndarray,
    rest_pos: np.ndarray | None = None,
    rest_rot: np.ndarray | None = None,
) -> np.ndarray:
    """The wrench [f; n] (6,) the PERSON applies ON THE EXO at the exo site (world frame, moment about p_exo).

    ``v_exo``, ``v_hum``: twists [v; ω] (world frame) at each site's point. ``K``, ``D``: (6,) in the exo site
    frame. ``rest_pos`` (3,), ``rest_rot`` (3, 3): the person's site's rest pose in the exo site frame (None:
    coincident)."""
    R_e = np.asarray(R_exo, dtype=float).reshape(3, 3)
    R_h = np.asarray(R_hum, dtype=float).reshape(3, 3)
    K = np.asarray(K, dtype=float)
    D = np.asarray(D, dtype=float)
    e_p = R_e.T @ (np.asarray(p_hum, dtype=float) - np.asarray(p_exo, dtype=float))
    E = R_e.T @ R_h
    if rest_pos is not None:
        e_p = e_p - np.asarray(rest_pos, dtype=float)
    if rest_rot is not None:
        E = E @ np.asarray(rest_rot, dtype=float).reshape(3, 3).T
    dv = R_e.T @ (np.asarray(v_hum, dtype=float) - np.asarray(v_exo, dtype=float)).reshape(2, 3).T
    f = K[:3] * e_p + D[:3] * dv[:, 0]
    n = K[3:] * rotation_log(E) + D[3:] * dv[:, 1]
    return np.concatenate([R_e @ f, R_e @ n])


def site_twist(model: mujoco.MjModel, data: mujoco.MjData, site: int) -> np.ndarray:
    """Twist [v; ω] (world frame) of ``site`` at its point (needs ``data.cvel``: after mj_step1 / mj_forward)."""
    res = np.empty(6)
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, site, res, 0)
    return np.concatenate([res[3:], res[:3]])


def coupling_wrenches(
    model: mujoco.MjModel, data: mujoco.MjData, index: StrappedIndex, K: np.ndarray, D: np.ndarray
) -> np.ndarray:
    """(nc, 6) wrench of every coupling of ``index`` on the exo (``coupling_wrench``), from the current kinematics;
    ``K``, ``D``: (nc, 6), the rows in ``index.couplings`` order."""
    out = np.empty((len(index.couplings), 6))
    for c, (se, sh) in enumerate(zip(index.exo_sites, index.human_sites, strict=True)):
        exo = (data.site_xpos[se], data.site_xmat[se], site_twist(model, data, se))
        hum = (data.site_xpos[sh], data.site_xmat[sh], site_twist(model, data, sh))
        out[c] = coupling_wrench(*exo, *hum, K[c], D[c])
    return out


def apply_couplings(  # noqa: PLR0913  # the model and state, the couplings' index, K, D and their law
    model: mujoco.MjModel,
    data: mujoco.MjData,
    index: StrappedIndex,
    K: np.ndarray,
    D: np.ndarray,
    law: CouplingLaw | None = None,
) -> np.ndarray:
    """Add every coupling's wrench to ``data.qfrc_applied`` (the caller zeroes it first) and return them (nc, 6).

    The exo body of the exo site gets w, the person's body of the person's site gets −w, both at the exo site
    point. Needs the kinematics and velocities of the current state (after ``mj_step1`` or ``mj_forward``).
    ``law``: the couplings that can let go (``CouplingLaw``: the grasp's limit and slip, the straps' stiffening;
    call once per substep, it advances the slip); None: the linear spring-dampers (``coupling_wrench``)."""
    w = (
        coupling_wrenches(model, data, index, K, D)
        if law is None
        else coupling_wrenches_law(model, data, index, K, D, law)
    )
    for c, se in enumerate(index.exo_sites):
        p = data.site_xpos[se]
        mujoco.mj_applyFT(model, data, w[c, :3], w[c, 3:], p, int(index.exo_site_bodies[c]), data.qfrc_applied)
        mujoco.mj_applyFT(model, data, -w[c, :3], -w[c, 3:], p, int(index.human_site_bodies[c]), data.qfrc_applied)
    return w


def coupling_frequencies(
    model: mujoco.MjModel, data: mujoco.MjData, index: StrappedIndex, K: np.ndarray
) -> tuple[float, np.ndarray]:
    """Highest natural frequency ω (rad/s) of the coupled exo + person linearised about the current pose, and of
    each coupling alone: the largest eigenvalue of M⁻¹ Σ_c J_cᵀ K_c J_c with J_c the Jacobian of the coupling
    deformation (person's site minus exo site, in the exo site frame) over all dofs. An explicit spring at step
    dt needs ω·dt well below 1 (needs ``mj_forward`` of the current state)."""
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    total = np.zeros_like(M)
    per = np.empty(len(index.couplings))
    je, jh = np.zeros((6, model.nv)), np.zeros((6, model.nv))
    for c, (se, sh) in enumerate(zip(index.exo_sites, index.human_sites, strict=True)):
        mujoco.mj_jacSite(model, data, je[:3], je[3:], int(se))
        mujoco.mj_jacSite(model, data, jh[:3], jh[3:], int(sh))
        R = data.site_xmat[se].reshape(3, 3)
        J = np.kron(np.eye(2), R.T) @ (jh - je)
        Kc = J.T @ (np.asarray(K[c], dtype=float)[:, None] * J)
        per[c] = np.sqrt(max(0.0, float(np.max(np.linalg.eigvals(np.linalg.solve(M, Kc)).real))))
        total += Kc
    return float(np.sqrt(max(0.0, float(np.max(np.linalg.eigvals(np.linalg.solve(M, total)).real))))), per


# -- couplings that can let go: the grasp's grip limit and the straps' stiffening (docs/design.md §8) --------------

HANDLE_AXIS = 2
"""The handle bar's axis in the exo's ``handle`` site frame: z (exo_arm.xml's ``handle_bar`` runs along its link's z,
the site's frame being the link's)."""
HANDLE_DIAMETER = 0.032
"""m: exo_arm.xml's handle bar (radius 0.016 m); the torque the grasp holds about the bar is G μ D (Pheasant,
Bodyspace, 2nd ed.)."""
PERPENDICULAR_HOLD = 1.85
"""The grasp holds this many times μG across the bar (the fingers wrapped around it) as along it: hand-handhold
breakaway strength is 75–94 % higher with the pull perpendicular to the handle than parallel to it (Young, Woolley,
Ashton-Miller & Armstrong, Hum Factors 2012;54(3):316–333); the middle of that range."""
STIFFENING_CAP = 3.0
"""The stiffened strap's tangent stiffness is capped at this many times its small-deflection stiffness k0 (reached at
δ = δ0 ln 3, 27–110 mm for δ0 = 25–100 mm): beyond it the force rises linearly, so that the explicit spring's
frequency at 1 kHz rises by √3 at most and the cuffs' modes stay below the (unstiffened) grasp's."""


def stiffening_force(k0: ArrayLike, x: ArrayLike, delta0: float, cap: float = STIFFENING_CAP) -> np.ndarray:
    """The stiffening strap's spring force per axis, elementwise: the exponential law of Schiebl et al. (2025,
    Sensors 25(15):4605), F(x) = a (e^{b|x|} − 1) sign(x) with b = 1/δ0 and a b = k0 (the small-deflection
    stiffness, the linear fit's 2.1–4.5 N/mm), i.e. the tangent stiffness k(x) = k0 e^{|x|/δ0}, up to |x| = δ0 ln
    ``cap`` where k reaches cap·k0; beyond it F grows linearly with slope cap·k0. ``delta0`` (m) > 0."""
    k0 = np.asarray(k0, dtype=float)
    a = np.abs(np.asarray(x, dtype=float))
    xc = delta0 * np.log(cap)
    inner = np.minimum(a, xc)
    return np.sign(x) * k0 * (delta0 * np.expm1(inner / delta0) + cap * (a - inner))


def stiffening_slope(k0: ArrayLike, x: ArrayLike, delta0: float, cap: float = STIFFENING_CAP) -> np.ndarray:
    """The tangent stiffness dF/dx of ``stiffening_force``: k0 min(e^{|x|/δ0}, cap)."""
    return np.asarray(k0, dtype=float) * np.minimum(np.exp(np.abs(np.asarray(x, dtype=float)) / delta0), cap)


@dataclass(frozen=True)
class GraspLimit:
    """What the hand's grasp of the handle bar holds (docs/design.md §8, "Couplings that can let go"): grip force G
    (N) and hand–handle friction μ give along the bar μG (Coulomb: the grip/load ratio must exceed 1/μ), across it
    ``PERPENDICULAR_HOLD`` μG, and about it G μ D (Pheasant)."""

    grip: float
    friction: float

    @property
    def axial(self) -> float:
        """N: the largest force along the bar."""
        return self.friction * self.grip

    @property
    def normal(self) -> float:
        """N: the largest force across the bar (its magnitude in the plane normal to the bar)."""
        return PERPENDICULAR_HOLD * self.friction * self.grip

    @property
    def torque(self) -> float:
        """N·m: the largest moment about the bar."""
        return self.friction * self.grip * HANDLE_DIAMETER


class CouplingLaw:
    """One episode's couplings that can let go, with their state: the cuffs' stiffening (``delta0`` m > 0, else
    linear) and the handle grasp's limit (``grasp``, else it holds any load). The grasp is an elasto-plastic
    (Coulomb-like) contact: its spring acts from a rest point that moves with the slip,

        f = K_t ∘ (e_p − s) + D_t ∘ Δv   saturated to |f_axial| ≤ μG, |f_normal| ≤ 1.85 μG,
        n_axial = K_r (θ_axial − s_θ) + D_r Δω_axial   saturated to |n_axial| ≤ μGD,

    and where a part saturates the rest point s (s_θ) moves so that the spring alone gives the saturated force: the
    slip is remembered (the hand has moved along the bar), the grasp sticks again as soon as the load falls. State:
    ``slip_pos`` (3,) m and ``slip_rot`` rad (the rest point in the handle site frame), ``slip_path`` (m) and
    ``slip_turn`` (rad), the distance and angle slipped this episode, ``slip_substeps`` (substeps with a slip since
    ``take_step_slips``). A new law (``exo_gym.strapped.params.coupling_law``) every episode; ``reset`` clears
    the state. The strap's damper stays linear; the cuffs' rotations too (Schiebl et al. give rotational
    exponential fits as well, b = 0.01–0.09 per degree, not modelled here)."""

    def __init__(self, couplings: tuple[str, ...], delta0: float = 0.0, grasp: GraspLimit | None = None) -> None:
        self.couplings = tuple(couplings)
        self.delta0 = float(delta0)
        self.grasp = grasp if "handle" in self.couplings else None
        self.handle = self.couplings.index("handle") if "handle" in self.couplings else -1
        self.reset()

    def reset(self) -> None:
        """No slip yet (every coupling at rest where the strap-in put it)."""
        self.slip_pos = np.zeros(3)
        self.slip_rot = 0.0
        self.slip_path = 0.0
        self.slip_turn = 0.0
        self.slip_substeps = 0
        self.slipped_total = 0

    def take_step_slips(self) -> int:
        """Substeps that slipped since the last call (the step's count; it restarts at 0)."""
        n, self.slip_substeps = self.slip_substeps, 0
        return n

    def wrench(  # noqa: PLR0913  # coupling_wrench's operands and the coupling's row
        self,
        c: int,
        p_exo: np.ndarray,
        R_exo: np.ndarray,
        v_exo: np.ndarray,
        p_hum: np.ndarray,
        R_hum: np.ndarray,
        v_hum: np.ndarray,
        K: np.ndarray,
        D: np.ndarray,
    ) -> np.ndarray:
        """Coupling c's wrench on the exo (as ``coupling_wrench``, rest poses coincident), by this law; updates the
        grasp's slip state."""
        grasp = c == self.handle and self.grasp is not None
        stiffen = c != self.handle and self.delta0 > 0.0
        if not (grasp or stiffen):
            return coupling_wrench(p_exo, R_exo, v_exo, p_hum, R_hum, v_hum, K, D)
        R_e = np.asarray(R_exo, dtype=float).reshape(3, 3)
        K, D = np.asarray(K, dtype=float), np.asarray(D, dtype=float)
        e_p = R_e.T @ (np.asarray(p_hum, dtype=float) - np.asarray(p_exo, dtype=float))
        theta = rotation_log(R_e.T @ np.asarray(R_hum, dtype=float).reshape(3, 3))
        dv = R_e.T @ (np.asarray(v_hum, dtype=float) - np.asarray(v_exo, dtype=float)).reshape(2, 3).T
        if stiffen:
            f = stiffening_force(K[:3], e_p, self.delta0) + D[:3] * dv[:, 0]
            n = K[3:] * theta + D[3:] * dv[:, 1]
        else:
            f, n = self._grasp(K, D, e_p, theta, dv)
        return np.concatenate([R_e @ f, R_e @ n])

    def _grasp(
        self, K: np.ndarray, D: np.ndarray, e_p: np.ndarray, theta: np.ndarray, dv: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        g = self.grasp
        assert g is not None
        a = HANDLE_AXIS
        o = [i for i in range(3) if i != a]
        f = K[:3] * (e_p - self.slip_pos) + D[:3] * dv[:, 0]
        n = K[3:] * theta + D[3:] * dv[:, 1]
        n[a] = K[3 + a] * (theta[a] - self.slip_rot) + D[3 + a] * dv[a, 1]
        before = self.slip_pos.copy()
        slipped = False
        if abs(f[a]) > g.axial:
            f[a] = np.copysign(g.axial, f[a])
            self.slip_pos[a] = e_p[a] - f[a] / K[a]
            slipped = True
        across = float(np.hypot(f[o[0]], f[o[1]]))
        if across > g.normal:
            f[o] *= g.normal / across
            self.slip_pos[o] = e_p[o] - f[o] / K[o]
            slipped = True
        if abs(n[a]) > g.torque:
            n[a] = np.copysign(g.torque, n[a])
            rot = float(theta[a] - n[a] / K[3 + a])
            self.slip_turn += abs(rot - self.slip_rot)
            self.slip_rot = rot
            slipped = True
        if slipped:
            self.slip_path += float(np.linalg.norm(self.slip_pos - before))
            self.slip_substeps += 1
            self.slipped_total += 1
        return f, n

    def info(self) -> dict[str, float | int]:
        """The grasp's slip for ``info["grasp_slip"]``: the step's slipping substeps, the rest point's offset now
        (mm, rad), the distance and the angle slipped this episode (mm, rad), the grip and the limit along the bar
        (N)."""
        g = self.grasp
        return {
            "slip_substeps": self.take_step_slips(),
            "offset_mm": 1e3 * float(np.linalg.norm(self.slip_pos)),
            "offset_rad": float(self.slip_rot),
            "slipped_mm": 1e3 * self.slip_path,
            "slipped_rad": self.slip_turn,
            "grip_n": float(g.grip) if g is not None else float("inf"),
            "axial_limit_n": float(g.axial) if g is not None else float("inf"),
        }


def coupling_wrenches_law(
    model: mujoco.MjModel, data: mujoco.MjData, index: StrappedIndex, K: np.ndarray, D: np.ndarray, law: CouplingLaw
) -> np.ndarray:
    """``coupling_wrenches`` by ``law`` (its grasp's slip state advanced by this substep)."""
    out = np.empty((len(index.couplings), 6))
    for c, (se, sh) in enumerate(zip(index.exo_sites, index.human_sites, strict=True)):
        exo = (data.site_xpos[se], data.site_xmat[se], site_twist(model, data, se))
        hum = (data.site_xpos[sh], data.site_xmat[sh], site_twist(model, data, sh))
        out[c] = law.wrench(c, *exo, *hum, K[c], D[c])
    return out
