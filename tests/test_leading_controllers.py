"""The wearer-leads controllers (controllers/leading.py) against physics: MuJoCo's gravity and applied-wrench
torques on the bundled exo, the virtual mass–damper's exact response, the project's sign convention, and the VDC
admittance's target. mujoco and exo_gym are imported here only (the module itself imports neither)."""

from __future__ import annotations

import copy
from typing import Any

import mujoco
import numpy as np
import pytest

from controllers.chain import Chain, forward_kinematics, geometric_jacobian
from controllers.leading import (
    LEADING_CONTROLLERS,
    Admittance,
    AdmittanceVDC,
    ArmLoad,
    GravityAssistance,
    GravityFrictionCompensation,
    JointAdmittance,
    MassDamper,
    TaskAdmittanceGains,
    TrackingGains,
    ZeroTorque,
    coupling_joint_torque,
    gravity_torque,
    make_leading_controller,
    poses,
    truncated_chain,
)
from controllers.mujoco_reader import chain_from_mujoco
from controllers.recursion import inverse_dynamics
from controllers.rotations import mat_from_quat
from exo_gym.control import identified_friction, make_controller, nominal_parameters
from exo_gym.model import EXO_ARM_XML, HUMAN_BODIES, PAYLOAD_SEGMENTS
from exo_gym.strapped.compose import BUNDLED_CUFFS

DT = 1e-3
CUFFS = BUNDLED_CUFFS["exo_arm.xml"]  # site -> (body, position in the body)


@pytest.fixture(scope="module")
def exo() -> dict:
    """The bundled exo: its model with the v0 payload (the person's segments) weightless, its coupling chains
    (cuffs added as sites with MjSpec, as the strapped wearer adds them), nominal φ, motor inertias, friction."""
    spec = mujoco.MjSpec.from_file(EXO_ARM_XML)
    for site, (body, pos) in CUFFS.items():
        spec.body(body).add_site(name=site, pos=list(pos))
    model = spec.compile()
    phi, Im = nominal_parameters(model)
    bare = copy.deepcopy(model)
    payload = {s: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, b) for s, b in PAYLOAD_SEGMENTS.items()}
    for b in payload.values():
        bare.body_mass[b] = 0.0
        bare.body_inertia[b] = 0.0
    full = chain_from_mujoco(model, "handle")
    link_of = {b: i for i, b in enumerate(model.jnt_bodyid)}
    chains = []
    for body, pos in CUFFS.values():
        bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
        chains.append(truncated_chain(full, link_of[bid] + 1, np.eye(3), np.array(pos)))
    assert tuple(CUFFS) == ("upper_arm_cuff", "forearm_cuff")  # the couplings' order, proximal to distal
    chains.append(full)
    return {
        "model": model,
        "bare": bare,
        "payload": payload,
        "chains": chains,
        "sites": (*CUFFS, "handle"),
        "phi": phi,
        "Im": Im,
        "friction": identified_friction(model, full.n),
    }


def random_q(chain: Chain, rng: np.random.Generator) -> np.ndarray:
    assert chain.lower is not None and chain.upper is not None
    return rng.uniform(chain.lower, chain.upper)


def bias_at_rest(model: mujoco.MjModel, q: np.ndarray) -> np.ndarray:
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_forward(model, data)
    return data.qfrc_bias.copy()


def test_poses_are_forward_kinematics(exo: dict) -> None:
    """The controllers' pose pass equals controllers.chain.forward_kinematics (and MuJoCo's site poses), also on a
    chain with joint anchors off their frames' origins."""
    rng = np.random.default_rng(5)
    full = exo["chains"][-1]
    shifted = Chain(full.axes, rng.normal(0, 0.05, (7, 3)), full.fixed_R, full.fixed_p)
    for chain in (full, shifted, exo["chains"][0]):
        for _ in range(5):
            q = rng.uniform(-np.pi, np.pi, chain.n)
            ps, kin = poses(chain, q), forward_kinematics(chain, q)
            assert np.allclose(ps.R_body, kin.R_body, atol=1e-13) and np.allclose(ps.p_body, kin.p_body, atol=1e-13)
            assert np.allclose(ps.axis, kin.axis_world, atol=1e-13) and np.allclose(ps.anchor, kin.anchor_world)
            assert np.allclose(ps.R_ee, kin.R_ee, atol=1e-13) and np.allclose(ps.p_ee, kin.p_ee, atol=1e-13)
            assert np.allclose(ps.jacobian(ps.p_ee, chain.n), geometric_jacobian(kin), atol=1e-13)


