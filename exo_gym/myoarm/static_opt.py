"""Static optimisation: the muscle activations that make a desired joint torque (docs/design.md, "The muscled wearer
(myoarm)").

At a fixed state (muscle lengths and velocities), MuJoCo's muscle force is affine in the activation a ∈ [0, 1]:
f = g(l, v) a + p(l) (``mju_muscleGain``: −F₀ FL(l) FV(v), ``mju_muscleBias``: −F₀ FP(l)), and the joint torque is
τ = R f with R = ∂l/∂q transposed (MuJoCo's ``actuator_moment``, here taken to the person's independent
coordinates). The activations of a desired torque τ_d are the classic static optimisation (Crowninshield & Brand
1981; Anderson & Pandy 2001 for its validity in slow movements):

    min Σ aᵢ²   subject to   A a = b,  0 ≤ a ≤ 1,      A = R diag(g),  b = τ_d − R p (or τ_d: see ``target``)

solved here as the penalised box-constrained least squares

    min ½ ‖a‖² + ½ w ‖A a − b‖²   subject to   0 ≤ a ≤ 1

which is the constrained problem to O(1/w) where τ_d is feasible, and the least-squares compromise (the torque as
close as the muscles can make it, then the least effort) where it is not: a torque beyond the person's strength
saturates cleanly at a = 1 and the residual b − A a is reported. ``solve_activations`` is a primal active-set
method (every iteration one k × k solve, k = 7 coordinates, by the Woodbury identity; warm-started from the previous
step), with ``solve_activations_reference`` (scipy's bounded least squares on the stacked system) as
its fallback and its reference in the tests.

These are the Python references; the wearer runs their numba twins (``exo_gym.myoarm.static_opt_kernel``: the same
active-set method, MuJoCo's muscle curves, the moments from the sparse ``actuator_moment``), which
tests/test_static_opt_twin.py holds to them.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

#: Penalty weight w of the torque equation, (N·m)⁻². With the arm's smallest coordinate "strength" ‖A‖² ≈ 1–10 N·m²
#: (pro/supination, wrist deviation), a feasible torque is reproduced to ~|b| / (w λ_min(AAᵀ)) ≈ 1e-5 of itself.
PENALTY = 1e6
MAX_ITERATIONS = 400


@dataclass
class Activations:
    """A static optimisation's result: the activations ``a`` (m,), the torque residual b − A a (k,) (N·m),
    the iterations and whether the active-set method converged (False: the reference solver's answer)."""

    a: np.ndarray
    residual: np.ndarray
    iterations: int
    converged: bool


def _check(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    A = np.asarray(A, dtype=float)
    b = np.asarray(b, dtype=float)
    if A.ndim != 2 or b.shape != (A.shape[0],):
        raise ValueError(f"static optimisation needs A (k, m) and b (k,), got {A.shape} and {b.shape}")
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(b))):
        raise ValueError("static optimisation: A and b must be finite")
    return A, b


def solve_activations_reference(A: np.ndarray, b: np.ndarray, weight: float = PENALTY) -> Activations:
    """The reference: scipy's ``lsq_linear`` (bounded-variable least squares) on [√w A; I] a ≈ [√w b; 0]."""
    from scipy.optimize import lsq_linear  # here, not at the top: importing scipy is most of `import exo_gym`

    A, b = _check(A, b)
    m = A.shape[1]
    sw = np.sqrt(weight)
    res = lsq_linear(
        np.vstack([sw * A, np.eye(m)]),
        np.concatenate([sw * b, np.zeros(m)]),
        bounds=(0.0, 1.0),
        method="bvls",
        tol=1e-12,
    )
    a = np.clip(res.x, 0.0, 1.0)
    return Activations(a=a, residual=b - A @ a, iterations=int(res.nit), converged=True)


