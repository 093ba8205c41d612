"""The couplings that can let go (issue 29 item 6; docs/design.md §8, "Couplings that can let go"): the handle grasp
holds up to its grip limit μG and slips beyond it, remembering the slip; the straps stiffen exponentially with their
deflection (Schiebl et al. 2025) and equal the linear strap for small deflections; both are options of the strapped
wearer, off on the ExoArm ids (whose results tests/test_fixed_sequence.py holds), on in the leading envs, and they
keep the compiled loop off (its coupling twin is linear)."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import exo_gym  # noqa: F401
from exo_gym.strapped.coupling import (
    HANDLE_AXIS,
    HANDLE_DIAMETER,
    PERPENDICULAR_HOLD,
    STIFFENING_CAP,
    CouplingLaw,
    GraspLimit,
    coupling_wrench,
    stiffening_force,
    stiffening_slope,
)
from exo_gym.strapped.params import LETTING_GO, StrappedRanges, nonlinear_couplings_reason

COUPLINGS = ("upper_arm_cuff", "forearm_cuff", "handle")
EYE = np.eye(3)
ZERO6 = np.zeros(6)


def _make(env_id: str = "ExoArm-v1", **kwargs: Any) -> Any:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        return gym.make(env_id, **kwargs).unwrapped


def _handle_force(law: CouplingLaw, e: np.ndarray, K: np.ndarray) -> np.ndarray:
    """The handle coupling's force on the exo for the person's grip point displaced by ``e`` (exo site at the
    origin, both frames the world's, at rest)."""
    return law.wrench(2, np.zeros(3), EYE, ZERO6, e, EYE, ZERO6, K, np.zeros(6))[:3]


def test_the_grasp_holds_below_mu_g_and_slips_above_it_remembering_the_slip() -> None:
    """Grip G = 200 N, μ = 0.5: the limit along the bar is μG = 100 N (measured: the force follows K x = 8 N/mm up to
    x = 12.5 mm, then stays at 100.0 N while the grip point slides; back from 40 mm the grasp sticks at once, its
    force falling with the same slope, zero where the slip left the rest point, 27.5 mm, and −100 N at 15 mm)."""
    K = np.array([8000.0, 8000.0, 8000.0, 2.0, 2.0, 2.0])
    law = CouplingLaw(COUPLINGS, grasp=GraspLimit(200.0, 0.5))
    a = np.eye(3)[HANDLE_AXIS]
    up = np.linspace(0.0, 0.040, 81)
    f_up = np.array([_handle_force(law, x * a, K) @ a for x in up])
    holds = K[HANDLE_AXIS] * up <= 100.0
    np.testing.assert_allclose(f_up[holds], K[HANDLE_AXIS] * up[holds], rtol=1e-12)  # holds: the spring, no slip
    np.testing.assert_allclose(f_up[~holds], 100.0, rtol=1e-12)  # slips: the Coulomb limit μG
    assert law.slip_pos[HANDLE_AXIS] == pytest.approx(0.040 - 100.0 / 8000.0)  # the rest point moved along
    assert law.slip_path == pytest.approx(0.040 - 0.0125, rel=1e-9)
    n_slipped = law.take_step_slips()
    assert n_slipped == int(np.sum(~holds)) and law.take_step_slips() == 0
    down = np.linspace(0.040, 0.0, 81)
    f_down = np.array([_handle_force(law, x * a, K) @ a for x in down])
    sticks = down >= 0.0275 - 0.0125
    np.testing.assert_allclose(f_down[sticks], K[HANDLE_AXIS] * (down[sticks] - 0.0275), atol=1e-9)
    np.testing.assert_allclose(f_down[~sticks], -100.0, rtol=1e-12)  # slips back the other way at −μG


def test_the_grasp_holds_more_across_the_bar_and_a_torque_about_it() -> None:
    """Across the bar the fingers' wrap holds PERPENDICULAR_HOLD μG (1.85 × 100 N, Young et al. 2012's 75–94 % more),
    in any direction of the plane normal to the bar; about the bar μGD = 3.2 N·m (Pheasant); a load within every
    limit is the linear coupling's wrench exactly."""
    K = np.array([8000.0, 8000.0, 8000.0, 2.0, 2.0, 2.0])
    g = GraspLimit(200.0, 0.5)
    across = np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0)
    law = CouplingLaw(COUPLINGS, grasp=g)
    f = _handle_force(law, 0.05 * across, K)
    assert np.linalg.norm(f) == pytest.approx(PERPENDICULAR_HOLD * 100.0, rel=1e-12)
    np.testing.assert_allclose(f / np.linalg.norm(f), across, atol=1e-12)
    law = CouplingLaw(COUPLINGS, grasp=g)
    Rz = np.array([[np.cos(2.5), -np.sin(2.5), 0.0], [np.sin(2.5), np.cos(2.5), 0.0], [0.0, 0.0, 1.0]])
    n = law.wrench(2, np.zeros(3), EYE, ZERO6, np.zeros(3), Rz, ZERO6, K, np.zeros(6))[3:]
    assert n[HANDLE_AXIS] == pytest.approx(0.5 * 200.0 * HANDLE_DIAMETER, rel=1e-12)
    law = CouplingLaw(COUPLINGS, grasp=g)
    e, v = np.array([0.003, -0.002, 0.004]), np.array([0.01, 0.02, -0.03, 0.1, 0.0, 0.2])
    D = np.array([30.0, 30.0, 30.0, 0.5, 0.5, 0.5])
    w = law.wrench(2, np.zeros(3), EYE, ZERO6, e, EYE, v, K, D)
    np.testing.assert_allclose(w, coupling_wrench(np.zeros(3), EYE, ZERO6, e, EYE, v, K, D), atol=1e-12)
    assert law.slip_path == 0.0