def test_zero_torque_is_zero(exo: dict) -> None:
    rng = np.random.default_rng(0)
    c = ZeroTorque(exo["chains"])
    for _ in range(5):
        q = random_q(exo["chains"][-1], rng)
        tau = c.compute(q, rng.normal(size=7), rng.normal(size=(3, 6)) * 20)
        assert tau.shape == (7,) and np.all(tau == 0.0)


def test_gravity_compensation_is_mujoco_bias_at_rest(exo: dict) -> None:
    """At rest (q̇ = 0, so the friction feed-forward is 0) the compensation is MuJoCo's qfrc_bias of the exo alone,
    and the closed-form gravity equals the Newton–Euler recursion's static pass."""
    rng = np.random.default_rng(1)
    full = exo["chains"][-1]
    c = GravityFrictionCompensation(exo["chains"], exo["phi"], exo["friction"])
    for _ in range(20):
        q = random_q(full, rng)
        c.reset()
        tau = c.compute(q, np.zeros(7), np.zeros((3, 6)))
        ref = bias_at_rest(exo["bare"], q)
        assert np.max(np.abs(tau - ref)) < 1e-9 * max(1.0, np.max(np.abs(ref)))
        ne = inverse_dynamics(full, q, np.zeros(7), np.zeros(7), exo["phi"], exo["Im"])
        assert np.allclose(gravity_torque(full, q, exo["phi"][:, 0], exo["phi"][:, 1:4]), ne, atol=1e-10)


def test_friction_feed_forward_at_the_filtered_velocity(exo: dict) -> None:
    """The compensation's friction part is the FrictionModel at the first-order-filtered measured velocity: at a
    constant velocity the filtered one converges to it (1 − (1 − α)^k), so the feed-forward converges to τ_f(q̇)."""
    fr = exo["friction"]
    c = GravityFrictionCompensation(exo["chains"], exo["phi"], fr, velocity_filter=0.005)
    q, qd = np.zeros(7), np.array([0.5, -0.3, 0.2, 1.0, -0.05, 0.02, 0.3])
    g = c.exo_gravity(q)
    tau0 = c.compute(q, np.zeros(7), np.zeros((3, 6)))  # starts the filter at 0
    assert np.allclose(tau0, g)
    alpha = DT / (0.005 + DT)
    for k in range(1, 6):
        tau = c.compute(q, qd, np.zeros((3, 6)))
        assert np.allclose(tau - g, fr.torque(qd * (1.0 - (1.0 - alpha) ** k)), atol=1e-12)


