"""Every numerical failure of the low-level controller ends the episode cleanly with its real cause: the step
returns terminated=True, info["unstable"]=True and info["failure"] naming the estimate, the link and the value;
only bad input raises. A step that is not terminal never reports min_eig_L ≤ 0."""

from __future__ import annotations

import math
import re
import warnings

import gymnasium as gym
import numpy as np
import pytest

import exo_gym  # noqa: F401
from controllers.adaptation import NaturalAdaptationLaw
from controllers.errors import ControllerDivergence
from controllers.fast import S_FACTOR, S_MOTOR_INERTIA, S_PHI
from controllers.rigid_body import phi_from_pseudo_inertia
from exo_gym.control import ControllerPolicy

SHORT = {"episode_duration": 0.5}


def _residual(backend: str, controller: str = "vdc-nal", **kw) -> gym.Env:
    return gym.make("ExoArmResidual-v0", controller=controller, controller_backend=backend, **SHORT, **kw).unwrapped


def _set_motor_inertia(env, joint: int, value: float) -> None:
    c = env.controller
    if hasattr(c, "_S"):  # numba backend: the state array
        c._S[joint, S_MOTOR_INERTIA] = value
    else:
        c.motors[joint]._phi = np.array([value])


def _set_mass(env, link: int, value: float) -> None:
    """Scale the mass row of the NAL factor F (L̂ = F Fᵀ) so that the link's mass estimate becomes ``value``."""
    c = env.controller
    if hasattr(c, "_S"):  # numba backend: F is S[link, S_FACTOR:S_FACTOR+16], row-major
        F = c._S[link, S_FACTOR : S_FACTOR + 16].reshape(4, 4)
        F[3, :] *= math.sqrt(value / c._S[link, S_PHI])
        c._S[link, S_PHI : S_PHI + 10] = phi_from_pseudo_inertia(F @ F.T)
    else:
        est = c.bodies[link]
        est._F = est._F.copy()
        est._F[3, :] *= math.sqrt(value / est.phi[0])
        est._L = est._F @ est._F.T
        est._phi = phi_from_pseudo_inertia(est._L)


@pytest.mark.parametrize("backend", ["fast", "reference"])
def test_infinite_motor_inertia_is_named(backend: str) -> None:
    """A motor inertia estimate of inf with a finite state: the cause is that estimate, not 'simulation diverged'."""
    env = _residual(backend)
    env.reset(seed=0)
    env.step(np.zeros(7, np.float32))
    _set_motor_inertia(env, 2, np.inf)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        _, _, terminated, truncated, info = env.step(np.zeros(7, np.float32))
    assert terminated and not truncated and info["unstable"]
    assert "motor" in info["failure"] and "3" in info["failure"] and "humeral_rotation" in info["failure"]
    assert "simulation diverged" not in info["failure"]
    with pytest.raises(gym.error.ResetNeeded, match=re.escape(info["failure"])):  # ended: reset first
        env.step(np.zeros(7, np.float32))
    env.reset(seed=0)
    _, _, terminated, _, _ = env.step(np.zeros(7, np.float32))
    assert not terminated


@pytest.mark.parametrize("backend", ["fast", "reference"])
def test_overflowing_link_estimate_is_named(backend: str) -> None:
    """A link-mass estimate of 1e300: the next NAL step overflows or the estimate is no longer finite; the episode
    ends with the link named (no OverflowError/FloatingPointError/LinAlgError escapes)."""
    env = _residual(backend)
    env.reset(seed=1)
    env.step(np.zeros(7, np.float32))
    _set_mass(env, 3, 1e300)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for _ in range(5):
            _, _, terminated, _, info = env.step(np.zeros(7, np.float32))
            if terminated:
                break
    assert terminated and info["unstable"]
    assert "link" in info["failure"] or "motor" in info["failure"], info["failure"]


class _Raising:
    """A low-level controller that raises a given exception on its n-th call."""

    def __init__(self, exc: BaseException, after: int = 3) -> None:
        self.exc, self.after, self.calls = exc, after, 0

    def reset(self) -> None:
        self.calls = 0

    def torque(self, observation: np.ndarray) -> np.ndarray:
        self.calls += 1
        if self.calls > self.after:
            raise self.exc
        return np.zeros(7)


@pytest.mark.parametrize(
    "exc",
    [
        OverflowError("math range error"),
        FloatingPointError("overflow"),
        np.linalg.LinAlgError("Eigenvalues did not converge"),
        ZeroDivisionError("float division by zero"),
        ControllerDivergence("link 4 (elbow) estimate: x"),
    ],
)
def test_numerical_exceptions_of_the_controller_end_the_episode(exc: BaseException) -> None:
    env = gym.make("ExoArm-v0", low_level_controller=_Raising(exc), residual_scale=0.1, **SHORT).unwrapped
    env.reset(seed=0)
    _, _, terminated, _, info = env.step(np.zeros(7, np.float32))
    assert terminated and info["unstable"]
    assert type(exc).__name__ in info["failure"] and str(exc) in info["failure"]


