"""The numba controller (controllers.fast) equals the readable reference VDCController.

Closed loop: the reference controller drives MuJoCo; at every step both controllers get the same (q, q̇, target)
and carry their own estimates. Torques, φ̂ and Î_m must agree to ≤ 1e-9 relative for every law, on the
bundled 7-DoF exoskeleton and on a random chain. No timing assertions here (see scripts/benchmark.py).
"""

from __future__ import annotations

import warnings

import mujoco
import numpy as np
import pytest

from controllers.adaptation import FixedLaw, NaturalAdaptationLaw, ProjectionLaw, RobustNaturalAdaptationLaw
from controllers.chain import forward_kinematics
from controllers.fast import FastVDCController
from controllers.mujoco_reader import chain_from_mujoco, link_parameters, motor_inertias
from controllers.registry import make_vdc as make_vdc_controller
from controllers.rotations import quat_from_mat
from controllers.trajectory import PoseTrajectory
from controllers.vdc import VDCController
from exo_gym.model import ASSETS_DIR
from tests.roundoff import loop_rtol
from tests.test_vdc_exactness import random_chain_xml

N_STEPS = 300
RTOL = loop_rtol(N_STEPS)  # 3.3e-11: the closed loop's budget of 300 substeps (tests/roundoff.py)
LAWS = {
    "nal": lambda: NaturalAdaptationLaw(50.0, gamma_a=20.0),
    "projection": lambda: ProjectionLaw(np.linspace(0.5, 2.0, 13), relative_bound=0.3, rho_a=0.5),
    "fixed": FixedLaw,
    # a tight box, so that the projection is active in this short run
    "nal-robust": lambda: RobustNaturalAdaptationLaw(50.0, gamma_a=20.0, rho=1.02),
}
LIMITS = {"nal-robust": 0.6}
"""Torque limits (× the peak torque of the unclipped run) for the laws whose adaptation freezes under saturation."""


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-12))


def _setup(model: mujoco.MjModel, site: str | None, seed: int):
    rng = np.random.default_rng(seed)
    chain = chain_from_mujoco(model, site)
    phi_true, Im_true = link_parameters(model), motor_inertias(model)
    # nominal estimates: a few % off, still physically consistent (scaled mass, inertia and first moment)
    phi0 = phi_true * rng.uniform(0.85, 1.15, size=(chain.n, 1))
    Im0 = np.maximum(Im_true, 1e-3) * rng.uniform(0.8, 1.2, size=chain.n)
    lo = np.where(np.isfinite(chain.lower), chain.lower, -1.0) if chain.lower is not None else -np.ones(chain.n)
    hi = np.where(np.isfinite(chain.upper), chain.upper, 1.0) if chain.upper is not None else np.ones(chain.n)
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    qs = [mid + 0.3 * half * rng.uniform(-1, 1, chain.n) for _ in range(3)]
    kins = [forward_kinematics(chain, q) for q in qs]
    traj = PoseTrajectory(
        np.array([k.p_ee for k in kins]), np.array([quat_from_mat(k.R_ee) for k in kins]), [0.15, 0.15], [0.0, 0.0]
    )
    q0 = qs[0] + rng.normal(scale=0.02, size=chain.n)  # random initial state near the first waypoint
    qd0 = rng.normal(scale=0.1, size=chain.n)
    return chain, phi0, Im0, traj, q0, qd0


def _run_pair(model, site, seed, law_name, n_steps=N_STEPS, perturb=None):
    """Worst relative differences (torque, φ̂, Î_m) between reference and fast over a closed-loop run."""
    chain, phi0, Im0, traj, q0, qd0 = _setup(model, site, seed)
    common = {}
    if law_name in LIMITS:  # limits that clip some of the steps, so the frozen updates are compared too
        common["torque_limits"] = np.full(chain.n, LIMITS[law_name] * _peak_torque(model, site, seed))
    ref = VDCController(chain, phi0, Im0, LAWS[law_name](), **common)
    kw = {} if perturb is None else perturb
    fast = FastVDCController(chain, phi0, Im0, LAWS[law_name](), **common, **kw)
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = q0, qd0
    mujoco.mj_forward(model, data)
    worst = np.zeros(3)
    frozen = projected = 0
    for k in range(n_steps):
        target = traj.sample(k * model.opt.timestep)
        q, qd = data.qpos.copy(), data.qvel.copy()
        tau = ref.compute(q, qd, target)
        tau_f = fast.compute(q, qd, target)
        worst = np.maximum(
            worst,
            [_rel(tau_f, tau), _rel(fast.phi_hat, ref.phi_hat), _rel(fast.motor_inertia_hat, ref.motor_inertia_hat)],
        )
        assert fast.last.adapted == ref.last.adapted
        np.testing.assert_array_equal(fast.last.saturated, ref.last.saturated)
        frozen += not ref.last.adapted
        projected += any(getattr(e, "projected", False) for e in ref.bodies + ref.motors)
        data.ctrl[:] = tau
        mujoco.mj_step(model, data)
    if law_name == "nal-robust":  # both special paths of the robust law were exercised
        assert 0 < frozen < n_steps and projected > 0, (frozen, projected)
    return worst, ref, fast