def test_gravity_assistance_is_the_nominal_arm_on_mujoco(exo: dict) -> None:
    """GravityAssistance(a) − GravityAssistance(0) = a · G_p, and G_p is MuJoCo's qfrc_bias of the nominal de Leva
    arm written into the exo's v0 payload bodies (the same links and frames) minus the exo's own."""
    rng = np.random.default_rng(2)
    arm = ArmLoad.de_leva(75.0, "male")
    assert np.allclose(arm.masses, 75.0 * np.array([0.0271, 0.0162, 0.0061]))
    loaded = copy.deepcopy(exo["bare"])
    for s, (seg, b) in enumerate(exo["payload"].items()):
        link_body = mujoco.mj_name2id(loaded, mujoco.mjtObj.mjOBJ_BODY, HUMAN_BODIES[PAYLOAD_SEGMENTS[seg]])
        assert loaded.body_parentid[b] == link_body
        loaded.body_mass[b] = arm.masses[s]
        # the segment's CoM: along its own z, which the placement puts on the link's axis
        R = mat_from_quat(loaded.body_quat[b])
        loaded.body_ipos[b] = R.T @ arm.coms[s]
        assert np.allclose(loaded.body_pos[b], 0.0) and np.isclose(np.linalg.norm(loaded.body_ipos[b][:2]), 0.0)
    zero = GravityAssistance(exo["chains"], exo["phi"], exo["friction"], fraction=0.0, arm=arm)
    comp = GravityFrictionCompensation(exo["chains"], exo["phi"], exo["friction"])
    for _ in range(10):
        q, qd = random_q(exo["chains"][-1], rng), rng.normal(0, 0.5, 7)
        w = np.zeros((3, 6))
        ref = bias_at_rest(loaded, q) - bias_at_rest(exo["bare"], q)
        assert np.allclose(GravityAssistance(exo["chains"], exo["phi"], fraction=1.0, arm=arm).person_gravity(q), ref)
        zero.reset()
        comp.reset()
        assert np.array_equal(zero.compute(q, qd, w), comp.compute(q, qd, w))
        extras = []
        for a in (-0.5, 0.25, 0.5, 1.0):
            c = GravityAssistance(exo["chains"], exo["phi"], exo["friction"], fraction=a, arm=arm)
            comp.reset()
            extras.append(c.compute(q, qd, w) - comp.compute(q, qd, w))
            assert np.allclose(extras[-1], a * ref, atol=1e-10)
        assert np.max(np.abs(ref)) > 1.0  # the arm weighs on the joints (N·m), so the comparison is not trivial


def test_coupling_torque_is_mujoco_apply_ft(exo: dict) -> None:
    """Eq. (1), τ = Σ J_cᵀ [R_c f_c; R_c n_c] with site-frame readings, is MuJoCo's mj_applyFT of the world wrench at
    each site point; the truncated cuff chains end at MuJoCo's cuff sites."""
    rng = np.random.default_rng(3)
    model = exo["model"]
    data = mujoco.MjData(model)
    for _ in range(10):
        q = random_q(exo["chains"][-1], rng)
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        w = rng.normal(0, 10, (3, 6))
        ref = np.zeros(model.nv)
        for chain, site, wc in zip(exo["chains"], exo["sites"], w, strict=True):
            sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
            kin = forward_kinematics(chain, q[: chain.n])
            R = data.site_xmat[sid].reshape(3, 3)
            assert np.allclose(kin.p_ee, data.site_xpos[sid], atol=1e-12) and np.allclose(kin.R_ee, R, atol=1e-12)
            part = np.zeros(model.nv)
            f, n = R @ wc[:3], R @ wc[3:]
            mujoco.mj_applyFT(model, data, f, n, data.site_xpos[sid], int(model.site_bodyid[sid]), part)
            ref += part
        assert np.allclose(coupling_joint_torque(exo["chains"], q, w), ref, atol=1e-10)


def test_mass_damper_time_constant_and_steady_velocity() -> None:
    """From rest under a constant force: ẋ(t) = (f/D)(1 − e^{−t/τ}), x(t) = (f/D)(t − τ(1 − e^{−t/τ})), τ = M/D, at
    every sample; at t = τ the velocity is 63.2 % of f/D."""
    M, D, f = np.array([1.5, 0.005]), np.array([15.0, 0.05]), np.array([6.0, 0.2])
    md = MassDamper(M, D, DT)
    x = np.zeros(2)
    tau = M / D
    for k in range(1, 501):
        x += md.step(f)
        t = k * DT
        assert np.allclose(md.velocity, f / D * (1 - np.exp(-t / tau)), rtol=1e-12, atol=1e-15)
        assert np.allclose(x, f / D * (t - tau * (1 - np.exp(-t / tau))), rtol=1e-10, atol=1e-15)
        assert np.allclose(M * md.acceleration + D * md.velocity, f)
        if k == 100:  # t = τ = 0.1 s
            assert np.allclose(md.velocity / (f / D), 1 - np.exp(-1.0))
    assert np.allclose(md.velocity, f / D, rtol=0.01)  # 5 τ: within 1 % of f/D


