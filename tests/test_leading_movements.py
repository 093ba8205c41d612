"""The leading person's own movements (exo_gym.leading: min_jerk, movements, redundancy): the minimum-jerk path's
closed form, the drawn plans, and the person's own inverse kinematics reaching the drawn targets."""

from __future__ import annotations

import numpy as np
import pytest

from exo_gym.leading.arm_alone import ArmAlone
from exo_gym.leading.min_jerk import PEAK_SPEED_FACTOR, min_jerk_path, min_jerk_profile
from exo_gym.leading.movements import MOVEMENT_KINDS, MovementRanges, draw_plan, joint_box
from exo_gym.leading.redundancy import NOMINAL_WEIGHTS, PATH_DT, hand_targets, intended_path
from exo_gym.model import EXO_ARM_XML
from exo_gym.strapped.compose import compose_strapped


@pytest.fixture(scope="module")
def arm() -> ArmAlone:
    s = compose_strapped(EXO_ARM_XML)
    a = ArmAlone(s.model, s.index)
    a.copy_from(s.model)
    a.exo_lower, a.exo_upper = s.model.jnt_range[s.index.exo_qpos].T  # type: ignore[attr-defined]
    return a


def test_min_jerk_endpoints_and_peak_speed() -> None:
    """x(0) = x0, x(T) = xf at rest; peak speed 1.875 D/T at T/2 and peak acceleration 10/√3 D/T² (Flash & Hogan
    1985), on a fine grid (the grid's error is O(dt²))."""
    x0, xf, T = np.array([0.1, -0.2, 0.3]), np.array([0.4, 0.1, -0.1]), 1.3
    t = np.linspace(0.0, T, 130001)
    x, v, a = min_jerk_path(x0, xf, T, t)
    D = float(np.linalg.norm(xf - x0))
    np.testing.assert_allclose(x[0], x0, atol=1e-15)
    np.testing.assert_allclose(x[-1], xf, atol=1e-12)
    assert np.abs(v[[0, -1]]).max() == 0.0 and np.abs(a[[0, -1]]).max() == 0.0
    speed = np.linalg.norm(v, axis=1)
    assert abs(speed.max() - PEAK_SPEED_FACTOR * D / T) < 1e-9 * D / T
    assert abs(t[np.argmax(speed)] - T / 2) < 2 * (t[1] - t[0])
    assert abs(np.linalg.norm(a, axis=1).max() - 10 / np.sqrt(3) * D / T**2) < 1e-6 * D / T**2
    # the velocity is the derivative of the position (central differences)
    np.testing.assert_allclose(np.gradient(x, t, axis=0)[1:-1], v[1:-1], atol=1e-6)
    s, _, _ = min_jerk_profile(np.array([-1.0, 2 * T]), T)
    np.testing.assert_array_equal(s, [0.0, 1.0])


def test_plan_draws_inside_the_sourced_boxes(arm: ArmAlone) -> None:
    """Every target posture lies in its kind's box (within the joint ranges), every movement time in
    0.9–1.4 s × the scale, the movements one after the other, the last one back to rest; same seed, same plan."""
    r = MovementRanges(n_movements=4, mt_scale=(1.5, 2.5))
    lo, hi = np.maximum(arm.lower, arm.exo_lower), np.minimum(arm.upper, arm.exo_upper)  # type: ignore[attr-defined]
    for seed in range(20):
        plan = draw_plan(np.random.default_rng(seed), r, lo, hi)
        assert plan.kinds[-1] == "rest" and all(k in MOVEMENT_KINDS for k in plan.kinds[:-1])
        for kind, q in zip(plan.kinds, plan.postures, strict=True):
            b_lo, b_hi = joint_box(kind, lo, hi)
            assert np.all(q >= b_lo) and np.all(q <= b_hi)
        assert np.all(plan.durations >= 0.9 * 1.5) and np.all(plan.durations <= 1.4 * 2.5)
        assert np.all(np.diff(plan.starts) > plan.durations[:-1])
        again = draw_plan(np.random.default_rng(seed), r, lo, hi)
        np.testing.assert_array_equal(again.postures, plan.postures)


def test_person_ik_reaches_the_drawn_targets(arm: ArmAlone) -> None:
    """The person's weighted-pseudoinverse path puts the hand on every drawn target by the end of its pause (within
    1 mm; measured < 0.05 mm on these seeds) and follows the minimum-jerk hand path on the way (within 1 mm), and
    ends in the drawn posture (within 1°), from the rest posture."""
    lo, hi = np.maximum(arm.lower, arm.exo_lower), np.minimum(arm.upper, arm.exo_upper)  # type: ignore[attr-defined]
    worst_end = worst_path = worst_q = 0.0
    for seed in range(6):
        plan = draw_plan(np.random.default_rng(seed), MovementRanges(), lo, hi)
        hand_targets(arm, plan)
        end = plan.end_time + 0.3
        t, q, x_d = intended_path(arm, plan, plan.rest, NOMINAL_WEIGHTS, end)
        hands = np.array([arm.hand(r) for r in q])
        worst_path = max(worst_path, float(np.linalg.norm(hands - x_d, axis=1).max()))
        for i in range(len(plan.starts)):
            t_next = plan.starts[i + 1] if i + 1 < len(plan.starts) else end
            r = int(np.floor((t_next - 1e-9) / PATH_DT))
            worst_end = max(worst_end, float(np.linalg.norm(hands[r] - plan.hand_targets[i])))
            worst_q = max(worst_q, float(np.degrees(np.abs(q[r] - plan.postures[i]).max())))
    assert worst_end < 1e-3, f"hand {1e3 * worst_end:.3f} mm from a target at the end of its pause"
    assert worst_path < 1e-3, f"hand {1e3 * worst_path:.3f} mm off the minimum-jerk path"
    assert worst_q < 1.0, f"posture {worst_q:.2f}° from the drawn one"


def test_the_persons_redundancy_is_their_own(arm: ArmAlone) -> None:
    """Other joint weights give the same hand path but another joint path (the redundancy is resolved by the
    person's own weights and posture plan, not fixed by the hand path): mid-movement the joint paths differ by
    > 0.3° (measured 0.79° on seed 3: the posture plan in the null space dominates, the weights split the rest)."""
    lo, hi = np.maximum(arm.lower, arm.exo_lower), np.minimum(arm.upper, arm.exo_upper)  # type: ignore[attr-defined]
    plan = draw_plan(np.random.default_rng(3), MovementRanges(n_movements=2), lo, hi)
    hand_targets(arm, plan)
    _, q1, x1 = intended_path(arm, plan, plan.rest, NOMINAL_WEIGHTS, plan.end_time)
    _, q2, x2 = intended_path(arm, plan, plan.rest, NOMINAL_WEIGHTS * np.array([4, 1, 0.25, 1, 1, 1, 1]), plan.end_time)
    np.testing.assert_allclose(x1, x2)
    mid = int((plan.starts[0] + 0.5 * plan.durations[0]) / PATH_DT)
    assert np.degrees(np.abs(q1[mid] - q2[mid]).max()) > 0.3