def test_bad_input_of_the_controller_still_raises() -> None:
    env = gym.make("ExoArm-v0", low_level_controller=_Raising(ValueError("bad gains"), 0), **SHORT).unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="bad gains"):
        env.step(np.zeros(7, np.float32))


def test_non_finite_torque_names_the_joints() -> None:
    class NaNTorque(_Raising):
        def torque(self, observation):
            t = np.zeros(7)
            t[4] = np.nan
            return t

    env = gym.make("ExoArm-v0", low_level_controller=NaNTorque(ValueError()), **SHORT).unwrapped
    env.reset(seed=0)
    _, _, terminated, _, info = env.step(np.zeros(7, np.float32))
    assert terminated and "non-finite torque at joints [5]" in info["failure"]


def test_simulation_divergence_names_the_joint_speed() -> None:
    env = gym.make("ExoArm-v0", max_joint_velocity=0.5, **SHORT).unwrapped
    env.reset(seed=0)
    a = np.ones(7, np.float32)
    for _ in range(100):
        _, _, terminated, _, info = env.step(a)
        if terminated:
            break
    assert terminated and "speed" in info["failure"] and "max_joint_velocity" in info["failure"]


def test_paper_law_fast_kernel_motor_overflow_is_named() -> None:
    """The numba kernel's motor step exp(x) with x > 700 is an error naming the motor (not an OverflowError)."""
    env = _residual("fast")
    env.reset(seed=0)
    env.step(np.zeros(7, np.float32))
    _set_motor_inertia(env, 0, 1e300)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        _, _, terminated, _, info = env.step(np.zeros(7, np.float32))
    assert terminated and "motor 1" in info["failure"] or "joint 1" in info["failure"], info["failure"]


def test_policy_refuses_adaptation_at_the_agent_rate_and_unknown_names() -> None:
    env = gym.make("ExoArm-v0")
    for name in ("vdc-nal", "vdc-nal-robust", "vdc-projection"):
        with pytest.raises(ValueError, match="frame_skip=1"):
            ControllerPolicy.from_env(env, name)
    for name in ("vdc-fixed", "pd-gravity", "computed-torque"):  # no adaptation: allowed at any rate
        ControllerPolicy.from_env(env, name)
    ControllerPolicy.from_env(env, "vdc-nal", allow_coarse_adaptation=True)
    with pytest.raises(ValueError, match="unknown controller 'bogus'"):
        ControllerPolicy.from_env(gym.make("ExoArm-v0", frame_skip=1, max_episode_steps=10), "bogus")
    with pytest.raises(ValueError, match="unknown controller"):
        gym.make("ExoArmResidual-v0", controller="bogus")


def test_kappa_warning_once_per_controller_over_many_episodes() -> None:
    """A badly tuned γ warns once, not once per episode or per estimator."""
    env = _residual("fast", controller_kwargs={"gamma": 1e-4, "gamma_a": 1e-4})
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        for seed in range(3):
            env.reset(seed=seed)
            for _ in range(5):
                _, _, terminated, _, _ = env.step(np.zeros(7, np.float32))
                if terminated:
                    break
    kappa = [w for w in rec if "κ" in str(w.message)]
    assert len(kappa) == 1, [str(w.message) for w in rec]


def test_reference_motor_estimator_overflow_is_a_floating_point_error() -> None:
    est = NaturalAdaptationLaw(10.0).motor_estimator(1.0)
    with pytest.raises(FloatingPointError, match="overflowed"):
        est.update(np.array([1e7]), 1e-3)
    assert est.phi[0] == 1.0  # the estimate was not touched


def test_saturation_is_reported_and_freezes_the_robust_law() -> None:
    """info["saturated"] is exactly the clipped joints of the last substep; under a bang-bang residual that drives
    joints to their limits the robust law holds its estimates in those substeps."""
    env = gym.make("ExoArmResidual-v0", residual_scale=1.0, **SHORT).unwrapped
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    frozen_steps = 0
    for _ in range(30):
        before = env.controller.phi_hat.copy()
        a = rng.choice([-1.0, 1.0], 7).astype(np.float32)
        _, _, terminated, _, info = env.step(a)
        assert not terminated
        wanted = info["vdc_torque"] + info["residual_torque"]
        np.testing.assert_array_equal(info["saturated"], np.abs(wanted) > env.torque_limits)
        assert 0 <= info["saturated_substeps"] <= env.frame_skip
        if info["saturated_substeps"] == env.frame_skip:  # every substep clipped: nothing adapted in this step
            frozen_steps += 1
            np.testing.assert_array_equal(env.controller.phi_hat, before)
    assert frozen_steps > 0