def follow_reference(controller: Admittance, q0: np.ndarray, world: np.ndarray, steps: int):
    """An exo that tracks perfectly (each step's q is the previous step's reference, so the leash never binds) under
    a constant world wrench ``world`` [f; n] at the handle, read in the handle's frame at each step's q."""
    q = q0.copy()
    p = [poses(controller.chain, q).p_ee]
    for _ in range(steps):
        ps = poses(controller.chain, q)
        w = np.zeros((3, 6))
        w[-1] = np.concatenate([ps.R_ee.T @ world[:3], ps.R_ee.T @ world[3:]])
        controller.compute(q, controller.qd_r, w)
        assert controller.q_r is not None
        q = controller.q_r.copy()
        p.append(poses(controller.chain, q).p_ee)
    return q, np.array(p)


Q0 = np.deg2rad([40.0, 20.0, -10.0, 70.0, 0.0, 0.0, 0.0])


def test_handle_admittance_reference_follows_the_virtual_dynamics_along_the_push(exo: dict) -> None:
    """A constant push along +x in the world, read in the handle's frame: the reference handle velocity is
    (f/D)(1 − e^{−t/τ}) along +x (time constant M/D, steady f/D), and the reference moves along +x."""
    gains = TaskAdmittanceGains(mass=1.5, damping=15.0)
    c = Admittance(exo["chains"], exo["phi"], exo["Im"], exo["friction"], gains=gains)
    tau_v, v_inf = 1.5 / 15.0, 6.0 / 15.0
    q, p = follow_reference(c, Q0, np.array([6.0, 0, 0, 0, 0, 0]), 100)
    assert np.allclose(c.virtual.velocity[:3], [v_inf * (1 - np.exp(-1.0)), 0.0, 0.0])  # t = τ_v
    # the reference handle moved along +x by the virtual dynamics' displacement, to the DLS's accuracy
    t = 100 * DT
    x_expected = v_inf * (t - tau_v * (1 - np.exp(-t / tau_v)))
    dp = p[-1] - p[0]
    assert dp[0] > 0.0 and np.isclose(dp[0], x_expected, rtol=0.02)
    assert np.linalg.norm(dp[1:]) < 0.05 * dp[0]
    # a moment about +z turns the reference about +z; steady velocity f/D after 7 τ
    c.reset()
    q, _ = follow_reference(c, Q0, np.array([0, 0, 0, 0, 0, 0.1]), 700)
    assert np.allclose(c.virtual.velocity[3:], [0.0, 0.0, 0.1 / 0.05], rtol=1e-3, atol=1e-9)  # 7 τ: e^-7 < 1e-3
    R0, R1 = forward_kinematics(c.chain, Q0).R_ee, forward_kinematics(c.chain, q).R_ee
    turn = R1 @ R0.T
    assert turn[1, 0] - turn[0, 1] > 0.0  # a positive rotation about world z


def test_handle_admittance_null_space_follows_the_measured_posture(exo: dict) -> None:
    """Without a handle wrench, a measured posture off the reference along the handle's null space (the elbow's
    swivel) pulls the reference toward it by k_null Δt per step, and the reference handle does not move."""
    c = Admittance(exo["chains"], exo["phi"], exo["Im"], exo["friction"], null_gain=200.0)
    c.compute(Q0, np.zeros(7), np.zeros((3, 6)))  # the reference starts at Q0
    ps = poses(c.chain, Q0)
    J = ps.jacobian(ps.p_ee, 7)
    swivel = np.linalg.svd(J)[2][-1]  # the unit null direction of the 6×7 Jacobian
    assert np.linalg.norm(J @ swivel) < 1e-12
    q = Q0 + 0.01 * swivel
    c.compute(q, np.zeros(7), np.zeros((3, 6)))
    assert c.q_r is not None
    assert np.allclose(c.q_r - Q0, 0.2 * 0.01 * swivel, atol=1e-6)  # k_null Δt = 0.2 of the gap
    assert np.linalg.norm(poses(c.chain, c.q_r).p_ee - ps.p_ee) < 1e-6


