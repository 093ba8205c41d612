"""The person's own redundancy resolution: the intended joint path q_int(t) of a movement plan.

Seven joints place a three-dimensional hand point, so the person chooses among infinitely many joint motions. Here
they choose by a weighted pseudoinverse in the velocity domain (Zhang, Kuo & Chaffin 1998, J. Biomech.
31:1035–1042: a time-invariant weighting of the joints fitted seated reaches to < 5° RMS) with their own preferred
posture in its null space:

    q̇ = J_W⁺ (ẋ_d + ξ (x_d − x)) + (I − J_W⁺ J) (q̇_p + k_n (q_p − q)),   J_W⁺ = W⁻¹Jᵀ (J W⁻¹ Jᵀ + λ² I)⁻¹,

x_d(t) the minimum-jerk hand path (``min_jerk``), W = diag(w) the person's joint weights (a joint of weight w moves
as if w times as costly), q_p(t) = q₀ + (q_f − q₀) s(t) the person's posture plan from the movement's start
posture to the drawn target posture (the posture the sources' joint-angle boxes describe; its hand point is the
target, so the hand path ends there and the posture converges to it). This is not the exo's CLIK (whose null space
pulls toward the middle of the exo's joint ranges with the controllers' gains): the person's joint path is their
own, and an exo that tracks its own inverse kinematics of the same hand path would not follow it.

Weights: proximal joints (shoulder, elbow) 1, distal (forearm, wrist) 4 (stated: the forearm and wrist contribute
little to the transport of the hand; Zhang 1998's weight values were not reached), each × a per-person factor
log-uniform in ``weight_scale`` (default ×0.5–2, a proposal). ξ = 50 s⁻¹ and k_n = 5 s⁻¹ (stated: the hand path is
tracked within 0.6 mm at the table's 5 ms spacing, ξ·Δt = 0.25; the posture converges within a pause); λ = 0.01 m
(only near a singular arm)."""

from __future__ import annotations

import numpy as np

from exo_gym.leading.arm_alone import ArmAlone
from exo_gym.leading.min_jerk import min_jerk_profile
from exo_gym.leading.movements import MovementPlan

PATH_DT = 0.005
"""Sample time (s) of the intended joint path's table (interpolated to every substep by a cubic Hermite spline)."""
NOMINAL_WEIGHTS = np.array([1.0, 1.0, 1.0, 1.0, 4.0, 4.0, 4.0])
HAND_GAIN = 50.0  # ξ, 1/s
POSTURE_GAIN = 5.0  # k_n, 1/s
DAMPING = 0.01  # λ, m


def hand_targets(arm: ArmAlone, plan: MovementPlan) -> np.ndarray:
    """(m, 3) the hand point of every target posture (the person's forward kinematics); stored in the plan."""
    plan.hand_targets = np.array([arm.hand(q) for q in plan.postures])
    return plan.hand_targets


def intended_path(
    arm: ArmAlone, plan: MovementPlan, q0: np.ndarray, weights: np.ndarray, duration: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The person's intended joint path from ``q0``: (times (r,), q rows (r, 7), hand path x_d rows (r, 3)) every
    ``PATH_DT`` up to ``duration`` (see the module docstring). ``plan.hand_targets`` must be set."""
    times = np.arange(int(np.ceil(duration / PATH_DT)) + 2) * PATH_DT
    w_inv = 1.0 / np.asarray(weights, dtype=float)
    q = np.clip(np.asarray(q0, dtype=float), arm.lower, arm.upper)
    rows, xd_rows = np.empty((len(times), 7)), np.empty((len(times), 3))
    # each movement starts where the previous one's plan ended: its hand target and its target posture
    x_from = [arm.hand(q)] + [x for x in plan.hand_targets[:-1]]
    q_from = [q.copy()] + [p for p in plan.postures[:-1]]
    for r, t in enumerate(times):
        i = int(np.searchsorted(plan.starts, t, side="right")) - 1
        if i < 0:
            x_d, v_d, q_p, qd_p = x_from[0], np.zeros(3), q_from[0], np.zeros(7)
        else:
            s, sd, _ = min_jerk_profile(np.array([t - plan.starts[i]]), float(plan.durations[i]))
            dx, dq = plan.hand_targets[i] - x_from[i], plan.postures[i] - q_from[i]
            x_d, v_d = x_from[i] + s[0] * dx, sd[0] * dx
            q_p, qd_p = q_from[i] + s[0] * dq, sd[0] * dq
        rows[r], xd_rows[r] = q, x_d
        if r == len(times) - 1:
            break
        x, J = arm.hand_jacobian(q)
        JWi = J * w_inv  # J W⁻¹
        pinv = JWi.T @ np.linalg.inv(JWi @ J.T + DAMPING**2 * np.eye(3))  # W⁻¹Jᵀ(JW⁻¹Jᵀ + λ²I)⁻¹
        z = qd_p + POSTURE_GAIN * (q_p - q)
        qd = pinv @ (v_d + HAND_GAIN * (x_d - x)) + z - pinv @ (J @ z)
        q = np.clip(q + PATH_DT * qd, arm.lower, arm.upper)
    return times, rows, xd_rows