def solve_activations(
    A: np.ndarray, b: np.ndarray, weight: float = PENALTY, start: np.ndarray | None = None
) -> Activations:
    """min ½‖a‖² + ½ w‖Aa − b‖², 0 ≤ a ≤ 1 (the Hessian H = I + w AᵀA), by a primal active-set method: the muscles
    are free or held at a bound; each iteration minimises over the free ones with the others held (by the Woodbury
    identity, one k × k solve: a_F = w A_Fᵀ (I + w A_F A_Fᵀ)⁻¹ (b − A_U 1)), steps toward that minimum until a
    muscle reaches a bound (it is then held there), and once at the minimum releases the held muscle whose
    multiplier has the wrong sign (the largest). Finite; ``start`` (e.g. the previous step's activations) is a warm
    start: a slowly changing torque then takes a few iterations. The reference solver answers if it has not
    converged in ``MAX_ITERATIONS`` (``converged`` False)."""
    A, b = _check(A, b)
    k, m = A.shape
    eye = np.eye(k)
    if start is None:  # the unconstrained minimum, clipped
        a = np.clip(weight * (A.T @ np.linalg.solve(eye + weight * (A @ A.T), b)), 0.0, 1.0)
    else:
        a = np.clip(np.asarray(start, dtype=float), 0.0, 1.0).copy()
    lower, upper = a <= 0.0, a >= 1.0
    # the gradient's rounding error bound (|a| ≤ 1), with a margin: a multiplier below it is taken as zero
    absA = np.abs(A)
    tol = 1e-12 + 100.0 * np.finfo(float).eps * weight * (absA.T @ (absA.sum(axis=1) + np.abs(b)))
    for it in range(1, MAX_ITERATIONS + 1):
        free = ~(lower | upper)
        if free.any():
            Af = A[:, free]
            target = weight * (Af.T @ np.linalg.solve(eye + weight * (Af @ Af.T), b - A[:, upper].sum(axis=1)))
            p = target - a[free]
            with np.errstate(divide="ignore", invalid="ignore"):
                to_bound = np.where(p < 0.0, -a[free] / p, np.where(p > 0.0, (1.0 - a[free]) / p, np.inf))
            j = int(np.argmin(to_bound))
            if to_bound[j] < 1.0:  # a muscle reaches a bound first: step there and hold it
                a[free] += to_bound[j] * p
                i = np.flatnonzero(free)[j]
                if p[j] < 0.0:
                    a[i], lower[i] = 0.0, True
                else:
                    a[i], upper[i] = 1.0, True
                continue
            a[free] = target
        grad = a + weight * (A.T @ (A @ a - b))
        wrong = np.where(lower, -grad, 0.0) + np.where(upper, grad, 0.0) - tol
        i = int(np.argmax(wrong))
        if wrong[i] <= 0.0:
            return Activations(a=a, residual=b - A @ a, iterations=it, converged=True)
        lower[i] = upper[i] = False
    ref = solve_activations_reference(A, b, weight)
    ref.converged, ref.iterations = False, MAX_ITERATIONS
    return ref


def muscle_gain_bias(model: mujoco.MjModel, data: mujoco.MjData, muscles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(g, p), each (m,): the muscles' force f = g a + p at the current lengths and velocities (MuJoCo's muscle
    model, ``mju_muscleGain`` / ``mju_muscleBias``; needs ``mj_fwdPosition`` / ``mj_fwdVelocity`` of the state,
    e.g. after ``mj_step1``). Forces are negative (a muscle pulls: its length shortens)."""
    g = np.empty(len(muscles))
    p = np.empty(len(muscles))
    for i, u in enumerate(muscles):
        length, vel = float(data.actuator_length[u]), float(data.actuator_velocity[u])
        lr, acc0 = model.actuator_lengthrange[u], float(model.actuator_acc0[u])
        g[i] = mujoco.mju_muscleGain(length, vel, lr, acc0, model.actuator_gainprm[u, :9])
        p[i] = mujoco.mju_muscleBias(length, lr, acc0, model.actuator_biasprm[u, :9])
    return g, p


def moment_matrix(model: mujoco.MjModel, data: mujoco.MjData, muscles: np.ndarray, dofs: np.ndarray) -> np.ndarray:
    """(m, len(dofs)) MuJoCo's actuator moments (∂ length / ∂ q, times the gear) of the muscles on the dofs."""
    dense = np.zeros((model.nu, model.nv))
    mujoco.mju_sparse2dense(dense, data.actuator_moment, data.moment_rownnz, data.moment_rowadr, data.moment_colind)
    return dense[np.ix_(muscles, dofs)]