def test_handle_admittance_tracks_with_the_pd_and_the_compensation(exo: dict) -> None:
    """The torque is the compensation plus the joint PD on the reference: on the first call (no force) the reference
    is the measured q and the torque is the gravity plus the feed-forward at q̇_r = 0 minus K_d q̇."""
    c = Admittance(exo["chains"], exo["phi"], exo["Im"], exo["friction"])
    qd = np.full(7, 0.1)
    tau = c.compute(Q0, qd, np.zeros((3, 6)))
    assert np.allclose(tau, c.exo_gravity(Q0) - c.kd * qd)
    assert np.allclose(c.exo_gravity(Q0), bias_at_rest(exo["bare"], Q0))


def test_leash_and_limits_hold_the_reference() -> None:
    """A reference the exo does not follow stays within max_lag of q and inside the joint limits."""
    spec = mujoco.MjSpec.from_file(EXO_ARM_XML)
    model = spec.compile()
    full = chain_from_mujoco(model, "handle")
    phi, Im = nominal_parameters(model)
    c = JointAdmittance([full], phi, Im, tracking=TrackingGains(max_lag=0.05))
    w = np.array([[0.0, 0.0, 30.0, 0.0, 0.0, 0.0]])
    for _ in range(2000):
        c.compute(Q0, np.zeros(7), w)
    assert c.q_r is not None
    assert np.all(np.abs(c.q_r - Q0) <= 0.05 + 1e-12) and np.max(np.abs(c.q_r - Q0)) > 0.049
    assert np.all(c.q_r >= full.lower) and np.all(c.q_r <= full.upper)


def test_joint_admittance_on_all_couplings(exo: dict) -> None:
    """The joint-space admittance integrates τ_ext of every coupling: q̇_r = D_q⁻¹ τ_ext (1 − e^{−t/τ}) joint by
    joint at a fixed q, and a cuff push moves only the joints proximal to that cuff."""
    c = JointAdmittance(exo["chains"], exo["phi"], exo["Im"], exo["friction"])
    assert np.allclose(c.virtual.tau, 0.1)  # the default: τ_v = 0.1 s on every joint
    rng = np.random.default_rng(4)
    w = rng.normal(0, 5, (3, 6))
    tau_ext = coupling_joint_torque(exo["chains"], Q0, w)
    q = Q0.copy()
    for k in range(1, 51):
        c.compute(q, np.zeros(7), w)  # q held: τ_ext constant
        assert np.allclose(c.virtual.velocity, tau_ext / c.virtual.damping * (1 - np.exp(-k * DT / 0.1)))
    c.reset()
    w = np.zeros((3, 6))
    w[0, :3] = [0.0, 0.0, 10.0]  # the upper-arm cuff only (3 joints)
    c.compute(Q0, np.zeros(7), w)
    assert np.all(c.virtual.velocity[3:] == 0.0) and np.any(c.virtual.velocity[:3] != 0.0)
    # the sign convention: the reference's cuff-point velocity does positive work with the push (q̇_rᵀ J_cᵀ R f > 0)
    kin = forward_kinematics(exo["chains"][0], Q0[:3])
    v_cuff = geometric_jacobian(kin)[:3] @ c.virtual.velocity[:3]
    assert v_cuff @ (kin.R_ee @ w[0, :3]) > 0.0


def run_pushed(exo: dict, controller: Admittance | JointAdmittance, site: str, push: np.ndarray, steps: int = 400):
    """Closed loop on MuJoCo (the exo alone, with its friction and limits; no person): a constant world force
    ``push`` at coupling ``site``, applied by mj_applyFT and read as the coupling's F/T reading in the site's frame
    (the other couplings read zero); returns the site's displacement after ``steps`` ms."""
    model = exo["bare"]
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    row = exo["sites"].index(site)
    data = mujoco.MjData(model)
    data.qpos[:] = Q0
    mujoco.mj_forward(model, data)
    p0 = data.site_xpos[sid].copy()
    for _ in range(steps):
        w = np.zeros((3, 6))
        w[row, :3] = data.site_xmat[sid].reshape(3, 3).T @ push
        data.ctrl[:] = controller.compute(data.qpos.copy(), data.qvel.copy(), w)
        data.qfrc_applied[:] = 0.0
        point, body = data.site_xpos[sid], int(model.site_bodyid[sid])
        mujoco.mj_applyFT(model, data, push, np.zeros(3), point, body, data.qfrc_applied)
        mujoco.mj_step(model, data)
    return data.site_xpos[sid] - p0


