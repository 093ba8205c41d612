"""The damped-least-squares step every inverse kinematics of the project takes, and its gains, declared once.

For a task Jacobian J (m×n, m task rows, n joints) and damping λ ≥ 0, with A = J Jᵀ + λ² 1 (m×m):

    Δq = J⁺ v + (1 − J⁺J) z,   J⁺ = Jᵀ A⁻¹   (the damped pseudo-inverse),

the joint step (or velocity) that best makes the task move by v, the damping trading accuracy for a bounded
step near singular poses (Nakamura & Hanafusa 1986, Wampler 1986), and the secondary joint motion z projected
into the null space of the task. Its callers:

* ``controllers.clik.CLIK`` (paper eq. 36): v = χ̇_d + ξ e, z = −k_n (q − q_pref), gains ``CLIK_GAINS``; it keeps
  A, J⁺ and N = 1 − J⁺J (``DampedPinv``) for the analytic q̈_r.
* ``exo_gym.strapped.wearer.clik_table``: the same CLIK on MuJoCo's Jacobians, integrated into a table of
  intended joint angles (``tests/test_dls.py`` holds its rows equal to ``CLIK`` on the same chain).
* ``exo_gym.strapped.strap_in.human_ik`` and ``exo_gym.myoarm.wearer.myo_ik``: iterated position IK that puts
  the person's coupling sites on the exo's, v = the sites' gaps, no null-space term, damping ``IK_DAMPING``.
* ``controllers.fast.kinematics._clik``, the numba twin: it multiplies the same step out as
  Δq = z + Jᵀ A⁻¹ (v − J z) and solves with a Cholesky factor; its gains are packed from the ``CLIK`` it is
  given (``tests/test_dls.py`` holds it equal to ``dls_step``).
* ``exo_gym.compiled.clik_kernel.dls_null_step``, the Cholesky form of the intended-motion table's twin
  (``clik_table`` by default; ``tests/test_clik_table_twin.py`` holds it equal to ``dls_step``).

Which floating-point operations are taken is part of the contract, since they keep the env's recorded results bit
for bit: without z the step is Jᵀ · solve(A, v), one LU solve of v and no inverse formed (the strap-in IK's
operations); with z, J⁺ = solve(A, J)ᵀ (one LU solve of J's columns) and N are formed, then J⁺ v + N z
(``clik_table_reference``'s operations; the env's default table comes from the twin's Cholesky form, equal to
round-off; the numpy CLIK, which runs in the env on ``backend="reference"`` and in the
handle-force adapter's default, formed J⁺ = Jᵀ · inv(A) until this module and agrees with that to round-off).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DLSGains:
    """Gains of the closed-loop inverse kinematics (eq. 36): ξ, λ and k_n."""

    xi: float = 25.0
    """Pose-error gain ξ (1/s; the paper's ξ = 25 I₆, Sec. V): how fast the pose error e is closed."""
    damping: float = 0.01
    """Damping λ of the least squares (m, rad): the singular values of J below λ are damped out."""
    null_space_gain: float = 1.0
    """Gain k_n (1/s) of the null-space task z = −k_n (q − q_pref) pulling toward the preferred posture."""

    def __post_init__(self) -> None:
        for name in ("xi", "damping", "null_space_gain"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {value}")


CLIK_GAINS = DLSGains()
"""The CLIK's defaults, used by ``controllers.clik.CLIK`` and ``exo_gym.strapped.wearer.clik_table``."""

IK_DAMPING = 0.02
"""Damping λ of the iterated position IK that straps a person in (``human_ik``, ``myo_ik``; m, rad): each
iteration's step is at most |v|/(2λ)."""


def damped_gram(J: np.ndarray, damping: float) -> np.ndarray:
    """A = J Jᵀ + λ² 1 (m×m) of a task Jacobian J (m×n): positive definite for λ > 0."""
    return J @ J.T + damping**2 * np.eye(J.shape[0])


@dataclass(frozen=True)
class DampedPinv:
    """The damped pseudo-inverse of one Jacobian J (m×n) and what is formed with it."""

    A: np.ndarray
    """J Jᵀ + λ² 1, (m, m)."""
    J_pinv: np.ndarray
    """J⁺ = Jᵀ A⁻¹ = solve(A, J)ᵀ (A is symmetric), (n, m)."""
    N: np.ndarray
    """The null-space projector 1 − J⁺J, (n, n)."""

    def step(self, v: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Δq = J⁺ v + N z (n,)."""
        return self.J_pinv @ v + self.N @ z


def damped_pinv(J: np.ndarray, damping: float) -> DampedPinv:
    """A = J Jᵀ + λ² 1, J⁺ = Jᵀ A⁻¹ (by a solve, no inverse formed) and N = 1 − J⁺J."""
    A = damped_gram(J, damping)
    J_pinv = np.linalg.solve(A, J).T
    return DampedPinv(A, J_pinv, np.eye(J.shape[1]) - J_pinv @ J)


def null_space_posture(q: np.ndarray, q_preferred: np.ndarray, gain: float) -> np.ndarray:
    """The secondary task z = −k_n (q − q_pref): a joint velocity toward the preferred posture."""
    return -gain * (q - q_preferred)


def dls_step(J: np.ndarray, v: np.ndarray, damping: float, z: np.ndarray | None = None) -> np.ndarray:
    """One damped-least-squares step Δq = J⁺ v + (1 − J⁺J) z (n,) of the task Jacobian J (m×n), the task motion
    v (m,), the damping λ and the optional null-space joint motion z (n,). Without z: Jᵀ · solve(J Jᵀ + λ² 1, v)."""
    if z is None:
        return J.T @ np.linalg.solve(damped_gram(J, damping), v)
    return damped_pinv(J, damping).step(v, z)
