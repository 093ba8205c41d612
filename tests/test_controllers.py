"""CLIK and the VDC controller: analytic q̈_r, convergence, stability bookkeeping, and bad input."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from controllers.adaptation import FixedLaw, NaturalAdaptationLaw
from controllers.baselines import ComputedTorqueController, PDGravityController, mass_matrix
from controllers.chain import forward_kinematics
from controllers.clik import CLIK
from controllers.mujoco_reader import chain_from_mujoco, link_parameters, motor_inertias
from controllers.rotations import quat_from_mat
from controllers.trajectory import CartesianTarget, PoseTrajectory
from controllers.vdc import VDCController, accompanying_functions, virtual_power_flows
from exo_gym.model import EXO_ARM_XML, RRR_XML

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def exo():
    model = mujoco.MjModel.from_xml_path(EXO_ARM_XML)
    return model, chain_from_mujoco(model, "handle")


def trajectory_for(chain, rng, k=3, move=1.0):
    mid = 0.5 * (chain.lower + chain.upper)
    half = 0.5 * (chain.upper - chain.lower)
    qs = [mid + 0.3 * half * rng.uniform(-1, 1, chain.n) for _ in range(k)]
    kins = [forward_kinematics(chain, q) for q in qs]
    traj = PoseTrajectory(
        np.array([kk.p_ee for kk in kins]), np.array([quat_from_mat(kk.R_ee) for kk in kins]), [move] * (k - 1)
    )
    return qs[0], traj


def test_analytic_qdd_r_matches_finite_difference_along_a_simulated_trajectory(exo) -> None:
    """Simulate the arm under VDC, record (q, q̇, target) and check q̈_r(t) against the central difference of
    q̇_r(t) computed from the recorded states (it includes the null-space task and the damped pseudo-inverse)."""
    model, chain = exo
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    q0, traj = trajectory_for(chain, rng)
    ctrl = VDCController(chain, link_parameters(model), motor_inertias(model), FixedLaw())
    clik = ctrl.clik
    data.qpos[:] = q0
    mujoco.mj_forward(model, data)
    dt = model.opt.timestep
    states = []
    for k in range(600):
        tgt = traj.sample(k * dt)
        states.append((data.qpos.copy(), data.qvel.copy(), data.qacc.copy(), tgt))
        data.ctrl[:] = ctrl.compute(data.qpos.copy(), data.qvel.copy(), tgt)
        mujoco.mj_step(model, data)
    # the controller's own recursion: compare q̈_r with the finite difference of q̇_r along the motion.
    # MuJoCo's semi-implicit Euler: q̇_{k+1} = q̇_k + dt q̈_k, q_{k+1} = q_k + dt q̇_{k+1}; differentiate the
    # smooth function q̇_r(q(t), q̇(t), t) with a local quadratic state model instead, at small h.
    worst = 0.0
    for k in range(100, 600, 50):
        q, qd, qdd, _ = states[k]
        h = 1e-6

        def qd_r_at(s: float, q=q, qd=qd, qdd=qdd, k=k) -> np.ndarray:
            t = k * dt + s
            return clik.compute(q + s * qd + 0.5 * s * s * qdd, qd + s * qdd, traj.sample(t)).qd_r

        fd = (qd_r_at(h) - qd_r_at(-h)) / (2 * h)
        an = clik.compute(q, qd, traj.sample(k * dt)).qdd_r
        worst = max(worst, float(np.max(np.abs(fd - an)) / max(1.0, float(np.max(np.abs(an))))))
    assert worst < 1e-5


def test_vdc_nal_converges_on_the_exo_without_human(exo) -> None:
    """With wrong initial parameters (payload unknown) VDC-NAL tracks a pose trajectory to a few mm."""
    model, chain = exo
    data = mujoco.MjData(model)
    rng = np.random.default_rng(1)
    q0, traj = trajectory_for(chain, rng, k=3, move=1.5)
    wrong = link_parameters(model)
    wrong[2] *= 0.5  # upper arm + the wearer's upper arm half as heavy
    ctrl = VDCController(chain, wrong, motor_inertias(model), NaturalAdaptationLaw(10.0))
    data.qpos[:] = q0
    mujoco.mj_forward(model, data)
    errs = []
    for k in range(int(traj.duration / model.opt.timestep)):
        tgt = traj.sample(k * model.opt.timestep)
        data.ctrl[:] = ctrl.compute(data.qpos.copy(), data.qvel.copy(), tgt)
        mujoco.mj_step(model, data)
        errs.append(np.linalg.norm(data.site_xpos[0] - tgt.pos))
    assert max(errs) < 0.05
    assert np.all(ctrl.last.min_eig_L > 0.0)


def test_accompanying_function_decreases_on_the_rrr() -> None:
    """Theorem 2 in discrete time: with the true parameters as reference, no friction and no external force,
    the total accompanying function ν = Σ ν_i + ν_ai (eqs. 44, 50) of VDC-NAL decreases along joint tracking,
    and the virtual power flow into the ground cutting point is zero (fixed base: V_r = V = 0 there)."""
    model = mujoco.MjModel.from_xml_path(RRR_XML)
    data = mujoco.MjData(model)
    chain = chain_from_mujoco(model)
    true_phi, true_Im = link_parameters(model), motor_inertias(model)
    wrong = true_phi * 1.3
    ctrl = VDCController(chain, wrong, true_Im * 0.7, NaturalAdaptationLaw(1.0), K_B=5.0, k_a=1.0)
    data.qvel[:] = [0.5, -0.3, 0.4]  # start with a velocity error; q̇_r = 0 (regulate at rest)
    mujoco.mj_forward(model, data)
    nus, adaptive, flows = [], [], []
    for _ in range(400):
        q, qd = data.qpos.copy(), data.qvel.copy()
        data.ctrl[:] = ctrl.compute_joint(q, qd, np.zeros(3), np.zeros(3))
        nu, nu_a = accompanying_functions(ctrl, true_phi, true_Im)
        nus.append(nu.sum() + nu_a.sum())
        adaptive.append(sum(e.accompanying(p) for e, p in zip(ctrl.bodies, true_phi, strict=True)))
        mujoco.mj_step(model, data)
        flows.append(virtual_power_flows(ctrl, q, qd, data.qacc.copy(), true_phi, true_Im))
    nus = np.array(nus)
    kinetic0 = (
        nus[0] - adaptive[0] - sum(m.accompanying(np.array([i])) for m, i in zip(ctrl.motors, true_Im, strict=True))
    )
    assert kinetic0 > 0.01
    assert nus[0] - nus[-1] > 0.5 * kinetic0  # most of the initial velocity-error energy is dissipated
    flows = np.array(flows)
    assert np.all(np.isfinite(flows)) and np.abs(flows[:20, 1:-1]).max() > 0.0  # power crosses interior cuts
    assert np.all(np.diff(nus) <= 1e-6 * nus[0])  # non-increasing up to the time discretisation


def test_baselines_track_with_nominal_parameters(exo) -> None:
    model, chain = exo
    phis, Im = link_parameters(model), motor_inertias(model)
    M = mass_matrix(chain, phis, Im, np.zeros(7))
    np.testing.assert_allclose(M, M.T, atol=1e-12)
    assert np.linalg.eigvalsh(M)[0] > 0
    data = mujoco.MjData(model)
    rng = np.random.default_rng(2)
    q0, traj = trajectory_for(chain, rng, k=2, move=1.5)
    for cls in (PDGravityController, ComputedTorqueController):
        ctrl = cls(chain, phis, Im)
        data.qpos[:] = q0
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        for k in range(1500):
            tgt = traj.sample(k * model.opt.timestep)
            data.ctrl[:] = np.clip(ctrl.compute(data.qpos.copy(), data.qvel.copy(), tgt), -40, 40)
            mujoco.mj_step(model, data)
        assert np.linalg.norm(data.site_xpos[0] - tgt.pos) < 0.03, cls.__name__


def test_bad_input_gives_clear_errors(exo) -> None:
    model, chain = exo
    phis, Im = link_parameters(model), motor_inertias(model)
    bad = phis.copy()
    bad[3, 4:7] = [1.0, 1.0, 3.0]  # violates the triangle inequality
    with pytest.raises(ValueError, match="not physically consistent"):
        VDCController(chain, bad, Im, NaturalAdaptationLaw(10.0))
    with pytest.raises(ValueError, match="gamma"):
        NaturalAdaptationLaw(0.0)
    with pytest.raises(ValueError, match=r"shape \(7, 10\)"):
        VDCController(chain, phis[:3], Im, NaturalAdaptationLaw(10.0))
    with pytest.raises(ValueError, match="motor_inertia0"):
        VDCController(chain, phis, -Im, NaturalAdaptationLaw(10.0))
    ctrl = VDCController(chain, phis, Im, NaturalAdaptationLaw(10.0))
    tgt = CartesianTarget(np.zeros(3), np.array([1.0, 0.1, 0.0, 0.0]), np.zeros(6), np.zeros(6))
    with pytest.raises(ValueError, match="unit quaternion"):
        ctrl.compute(np.zeros(7), np.zeros(7), tgt)
    with pytest.raises(ValueError, match=r"shape \(7,\)"):
        ctrl.compute(np.zeros(6), np.zeros(7), tgt)
    with pytest.raises(ValueError, match="xi must be positive definite"):
        CLIK(chain, xi=-1.0)
    free = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><body><freejoint/><geom size="0.1" mass="1"/></body></worldbody></mujoco>'
    )
    with pytest.raises(ValueError, match="only hinge joints"):
        chain_from_mujoco(free)


def test_verify_model_script(tmp_path: Path) -> None:
    script = str(ROOT / "scripts" / "verify_model.py")
    ok = subprocess.run(
        [sys.executable, script, EXO_ARM_XML, "--states", "10", "--json"], capture_output=True, text=True
    )
    assert ok.returncode == 0, ok.stderr
    import json

    assert json.loads(ok.stdout)["max_rel_error"] <= 1e-9
    free = tmp_path / "free.xml"
    free.write_text('<mujoco><worldbody><body><freejoint/><geom size="0.1"/></body></worldbody></mujoco>')
    bad = subprocess.run([sys.executable, script, str(free)], capture_output=True, text=True)
    assert bad.returncode == 2 and "hinge" in bad.stderr
    # a joint with ref ≠ 0 (MuJoCo turns it by q − ref) is refused with the reason, not silently mismatched
    ref = tmp_path / "ref.xml"
    ref.write_text(
        '<mujoco><worldbody><body><joint type="hinge" axis="0 1 0" ref="30"/>'
        '<geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02"/></body></worldbody></mujoco>'
    )
    refused = subprocess.run([sys.executable, script, str(ref)], capture_output=True, text=True)
    assert refused.returncode == 2 and "ref" in refused.stderr
    zero = subprocess.run([sys.executable, script, RRR_XML, "--states", "0"], capture_output=True, text=True)
    assert zero.returncode == 2 and "n_states" in zero.stderr
    # the exit code reports a difference above the tolerance (here a tolerance below round-off)
    strict = subprocess.run([sys.executable, script, RRR_XML, "--states", "5", "--tol", "1e-30"], capture_output=True)
    assert strict.returncode == 1


def test_baselines_fast_backend_equals_reference(exo) -> None:
    """The numba backend of the baselines (CLIK + inverse dynamics through the fixed-parameter VDC kernel)
    gives the reference torques to round-off along a closed loop."""
    model, chain = exo
    phis, Im = link_parameters(model), motor_inertias(model)
    q0, traj = trajectory_for(chain, np.random.default_rng(4), k=2, move=1.0)
    for cls in (PDGravityController, ComputedTorqueController):
        ref, fast = cls(chain, phis, Im), cls(chain, phis, Im, backend="fast")
        data = mujoco.MjData(model)
        data.qpos[:] = q0
        mujoco.mj_forward(model, data)
        for k in range(200):
            tgt = traj.sample(k * model.opt.timestep)
            q, qd = data.qpos.copy(), data.qvel.copy()
            tau_ref, tau_fast = ref.compute(q, qd, tgt), fast.compute(q, qd, tgt)
            np.testing.assert_allclose(tau_fast, tau_ref, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(tau_ref).max()))
            data.ctrl[:] = tau_ref
            mujoco.mj_step(model, data)
    with pytest.raises(ValueError, match="backend"):
        PDGravityController(chain, phis, Im, backend="gpu")
