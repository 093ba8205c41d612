"""Rotation and unit-quaternion helpers (scalar-first quaternions, MuJoCo's convention).

The orientation error is the paper's eq. (38); see ``orientation_error``.
"""

from __future__ import annotations

import numpy as np

QUAT_NORM_TOL = 1e-6


def skew(v: np.ndarray) -> np.ndarray:
    """The cross-product matrix (v×): skew(v) @ w == np.cross(v, w)."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b for 3-vectors (several times faster than ``np.cross`` on single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def check_unit_quaternion(q: np.ndarray, name: str = "quaternion") -> np.ndarray:
    """Return ``q`` as a float array of shape (4,) or raise ValueError if it is not a unit quaternion."""
    q = np.asarray(q, dtype=float)
    if q.shape != (4,):
        raise ValueError(f"{name} must have shape (4,) [w, x, y, z], got shape {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError(f"{name} must be finite, got {q}")
    n = float(np.linalg.norm(q))
    if abs(n - 1.0) > QUAT_NORM_TOL:
        raise ValueError(f"{name} must be a unit quaternion (|q| = 1 within {QUAT_NORM_TOL}), got |q| = {n:.9g}")
    return q


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a ⊗ b, scalar first."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate (= inverse for a unit quaternion)."""
    return np.array([q[0], -q[1], -q[2], -q[3]])


def mat_from_quat(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion [w, x, y, z]."""
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def quat_from_mat(R: np.ndarray) -> np.ndarray:
    """Unit quaternion [w, x, y, z] with w ≥ 0 of a rotation matrix (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0.0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = np.array([0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s])
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = np.array([(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s])
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = np.array([(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s])
    else:
        s = 2.0 * np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = np.array([(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s])
    if q[0] < 0.0:
        q = -q
    return q / np.linalg.norm(q)


def mat_from_rotvec(r: np.ndarray) -> np.ndarray:
    """Rodrigues' formula: exp((r×))."""
    theta = float(np.linalg.norm(r))
    K = skew(r)
    if theta < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + (np.sin(theta) / theta) * K + ((1.0 - np.cos(theta)) / theta**2) * (K @ K)


def rotvec_from_quat(q: np.ndarray) -> np.ndarray:
    """Rotation vector (axis·angle, angle in [0, π]) of a unit quaternion."""
    q = q if q[0] >= 0.0 else -q
    v = q[1:]
    s = float(np.linalg.norm(v))
    if s < 1e-12:
        return 2.0 * v
    return (2.0 * np.arctan2(s, q[0]) / s) * v


def rotvec_from_mat(R: np.ndarray) -> np.ndarray:
    """log(R) as a rotation vector."""
    return rotvec_from_quat(quat_from_mat(R))


def orientation_error(quat_d: np.ndarray, quat: np.ndarray) -> np.ndarray:
    """Quaternion orientation error, paper eq. (38): e_o = η ε_d − η_d ε − (ε_d×) ε.

    This is the vector part of Q_d ⊗ Q⁻¹, expressed in the base frame; ‖e_o‖ = |sin(θ/2)| and
    e_o ≈ ½ rotvec(R_d Rᵀ) for small errors. If Q_d·Q < 0 the desired quaternion is flipped first
    (same rotation, other hemisphere), otherwise the error would drive the arm the long way round.
    """
    quat_d = np.asarray(quat_d, dtype=float)
    quat = np.asarray(quat, dtype=float)
    if float(quat_d @ quat) < 0.0:
        quat_d = -quat_d
    eta_d, eps_d = quat_d[0], quat_d[1:]
    eta, eps = quat[0], quat[1:]
    return eta * eps_d - eta_d * eps - cross3(eps_d, eps)
