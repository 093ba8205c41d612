"""Errors of the controllers: a numerical failure is not bad input.

``ControllerDivergence`` (a ``FloatingPointError``) says which estimate or quantity failed, of which link or
joint, with its value; an env or a hardware loop catches it and stops cleanly. Bad input raises ``ValueError``.
"""

from __future__ import annotations

import math

import numpy as np


class ControllerDivergence(FloatingPointError):
    """A controller's numbers diverged (an estimate overflowed or left the positive-definite cone, a
    non-finite torque, a failed eigendecomposition)."""


NUMERICAL_ERRORS = (FloatingPointError, OverflowError, ZeroDivisionError, np.linalg.LinAlgError)
"""The exceptions that mean a numerical failure (``ControllerDivergence`` is one of them)."""


ROUNDOFF_EIG_FACTOR = 32.0
"""λ_min(L̂) within ``ROUNDOFF_EIG_FACTOR · u · ‖L̂‖_F`` of zero cannot be told from zero in double precision: a
backward-stable symmetric eigensolver (LAPACK's, or the kernels' 4×4 Jacobi) returns each eigenvalue to within
p(n)·u·‖L̂‖₂ (Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed., §7 and Weyl's theorem), and a
Cholesky factorisation of a 4×4 matrix succeeds whenever λ_min > n(n+1)·u·‖L̂‖ = 20 u ‖L̂‖ (ibid., Theorem 10.7),
so 32 covers both: a Cholesky that fails always has a λ_min below this bound."""


def eig_roundoff(phi: np.ndarray) -> float:
    """The round-off bound of λ_min(f(φ)): ``ROUNDOFF_EIG_FACTOR · u · ‖f(φ)‖_F`` (u = 2⁻⁵³)."""
    from controllers.rigid_body import pseudo_inertia

    return ROUNDOFF_EIG_FACTOR * 2.0**-53 * float(np.linalg.norm(pseudo_inertia(np.asarray(phi, dtype=float))))


def estimate_failure(
    joint_names: tuple[str, ...] | list[str],
    min_eig_L: np.ndarray,
    phi_hat: np.ndarray,
    motor_inertia: np.ndarray,
) -> str | None:
    """The first way the estimates of a controller are broken, as a sentence naming the link and the value, or
    None: a non-finite link pseudo-inertia L̂; one whose λ_min is within round-off of zero (an estimate that grew
    until its condition number passed 1/u, where no solver can tell L̂ ≻ 0, and the compiled path's Cholesky test
    and numpy's eigvalsh disagree on its sign); one with λ_min ≤ 0 beyond round-off (physically inconsistent); or a
    non-finite or non-positive motor inertia Î."""
    phi_hat = np.asarray(phi_hat, dtype=float)
    # ‖f(φ)‖_F ≤ 4 max|L_ij| ≤ 6 max|φ_k|: above 192 u max|φ| a λ_min is surely clear of its round-off bound
    cheap = 6.0 * ROUNDOFF_EIG_FACTOR * 2.0**-53 * np.max(np.abs(phi_hat), axis=1)
    for i, name in enumerate(joint_names):
        lam, m = float(min_eig_L[i]), float(phi_hat[i, 0])
        if not np.all(np.isfinite(phi_hat[i])) or not math.isfinite(lam):
            return (
                f"link {i + 1} ({name}) parameter estimate is not finite "
                f"(mass estimate {m:.3g} kg, λ_min(L̂) = {lam:.3g})"
            )
        if lam <= cheap[i]:
            bound = eig_roundoff(phi_hat[i])
            if abs(lam) <= bound:
                return (
                    f"link {i + 1} ({name}) pseudo-inertia estimate left the positive-definite cone within round-off: "
                    f"λ_min(L̂) = {lam:.3g} is inside its round-off bound "
                    f"±{bound:.3g} (32·u·‖L̂‖_F, ‖L̂‖_F = {bound / (ROUNDOFF_EIG_FACTOR * 2.0**-53):.3g}; mass estimate "
                    f"{m:.3g} kg): L̂ ≻ 0 can no longer be told in double precision"
                )
        if lam <= 0.0:
            return (
                f"link {i + 1} ({name}) pseudo-inertia estimate left the positive-definite cone: "
                f"λ_min(L̂) = {lam:.3g} (mass estimate {m:.3g} kg)"
            )
    for i, name in enumerate(joint_names):
        im = float(motor_inertia[i])
        if not (math.isfinite(im) and im > 0.0):
            return f"motor inertia estimate of joint {i + 1} ({name}) is {im:.3g} kg·m² (must be finite and > 0)"
    return None
