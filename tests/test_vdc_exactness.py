"""VDC with the true parameters is exact inverse dynamics: it must equal MuJoCo's mj_inverse.

This checks the frames, the U transforms, the regressor (with the skew-symmetric C), gravity, the merging
of jointless bodies, the motor inertia (armature) and the force recursion together.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from controllers.chain import forward_kinematics, geometric_jacobian, geometric_jacobian_derivative
from controllers.mujoco_reader import chain_from_mujoco, link_parameters, max_rel_error_vs_mj_inverse, motor_inertias
from controllers.recursion import inverse_dynamics, vdc_recursion


def random_chain_xml(rng: np.random.Generator, n: int) -> str:
    """A random serial hinge chain: tilted placements, off-origin joint anchors, arbitrary axes, jointless
    children (payloads), armature, and an end-effector site."""

    def vec(scale: float) -> str:
        return " ".join(f"{x:.6f}" for x in rng.normal(scale=scale, size=3))

    def inertial() -> str:
        m = rng.uniform(0.3, 3.0)
        d = rng.uniform(0.005, 0.05, size=3)
        # fullinertia must satisfy the triangle inequality; build it from a rotated diagonal
        Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        d = np.sort(d)
        d[2] = min(d[2], d[0] + d[1] - 1e-4)
        I = Q @ np.diag(d) @ Q.T
        full = f"{I[0, 0]:.8f} {I[1, 1]:.8f} {I[2, 2]:.8f} {I[0, 1]:.8f} {I[0, 2]:.8f} {I[1, 2]:.8f}"
        return f'<inertial pos="{vec(0.1)}" mass="{m:.4f}" fullinertia="{full}"/>'

    body = f'<site name="ee" pos="{vec(0.1)}" euler="{vec(0.5)}"/>'
    for i in reversed(range(n)):
        child = ""
        if rng.random() < 0.6:
            child = f'<body name="payload{i}" pos="{vec(0.1)}" euler="{vec(0.5)}">{inertial()}</body>'
        body = (
            f'<body name="link{i}" pos="{vec(0.2)}" euler="{vec(0.5)}">'
            f'<joint name="j{i}" type="hinge" axis="{vec(1.0)}" pos="{vec(0.05)}"'
            f' armature="{rng.uniform(0, 0.05):.4f}"/>'
            f"{inertial()}{child}{body}</body>"
        )
    return (
        '<mujoco><option timestep="0.001" gravity="0 0 -9.81"/>'
        f'<worldbody><body name="base" pos="{vec(0.2)}" euler="{vec(0.3)}">{body}</body></worldbody></mujoco>'
    )


@pytest.mark.parametrize("seed", range(6))
def test_random_chain_matches_mj_inverse(seed: int) -> None:
    rng = np.random.default_rng(seed)
    model = mujoco.MjModel.from_xml_string(random_chain_xml(rng, n=int(rng.integers(2, 8))))
    assert max_rel_error_vs_mj_inverse(model, n_states=20, seed=seed) <= 1e-9


@pytest.mark.parametrize("asset", ["exo_arm.xml", "rrr.xml"])
def test_bundled_models_match_mj_inverse(asset: str) -> None:
    from exo_gym.model import ASSETS_DIR

    model = mujoco.MjModel.from_xml_path(str(ASSETS_DIR / asset))
    assert max_rel_error_vs_mj_inverse(model, n_states=20, seed=1) <= 1e-9


def test_wrong_parameters_are_detected() -> None:
    """The comparison is sensitive: a 1 % mass error on one link is far above the tolerance."""
    rng = np.random.default_rng(3)
    model = mujoco.MjModel.from_xml_string(random_chain_xml(rng, n=5))
    data = mujoco.MjData(model)
    chain = chain_from_mujoco(model)
    phis = link_parameters(model)
    phis[2] *= 1.01
    q, qd, qdd = rng.normal(size=5), rng.normal(size=5), rng.normal(size=5)
    data.qpos[:], data.qvel[:], data.qacc[:] = q, qd, qdd
    model.dof_damping[:] = 0.0
    mujoco.mj_inverse(model, data)
    tau = inverse_dynamics(chain, q, qd, qdd, phis, motor_inertias(model))
    assert np.max(np.abs(tau - data.qfrc_inverse)) / np.max(np.abs(data.qfrc_inverse)) > 1e-4


def test_kinematics_match_mujoco() -> None:
    rng = np.random.default_rng(7)
    model = mujoco.MjModel.from_xml_string(random_chain_xml(rng, n=7))
    data = mujoco.MjData(model)
    chain = chain_from_mujoco(model, "ee")
    q, qd = rng.normal(size=7), rng.normal(size=7)
    data.qpos[:], data.qvel[:] = q, qd
    mujoco.mj_forward(model, data)
    kin = forward_kinematics(chain, q, qd)
    np.testing.assert_allclose(kin.p_ee, data.site_xpos[0], atol=1e-12)
    np.testing.assert_allclose(kin.R_ee, data.site_xmat[0].reshape(3, 3), atol=1e-12)
    jp, jr = np.zeros((3, 7)), np.zeros((3, 7))
    mujoco.mj_jacSite(model, data, jp, jr, 0)
    J = geometric_jacobian(kin)
    np.testing.assert_allclose(J, np.vstack([jp, jr]), atol=1e-12)
    h = 1e-6
    Jp = geometric_jacobian(forward_kinematics(chain, q + h * qd))
    Jm = geometric_jacobian(forward_kinematics(chain, q - h * qd))
    np.testing.assert_allclose(geometric_jacobian_derivative(kin), (Jp - Jm) / (2 * h), atol=1e-7)


def test_required_acceleration_is_derivative_of_required_velocity() -> None:
    """ᴮV̇_r from the recursion equals the finite-difference derivative of the body-frame components of ᴮV_r
    along a motion where q̇_r ≠ q̇ (the frames move with the actual joints)."""
    rng = np.random.default_rng(11)
    model = mujoco.MjModel.from_xml_string(random_chain_xml(rng, n=6))
    chain = chain_from_mujoco(model)
    n = chain.n
    phis, Im = link_parameters(model), motor_inertias(model)
    q0, qd, qdd = rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
    qd_r0, qdd_r = rng.normal(size=n), rng.normal(size=n)
    K, ka = np.zeros((n, 6, 6)), np.zeros(n)

    def at(t: float):
        q = q0 + qd * t + 0.5 * qdd * t * t
        return vdc_recursion(chain, q, qd + qdd * t, qd_r0 + qdd_r * t, qdd_r, phis, Im, K, ka)

    h = 1e-6
    fd = (at(h).V_r - at(-h).V_r) / (2 * h)
    np.testing.assert_allclose(at(0.0).A_r, fd, atol=1e-6)