def test_the_stiffening_matches_its_formula_and_the_linear_strap_for_small_deflections() -> None:
    """k(δ) = k0 e^{|δ|/δ0}, F = k0 δ0 (e^{|δ|/δ0} − 1) sign δ up to the cap 3 k0, linear beyond; F'(0) = k0 (the
    linear strap); measured for k0 = 4500 N/m, δ0 = 25 mm: 1.000, 1.105, 1.492, 2.718 × k0 at 0, 2.5, 10, 25 mm,
    capped at 3 × k0 from 27.5 mm."""
    k0, d0 = 4500.0, 0.025
    x = np.array([-0.06, -0.01, -1e-6, 0.0, 1e-6, 0.0025, 0.01, 0.025])
    inside = np.abs(x) <= d0 * np.log(STIFFENING_CAP)
    want = np.sign(x) * k0 * d0 * np.expm1(np.abs(x) / d0)
    np.testing.assert_allclose(stiffening_force(k0, x, d0)[inside], want[inside], rtol=1e-12)
    np.testing.assert_allclose(stiffening_slope(k0, x, d0)[inside], k0 * np.exp(np.abs(x[inside]) / d0), rtol=1e-12)
    xc = d0 * np.log(STIFFENING_CAP)
    assert stiffening_force(k0, -0.06, d0) == pytest.approx(-k0 * (d0 * (STIFFENING_CAP - 1.0) + 3.0 * (0.06 - xc)))
    assert stiffening_slope(k0, 0.06, d0) == pytest.approx(STIFFENING_CAP * k0)
    h = 1e-7  # the slope is the force's derivative, on both sides of the cap
    for xi in (0.001, 0.02, 0.04):
        num = (stiffening_force(k0, xi + h, d0) - stiffening_force(k0, xi - h, d0)) / (2 * h)
        assert num == pytest.approx(stiffening_slope(k0, xi, d0), rel=1e-6)
    # the cuff's wrench: the linear coupling's for a small deflection, the exponential for a large one
    K = np.array([2000.0, 4500.0, 4500.0, 2.0, 6.0, 6.0])
    D = np.array([20.0, 30.0, 30.0, 0.1, 0.1, 0.1])
    law = CouplingLaw(COUPLINGS, delta0=d0)
    v = np.array([0.01, -0.02, 0.0, 0.0, 0.1, 0.0])
    small = np.array([1e-5, -2e-5, 1.5e-5])
    w = law.wrench(0, np.zeros(3), EYE, ZERO6, small, EYE, v, K, D)
    lin = coupling_wrench(np.zeros(3), EYE, ZERO6, small, EYE, v, K, D)
    np.testing.assert_allclose(w, lin, rtol=1e-3, atol=1e-9)
    big = np.array([0.0, 0.02, 0.0])
    w = law.wrench(1, np.zeros(3), EYE, ZERO6, big, EYE, ZERO6, K, D)
    assert w[1] == pytest.approx(4500.0 * d0 * np.expm1(0.8), rel=1e-12)  # 1.53 × the linear strap's 90 N
    assert w[1] / (4500.0 * 0.02) == pytest.approx(np.expm1(0.8) / 0.8, rel=1e-12)
    hand = CouplingLaw(COUPLINGS, delta0=d0)  # the handle is a grasp, not a strap: linear without a grip limit
    np.testing.assert_allclose(
        hand.wrench(2, np.zeros(3), EYE, ZERO6, big, EYE, ZERO6, K, D),
        coupling_wrench(np.zeros(3), EYE, ZERO6, big, EYE, ZERO6, K, D),
        atol=1e-12,
    )