@pytest.mark.parametrize(
    ("kind", "site"), [("handle", "handle"), ("couplings", "handle"), ("couplings", "forearm_cuff")]
)
def test_admittance_moves_the_mujoco_exo_along_the_push(exo: dict, kind: str, site: str) -> None:
    """A constant 6 N push along +x moves the pushed coupling along +x (the sign convention, end to end through
    the physics), by centimetres in 0.4 s, while the same exo without the push stays put (< 10 % of it). The
    joint-space admittance moves the coupling along J D_q⁻¹ Jᵀ f, which need not be parallel to f but does positive
    work with it."""
    make = {"handle": Admittance, "couplings": JointAdmittance}[kind]
    moved, still = (
        run_pushed(exo, make(exo["chains"], exo["phi"], exo["Im"], exo["friction"]), site, np.array([f, 0.0, 0.0]))
        for f in (6.0, 0.0)
    )
    assert moved[0] > 0.01, moved  # along +x: the push does positive work on the exo
    if kind == "handle":  # the task-space admittance moves the handle along the push itself
        assert moved[0] > 2.0 * np.linalg.norm(moved[1:]), moved
    assert np.linalg.norm(still) < 0.1 * moved[0], still


def test_admittance_vdc_target_moves_along_the_push(exo: dict) -> None:
    """The VDC's Cartesian target starts at the handle's measured pose and moves along the pushed direction by the
    virtual dynamics' exact displacement, with the virtual velocity and acceleration as its twist and accel."""
    model = exo["model"]
    vdc = make_controller("vdc-nal", model, backend="reference")
    c = AdmittanceVDC(vdc)
    kin = forward_kinematics(vdc.chain, Q0)
    f_world = np.array([0.0, 3.0, -2.0])
    w = np.concatenate([kin.R_ee.T @ f_world, np.zeros(3)])
    for _ in range(50):
        tau = c.compute(Q0, np.zeros(7), w[None])
    assert tau.shape == (7,) and np.all(np.isfinite(tau))
    assert c.target is not None
    t, tv, v_inf = 50 * DT, 0.1, f_world / 15.0
    assert np.allclose(c.target.pos - kin.p_ee, v_inf * (t - tv * (1 - np.exp(-t / tv))), atol=1e-12)
    assert np.allclose(c.target.twist[:3], v_inf * (1 - np.exp(-t / tv)))
    assert np.allclose(c.target.accel[:3], (f_world - 15.0 * c.target.twist[:3]) / 1.5)
    assert np.allclose(mat_from_quat(c.target.quat), kin.R_ee, atol=1e-12)  # no moment: orientation held
    c.reset()
    assert c.target is None and c.p_r is None


def test_make_leading_controller_builds_every_name(exo: dict) -> None:
    vdc = make_controller("vdc-nal", exo["model"], backend="reference")
    for name in LEADING_CONTROLLERS:
        opts: dict[str, Any] = {"vdc": vdc} if name == "admittance-vdc" else {}
        c = make_leading_controller(name, exo["chains"], exo["phi"], exo["Im"], exo["friction"], **opts)
        c.reset()
        assert c.compute(Q0, np.zeros(7), np.zeros((3, 6))).shape == (7,)
    with pytest.raises(ValueError, match="unknown leading controller"):
        make_leading_controller("nope", exo["chains"], exo["phi"], exo["Im"])
    with pytest.raises(ValueError, match="not the first"):
        ZeroTorque([exo["chains"][-1], exo["chains"][0]])  # the handle's chain must come last
    with pytest.raises(ValueError, match="wrenches"):
        ZeroTorque(exo["chains"]).compute(Q0, np.zeros(7), np.zeros((2, 6)))
