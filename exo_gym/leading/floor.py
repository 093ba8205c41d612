r"""The misalignment floor of an episode: the interaction force that remains when the exo takes, at every instant,
the posture that best fits the person's free-arm posture, the force no exo controller can remove.

The person's and the exo's joint centres differ (the drawn misalignment), so with three couplings on a 7-DoF exo
there is in general no exo posture that leaves every strap at rest. For the person at their free-arm posture
q_free(t) (``free_arm.simulate_free_arm``: where they would be without the exo), the floor posture of the exo is the
one that minimises the straps' elastic energy,

    q_e*(t) = argmin_{q_e} Σ_c ½ e_cᵀ K_c e_c,   e_c = [R_eᵀ (p_h − p_e); log(R_eᵀ R_h)]   (coupling c's deflection,
                                                                                        ``exo_gym.strapped.coupling``)

solved by damped Gauss–Newton (``floor_postures``, warm-started from the previous sample, within the exo's joint
limits), and the floor force is F_floor(t) = √(Σ_c ‖K_t,c ∘ e_p,c(q_e*, q_free)‖²), the static force at that
posture. Why this floor: it depends on the person and the straps only (never on the controller, so a reward
above it cannot be gamed), it is zero without misalignment, and any exo posture other than q_e* (the exo's own
joint-space copy of the person's angles included: it makes 20–25 N on seed 0 where the compliant exos make 14 N)
strains the straps more, statically. Moving straps add damping forces and the person's reaction, which a
controller can change; they lie above the floor. ``q_e*`` is also the oracle exo's path in the tests.

Samples every ``FLOOR_DT`` (10 ms, the env's control period), interpolated linearly to the substeps.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from exo_gym.strapped.compose import StrappedIndex
from exo_gym.strapped.coupling import rotation_log

FLOOR_DT = 0.01
"""s: the floor's sample time."""
ITERATIONS = 6
DAMPING = 1e-6


@dataclass
class FloorRun:
    """The floor of an episode: sample times (r,), the exo's floor postures (r, n), every coupling's static force
    magnitude (r, nc) in N, and ``force_at(k)``, √Σ_c of the substep k's interpolated force."""

    times: np.ndarray
    q_exo: np.ndarray
    force: np.ndarray
    dt: float

    def __post_init__(self) -> None:
        self.total = np.sqrt(np.sum(self.force**2, axis=1))

    def total_at_substeps(self, n_substeps: int) -> np.ndarray:
        """(n_substeps,) the floor force √Σ_c‖f_c‖² (N) at every substep."""
        t = np.arange(n_substeps) * self.dt
        return np.interp(t, self.times, self.total)


def _deflections(
    model: mujoco.MjModel, data: mujoco.MjData, index: StrappedIndex, jac: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(e (nc·6,), ∂e/∂q_e (nc·6, n)) of the current kinematics (rest poses coincident: the strap-in's)."""
    nc, n = len(index.couplings), index.n_exo
    e, J = np.empty(6 * nc), np.empty((6 * nc, n))
    for c, (se, sh) in enumerate(zip(index.exo_sites, index.human_sites, strict=True)):
        R_e = data.site_xmat[se].reshape(3, 3)
        R_h = data.site_xmat[sh].reshape(3, 3)
        e[6 * c : 6 * c + 3] = R_e.T @ (data.site_xpos[sh] - data.site_xpos[se])
        e[6 * c + 3 : 6 * c + 6] = rotation_log(R_e.T @ R_h)
        mujoco.mj_jacSite(model, data, jac[:3], jac[3:], int(se))
        J[6 * c : 6 * c + 3] = -R_e.T @ jac[:3, index.exo_dof]
        J[6 * c + 3 : 6 * c + 6] = -R_e.T @ jac[3:, index.exo_dof]
    return e, J


def floor_postures(  # noqa: PLR0913  # the composed model, its index, the straps, the person's path, start, limits
    model: mujoco.MjModel,
    index: StrappedIndex,
    K: np.ndarray,
    q_person: np.ndarray,
    q_exo0: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """(q_e* (r, n), static force magnitudes (r, nc)) for the person's postures ``q_person`` (r, 7): damped
    Gauss–Newton on Σ_c ½ e_cᵀ K_c e_c (``K`` (nc, 6) the straps' stiffness), warm-started from ``q_exo0``."""
    d = mujoco.MjData(model)
    jac = np.zeros((6, model.nv))
    w = np.asarray(K, dtype=float).reshape(-1)
    q = np.clip(np.asarray(q_exo0, dtype=float), lower, upper)
    out_q, out_f = np.empty((len(q_person), index.n_exo)), np.empty((len(q_person), len(index.couplings)))
    for r, qh in enumerate(q_person):
        d.qpos[index.human_qpos] = qh
        for _ in range(ITERATIONS):
            d.qpos[index.exo_qpos] = q
            mujoco.mj_kinematics(model, d)
            mujoco.mj_comPos(model, d)
            e, J = _deflections(model, d, index, jac)
            JW = J.T * w
            step = np.linalg.solve(JW @ J + DAMPING * np.eye(index.n_exo), -(JW @ e))
            q = np.clip(q + step, lower, upper)
            if np.max(np.abs(step)) < 1e-7:
                break
        d.qpos[index.exo_qpos] = q
        mujoco.mj_kinematics(model, d)
        mujoco.mj_comPos(model, d)
        e, _ = _deflections(model, d, index, jac)
        out_q[r] = q
        f = (K[:, :3] * e.reshape(-1, 6)[:, :3]).reshape(-1, 3)
        out_f[r] = np.linalg.norm(f, axis=1)
    return out_q, out_f


def misalignment_floor(  # noqa: PLR0913  # as floor_postures, plus the substep's spacing
    model: mujoco.MjModel,
    index: StrappedIndex,
    K: np.ndarray,
    q_free: np.ndarray,
    dt: float,
    q_exo0: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
) -> FloorRun:
    """The episode's floor (``FloorRun``) along the free arm's postures ``q_free`` (substeps of ``dt``)."""
    stride = max(1, int(round(FLOOR_DT / dt)))
    rows = np.arange(0, len(q_free), stride)
    q_e, f = floor_postures(model, index, K, q_free[rows], q_exo0, lower, upper)
    return FloorRun(times=rows * dt, q_exo=q_e, force=f, dt=dt)
