"""Minimum-jerk hand paths (Flash & Hogan 1985, J. Neurosci. 5(7):1688–1703; the closed form of Hogan 1984).

The hand path that minimises ½∫₀ᵀ ‖d³x/dt³‖² dt with zero velocity and acceleration at both ends is the straight
line x(t) = x₀ + (x_f − x₀) s(τ), τ = t/T, with

    s(τ) = 10τ³ − 15τ⁴ + 6τ⁵,   ṡ = (30τ² − 60τ³ + 30τ⁴)/T,   s̈ = (60τ − 180τ² + 120τ³)/T²,

so the peak speed is 1.875 D/T at τ = ½ (D = ‖x_f − x₀‖) and the peak acceleration 10/√3 · D/T². Flash & Hogan
measured unconstrained point-to-point movements in a horizontal plane; for the 3-D activities of daily living here
the straight path is the stated approximation (Fligge, McIntyre & van der Smagt 2012 found bell-shaped 3-D speed
profiles consistent with it for fast reaches)."""

from __future__ import annotations

import numpy as np

PEAK_SPEED_FACTOR = 1.875
"""v_peak = 1.875 D/T (ṡ(½) · T)."""


def min_jerk_profile(t: np.ndarray, duration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(s, ṡ, s̈) of the minimum-jerk profile at the times ``t`` (s), 0 before the start, 1 (at rest) after T."""
    if not duration > 0.0:
        raise ValueError(f"a movement's duration must be > 0, got {duration!r}")
    tau = np.clip(np.asarray(t, dtype=float) / duration, 0.0, 1.0)
    t2, t3 = tau * tau, tau * tau * tau
    s = t3 * (10.0 - 15.0 * tau + 6.0 * t2)
    sd = 30.0 * t2 * (1.0 - tau) ** 2 / duration
    sdd = (60.0 * tau - 180.0 * t2 + 120.0 * t3) / duration**2
    inside = (np.asarray(t) > 0.0) & (np.asarray(t) < duration)
    return s, np.where(inside, sd, 0.0), np.where(inside, sdd, 0.0)


def min_jerk_path(
    x0: np.ndarray, xf: np.ndarray, duration: float, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions, velocities and accelerations (len(t), d) of the straight minimum-jerk path from ``x0`` to ``xf``."""
    s, sd, sdd = min_jerk_profile(t, duration)
    d = np.asarray(xf, dtype=float) - np.asarray(x0, dtype=float)
    return np.asarray(x0, dtype=float) + s[:, None] * d, sd[:, None] * d, sdd[:, None] * d
