"""Random physical rigid bodies for the algebra and adaptation tests (one generator for both)."""

from __future__ import annotations

import numpy as np

from controllers.rigid_body import phi_from_mass_com_inertia


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q @ np.diag(np.sign(np.diag(R)))
    if np.linalg.det(Q) < 0:
        Q[:, 0] = -Q[:, 0]
    return Q


def random_body(rng: np.random.Generator) -> tuple[float, np.ndarray, np.ndarray]:
    """m, CoM and I_c of a random physical body (principal moments from positive second moments)."""
    m = float(rng.uniform(0.1, 10.0))
    com = rng.uniform(-1.0, 1.0, 3)
    a = m * rng.uniform(0.001, 0.5, 3)  # ∫ x², ∫ y², ∫ z² about the CoM, principal axes
    R = random_rotation(rng)
    Ic = R @ np.diag([a[1] + a[2], a[0] + a[2], a[0] + a[1]]) @ R.T
    return m, com, Ic


def random_phi(rng: np.random.Generator) -> np.ndarray:
    return phi_from_mass_com_inertia(*random_body(rng))