def test_the_exoarm_ids_keep_the_linear_couplings_and_the_compiled_loop() -> None:
    """Off by default: no law, no extra draws, the compiled loop's tables; on: the Python path, saying why."""
    assert nonlinear_couplings_reason(StrappedRanges()) is None
    env = _make("ExoArm-v1", episode_duration=0.1, compiled=True)
    env.reset(seed=0)
    assert env.wearer.law is None and env.wearer.compiled_tables() is env.wearer and env.compiled
    assert "grasp_slip" not in env.step(np.zeros(7))[4]
    on = _make("ExoArm-v1", episode_duration=0.1, compiled=True, human_options=dict(LETTING_GO))
    on.reset(seed=0)
    assert on.wearer.law is not None and on.wearer.compiled_tables() is None and not on.compiled
    assert "let go" in on.compiled_reason and "grip_force_range" in on.compiled_reason
    info = on.step(np.zeros(7))[4]
    assert info["grasp_slip"]["axial_limit_n"] == pytest.approx(on.wearer.law.grasp.axial)
    # the same draws as off up to the couplings' own (drawn last): the person's body and couplings are equal
    np.testing.assert_array_equal(on.wearer.params.coupling_stiffness, env.wearer.params.coupling_stiffness)
    np.testing.assert_array_equal(on.wearer.params.elbow_offset, env.wearer.params.elbow_offset)


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"grip_force_range": (0.0, 100.0)}, "grip_force_range must be"),
        ({"strap_stiffening_mm": (-1.0, 10.0)}, "strap_stiffening_mm"),
        ({"grip_force_range": (100.0, 200.0), "grip_friction": (0.0, 0.5)}, "grip_friction must be > 0"),
    ],
)
def test_bad_letting_go_options_are_value_errors(options: dict[str, Any], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        _make("ExoArm-v1", human_options=options)


def test_a_weak_grip_never_transmits_more_than_it_holds() -> None:
    """ExoArm-v1, zero action, a relaxed person: with a 20 N grip at a nominal man's strength (μ = 0.5: 10 N along
    the bar, 18.5 N across it, × the person's strength) the handle's largest force over 1 s stays within
    √(axial² + across²) and the grasp slips; with the default grasp the handle's peak is far above (measured, seed
    0: 12.68 N within 13.22 N, 5.9 mm slipped; the default grasp 26.02 N)."""
    weak = {"grip_force_range": (20.0, 20.0), "grip_friction": (0.5, 0.5), "intent": "relaxed"}
    peaks = {}
    for name, opts in (("weak", weak), ("default", {"intent": "relaxed"})):
        env = _make("ExoArm-v1", episode_duration=1.0, human_options=opts, compiled=False)
        env.reset(seed=0)
        peak, info = 0.0, {}
        while True:
            _, _, term, trunc, info = env.step(np.zeros(7))
            peak = max(peak, info["interaction_peak"]["handle"])
            if term or trunc:
                break
        peaks[name] = (peak, info.get("grasp_slip"))
        if name == "weak":  # the grip × the person's strength (their draws differ from the default's)
            g = env.wearer.law.grasp
            assert g.axial == pytest.approx(10.0 * env.wearer.motor.strength[0] / 60.0)
            bound = float(np.hypot(g.axial, g.normal))
    peak, slip = peaks["weak"]
    assert peak <= bound * (1 + 1e-9), peaks
    assert slip is not None and slip["slipped_mm"] > 1.0, peaks
    assert peaks["default"][0] > 1.5 * bound, peaks
    print(
        f"handle peak {peak:.2f} N within {bound:.2f} N, {slip['slipped_mm']:.1f} mm slipped; "
        f"default {peaks['default'][0]:.2f} N"
    )


def test_the_leading_envs_let_go_by_default() -> None:
    """ExoArmTransparency-v1's wearer has the grip limit (× their strength) and the stiffening straps drawn from
    ``LETTING_GO``, unless the user's options say otherwise."""
    env = _make("ExoArmTransparency-v1", episode_duration=0.2, human_options={"n_movements": 1, "floor": False})
    env.reset(seed=0)
    law = env.wearer.law
    lo, hi = LETTING_GO["strap_stiffening_mm"]
    assert law is not None and lo <= 1e3 * law.delta0 <= hi
    s = env.wearer.motor.strength[0] / 60.0
    assert LETTING_GO["grip_force_range"][0] * s <= law.grasp.grip <= LETTING_GO["grip_force_range"][1] * s
    assert "grasp_slip" in env.step(np.zeros(7))[4]
    off = _make(
        "ExoArmTransparency-v1",
        episode_duration=0.2,
        human_options={"n_movements": 1, "floor": False, "grip_force_range": (0, 0), "strap_stiffening_mm": (0, 0)},
    )
    off.reset(seed=0)
    assert off.wearer.law is None


def test_the_muscled_wearer_lets_go_on_the_python_couplings() -> None:
    """The myoarm wearer takes the same options (its grip a nominal man's: MoBL's muscles are fixed); its compiled
    coupling kernel is linear, so with a law the couplings run by ``apply_couplings``: the step's handle wrench is
    the law's (a weak grip: within its limits)."""
    pytest.importorskip("myo_sim")
    opts = {"wearer": "myoarm", "grip_force_range": (20.0, 20.0), "grip_friction": (0.5, 0.5)}
    env = _make("ExoArm-v1", episode_duration=0.3, human_options=opts)
    env.reset(seed=1)
    g = env.wearer.law.grasp
    assert g.axial == pytest.approx(10.0)
    peak = 0.0
    for _ in range(30):
        info = env.step(np.zeros(7))[4]
        peak = max(peak, info["interaction_peak"]["handle"])
    assert "grasp_slip" in info and "muscle_activation" in info
    assert peak <= np.hypot(g.axial, g.normal) * (1 + 1e-9)