def test_a_resisting_person_breaks_the_papers_law_cleanly_and_not_the_robust_one() -> None:
    """Soak cell "reach" intent with bang-bang residuals, seed 28035, 1.5 s (found with scripts/soak.py's cells): the
    paper's law diverges before the end (measured: link 4's L̂ leaves the PD cone at t = 1.49 s, its mass
    estimate 1e20 kg); the episode ends as unstable naming the link, no exception escapes, and no non-terminal step
    reported min_eig_L ≤ 0. The robust law on the same person and residuals stays bounded."""
    from exo_gym.experiments.soak import soak_cell

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        paper = soak_cell("nal", "reach", "bang", 1, 28035, 1.5, env_id="ExoArm-v0")
        robust = soak_cell("nal-robust", "reach", "bang", 1, 28035, 1.5, env_id="ExoArm-v0")
    assert paper["unstable"] == 1 and paper["escaped_exceptions"] == 0, paper
    msg = paper["failures"][0]
    assert re.search(r"low-level controller: .*link \d \([a-z_]+\).*(overflowed|positive-definite cone)", msg), msg
    roundoff = re.search(r"λ_min\(L̂\) = (\S+) is inside its round-off bound ±(\S+) .*mass estimate (\S+) kg", msg)
    if roundoff:  # the estimate diverged until L̂'s sign is lost to round-off (seen on an AVX-512 Xeon): say so truly
        lam, bound, mass = (float(x) for x in roundoff.groups())
        assert abs(lam) <= bound and mass > 1e10, msg
    assert paper["min_eig_L"] > 0.0 and paper["max_mass_ratio"] > 10.0  # measured 34 on the steps before the end
    assert robust["unstable"] == 0 and robust["escaped_exceptions"] == 0 and robust["steps"] == 150, robust
    assert robust["min_eig_L"] > 0.0 and robust["max_mass_ratio"] < 10.0 and robust["saturation"] > 0.1


# L̂ of link 4 at the end of the soak cell above on an AVX-512 Xeon: mass estimate 1.5e20 kg. The kernels' Jacobi
# solver gives λ_min = 24.2 and their Cholesky test fails; numpy's eigvalsh gives −7969; both are inside the
# round-off ±32·u·‖L̂‖_F = ±5.3e5 of an eigenvalue of this matrix (issue 26).
_DIVERGED_PHI = np.array(  # exact (repr round-trips)
    [
        1.482405504331084e20,
        6.391664707641604e18,
        -4.5948004877336424e16,
        7.401842179222999e18,
        3.695977835025638e17,
        6.451719526243428e17,
        2.7560265281461536e17,
        1981132964650834.5,
        2294243238834157.5,
        -3.19144075559951e17,
    ]
)


def test_a_sign_lost_to_round_off_is_reported_as_such_by_both_paths() -> None:
    """The cause of the ending is the same sentence whichever solver read λ_min: the compiled path's Jacobi λ
    (> 0, Cholesky failed) and the Python path's eigvalsh λ (< 0) of the same diverged estimate."""
    from controllers.errors import eig_roundoff, estimate_failure
    from controllers.fast.laws import min_eig_pseudo_inertias
    from controllers.rigid_body import min_eig_pseudo_inertia, phi_from_parts

    phi = _DIVERGED_PHI[None, :]
    bound = eig_roundoff(phi[0])
    lams = (float(min_eig_pseudo_inertias(phi)[0]), min_eig_pseudo_inertia(phi[0]))
    msgs = []
    for lam in lams:
        assert abs(lam) <= bound, (lam, bound)
        msgs.append(estimate_failure(("elbow_flexion",), np.array([lam]), phi, np.ones(1)))
    for m in msgs:
        assert m is not None and "within round-off" in m and "1.48e+20 kg" in m, m
    assert re.sub(r"λ_min\(L̂\) = \S+", "", msgs[0]) == re.sub(r"λ_min\(L̂\) = \S+", "", msgs[1])
    # a consistent estimate far from the bound, and one clearly outside the cone, keep their sentences
    good = phi_from_parts(1.0, np.zeros(3), np.diag([0.02, 0.02, 0.01]))[None, :]
    assert estimate_failure(("j",), np.array([min_eig_pseudo_inertia(good[0])]), good, np.ones(1)) is None
    bad = phi_from_parts(1.0, np.zeros(3), np.diag([1.0, 1.0, 3.0]))[None, :]  # Izz > Ixx + Iyy
    msg = estimate_failure(("j",), np.array([min_eig_pseudo_inertia(bad[0])]), bad, np.ones(1))
    assert msg is not None and "left the positive-definite cone: λ_min" in msg, msg