def _peak_torque(model: mujoco.MjModel, site: str | None, seed: int) -> float:
    """Largest |τ| of a short unclipped reference run (to set limits that clip part of it)."""
    chain, phi0, Im0, traj, q0, qd0 = _setup(model, site, seed)
    ref = VDCController(chain, phi0, Im0, NaturalAdaptationLaw(50.0, gamma_a=20.0))
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = q0, qd0
    mujoco.mj_forward(model, data)
    peak = 0.0
    for k in range(N_STEPS):
        tau = ref.compute(data.qpos.copy(), data.qvel.copy(), traj.sample(k * model.opt.timestep))
        peak = max(peak, float(np.max(np.abs(tau))))
        data.ctrl[:] = tau
        mujoco.mj_step(model, data)
    return peak


def _exo() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(ASSETS_DIR / "exo_arm.xml"))


@pytest.fixture(scope="module")
def random_model() -> mujoco.MjModel:
    rng = np.random.default_rng(5)
    xml = random_chain_xml(rng, n=6)
    motors = "".join(f'<motor joint="j{i}" gear="1"/>' for i in range(6))
    xml = xml.replace("</mujoco>", f"<actuator>{motors}</actuator></mujoco>")
    return mujoco.MjModel.from_xml_string(xml)


@pytest.mark.parametrize("law_name", list(LAWS))
def test_fast_equals_reference_on_exo(law_name: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no κ > 1 in these runs
        worst, ref, fast = _run_pair(_exo(), "handle", seed=1, law_name=law_name)
    assert np.all(worst <= RTOL), worst
    assert _rel(fast.last.error, ref.last.clik.error) <= RTOL
    assert _rel(fast.last.qd_r, ref.last.clik.qd_r) <= RTOL and _rel(fast.last.qdd_r, ref.last.clik.qdd_r) <= RTOL
    # λ_min by Jacobi vs LAPACK (each within p(n)·u·‖L̂‖) and κ, after the loop: RTOL of ‖L̂‖ ≈ the mass scale
    np.testing.assert_allclose(fast.last.min_eig_L, ref.last.min_eig_L, rtol=RTOL, atol=RTOL)
    np.testing.assert_allclose(fast.last.kappa, ref.last.kappa, rtol=RTOL, atol=1e-15)
    if law_name != "fixed":  # the estimates really moved, so the comparison of estimates means something
        moved_phi, moved_Im = fast.phi_hat, fast.motor_inertia_hat
        fast.reset()
        assert _rel(moved_phi, fast.phi_hat) > 1e3 * RTOL and _rel(moved_Im, fast.motor_inertia_hat) > 1e3 * RTOL


@pytest.mark.parametrize("law_name", list(LAWS))
def test_fast_equals_reference_on_random_chain(law_name: str, random_model: mujoco.MjModel) -> None:
    worst, _, _ = _run_pair(random_model, "ee", seed=2, law_name=law_name)
    assert np.all(worst <= RTOL), worst


def test_comparison_can_fail() -> None:
    """A 1 % change of one gain moves the torque far beyond the tolerance, so the tests above are sensitive."""
    worst, _, _ = _run_pair(_exo(), "handle", seed=1, law_name="nal", n_steps=20, perturb={"k_a": 0.101})
    assert worst[0] > 1e3 * RTOL


def test_joint_space_reset_and_factory() -> None:
    chain, phi0, Im0, _, q0, qd0 = _setup(_exo(), "handle", seed=3)
    ref = make_vdc_controller(chain, phi0, Im0, LAWS["nal"](), backend="reference")
    fast = make_vdc_controller(chain, phi0, Im0, LAWS["nal"]())
    assert isinstance(ref, VDCController) and isinstance(fast, FastVDCController)
    assert (fast.n_gains, fast.n_bounds) == (ref.n_gains, ref.n_bounds)
    rng = np.random.default_rng(0)
    for _ in range(50):
        q, qd = q0 + rng.normal(scale=0.1, size=7), rng.normal(size=7)
        qd_r, qdd_r = qd + rng.normal(scale=0.1, size=7), rng.normal(size=7)
        assert _rel(fast.compute_joint(q, qd, qd_r, qdd_r), ref.compute_joint(q, qd, qd_r, qdd_r)) <= RTOL
    assert _rel(fast.phi_hat, ref.phi_hat) <= RTOL and fast.last.error is None
    fast.reset()
    np.testing.assert_array_equal(fast.phi_hat, phi0)
    np.testing.assert_array_equal(fast.motor_inertia_hat, Im0)
    with pytest.raises(ValueError):
        fast.compute_joint(np.full(7, np.nan), qd0, qd0, qd0)
    with pytest.raises(ValueError):
        fast.compute_joint(np.zeros(6), qd0, qd0, qd0)
    with pytest.raises(ValueError):
        make_vdc_controller(chain, phi0, Im0, FixedLaw(), backend="nope")


def test_kappa_warning() -> None:
    chain, phi0, Im0, _, q0, _ = _setup(_exo(), "handle", seed=4)
    fast = FastVDCController(chain, phi0, Im0, NaturalAdaptationLaw(1e-4))
    with pytest.warns(RuntimeWarning, match="κ"):
        fast.compute_joint(q0, np.zeros(7), np.ones(7), np.ones(7))
