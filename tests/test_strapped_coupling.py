"""The coupling spring-damper (exo_gym.strapped.coupling) and its numba twin (exo_gym.compiled.coupling): the law
in the exo site frame, objectivity, the rotation log, and the twin equal to the reference to 1e-12."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from roundoff import assert_within, kernel_rtol

from exo_gym.compiled.coupling import (
    coupling_wrench_into,
    coupling_wrenches_from_state,
    coupling_wrenches_into,
    rotation_log_into,
    site_twist_into,
)
from exo_gym.strapped import (
    HumanSites,
    NominalHuman,
    apply_params,
    compose_strapped,
    coupling_wrench,
    coupling_wrenches,
    draw_params,
    rotation_log,
    site_twist,
    strap_in,
)


def _rot(theta: np.ndarray) -> np.ndarray:
    """exp([θ×]) by Rodrigues."""
    a = float(np.linalg.norm(theta))
    if a == 0.0:
        return np.eye(3)
    k = theta / a
    Kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(a) * Kx + (1.0 - np.cos(a)) * Kx @ Kx


def _random_rot(rng: np.random.Generator, max_angle: float = np.pi) -> np.ndarray:
    v = rng.standard_normal(3)
    return _rot(v / np.linalg.norm(v) * rng.uniform(0.0, max_angle))


def test_rotation_log_inverts_exp_and_the_twin_agrees_near_zero_and_near_pi() -> None:
    rng = np.random.default_rng(0)
    out = np.empty(3)
    for angle in (0.0, 1e-9, 1e-4, 0.3, 1.5, 3.0, np.pi - 1e-6):
        for _ in range(5):
            v = rng.standard_normal(3)
            theta = v / np.linalg.norm(v) * angle
            R = _rot(theta)
            rotation_log_into(R.reshape(9), out, 0)
            np.testing.assert_allclose(rotation_log(R), theta, atol=1e-9)
            np.testing.assert_allclose(out, theta, atol=1e-9)
            np.testing.assert_allclose(out, rotation_log(R), atol=1e-12)


def test_the_spring_acts_axis_by_axis_in_the_exo_site_frame() -> None:
    """A displacement of the person's site along exo-site axis i pulls the exo along that axis with K_i, a small
    twist about axis i turns it with K_{3+i}; the damping acts on the relative twist the same way."""
    rng = np.random.default_rng(1)
    R_e = _random_rot(rng)
    p_e = rng.normal(size=3)
    K = np.array([2000.0, 4500.0, 4000.0, 1.7, 6.0, 7.0])
    D = np.array([50.0, 80.0, 70.0, 0.05, 0.1, 0.2])
    zero = np.zeros(6)
    for i in range(3):
        d = 1e-3 * R_e[:, i]
        w = coupling_wrench(p_e, R_e, zero, p_e + d, R_e, zero, K, D)
        np.testing.assert_allclose(w, np.concatenate([K[i] * d, np.zeros(3)]), atol=1e-12)
        theta = 1e-2 * R_e[:, i]  # a world rotation about the exo's axis i
        w = coupling_wrench(p_e, R_e, zero, p_e, _rot(theta) @ R_e, zero, K, D)
        np.testing.assert_allclose(w, np.concatenate([np.zeros(3), K[3 + i] * theta]), atol=1e-12)
        v = np.concatenate([0.1 * R_e[:, i], 0.2 * R_e[:, i]])
        w = coupling_wrench(p_e, R_e, zero, p_e, R_e, v, K, D)
        np.testing.assert_allclose(w, np.concatenate([D[i] * v[:3], D[3 + i] * v[3:]]), atol=1e-12)
        w = coupling_wrench(p_e, R_e, v, p_e, R_e, zero, K, D)  # the exo moving: the damper resists it
        np.testing.assert_allclose(w, -np.concatenate([D[i] * v[:3], D[3 + i] * v[3:]]), atol=1e-12)


def test_the_wrench_is_objective_and_zero_at_the_rest_pose() -> None:
    """Turning and moving the whole scene turns the wrench with it; the person's site at its rest pose in the exo
    site frame gives no wrench."""
    rng = np.random.default_rng(2)
    K = rng.uniform(1.0, 5000.0, 6)
    D = rng.uniform(0.01, 100.0, 6)
    for _ in range(10):
        R_e, R_h, Q = _random_rot(rng), _random_rot(rng, 0.5), _random_rot(rng)
        p_e, p_h, t = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        v_e, v_h = rng.normal(size=6), rng.normal(size=6)
        w = coupling_wrench(p_e, R_e, v_e, p_h, R_h @ R_e, v_h, K, D)
        Q2 = np.kron(np.eye(2), Q)
        w2 = coupling_wrench(Q @ p_e + t, Q @ R_e, Q2 @ v_e, Q @ p_h + t, Q @ R_h @ R_e, Q2 @ v_h, K, D)
        np.testing.assert_allclose(w2, Q2 @ w, atol=1e-9)
        rest_pos, rest_rot = rng.normal(size=3) * 0.01, _random_rot(rng, 0.3)
        at_rest = coupling_wrench(p_e, R_e, v_e, p_e + R_e @ rest_pos, R_e @ rest_rot, v_e, K, D, rest_pos, rest_rot)
        np.testing.assert_allclose(at_rest, 0.0, atol=1e-9)


def test_the_numba_twin_equals_the_reference() -> None:
    rng = np.random.default_rng(3)
    out = np.empty(6)
    for trial in range(300):
        R_e = _random_rot(rng)
        R_h = _random_rot(rng, 0.6 if trial % 3 else np.pi - 1e-3) @ R_e
        p_e, p_h = rng.normal(size=3), rng.normal(size=3) * 0.05
        v_e, v_h = rng.normal(size=6), rng.normal(size=6)
        K, D = rng.uniform(0.5, 1e4, 6), rng.uniform(0.0, 200.0, 6)
        if trial % 2:
            rest_pos, rest_rot = rng.normal(size=3) * 0.02, _random_rot(rng, 0.4)
        else:
            rest_pos, rest_rot = np.zeros(3), np.eye(3)
        ref = coupling_wrench(p_e, R_e, v_e, p_h, R_h, v_h, K, D, rest_pos, rest_rot)
        coupling_wrench_into(
            p_e, R_e.reshape(9), v_e, p_h, R_h.reshape(9), v_h, K, D, rest_pos, rest_rot.reshape(9), out
        )
        # budget: the rotation log near π (a sqrt and an arccos of a difference of near-equal numbers, condition
        # ≈ 1/(π − θ) = 1e3 here) times a kernel of ~64 operations, of the wrench's scale: 1e3 · 64 u ≈ 7e-12
        assert_within(out, ref, 1e3 * kernel_rtol(64))


@pytest.mark.parametrize("xml", ["exo_arm.xml", "exo_arm_5dof.xml"])
def test_the_all_couplings_kernel_equals_coupling_wrenches_on_a_model_state(xml: str) -> None:
    sm = compose_strapped(xml)
    m, ix = sm.model, sm.index
    d = mujoco.MjData(m)
    p = draw_params(np.random.default_rng(4), ix)
    apply_params(m, ix, p, NominalHuman(m, ix), d)
    strap_in(m, d, ix, np.radians([30.0, 20.0, 0.0, 50.0, 0.0, 0.0, 0.0])[: ix.n_exo], HumanSites(m, ix))
    rng = np.random.default_rng(5)
    d.qpos[:] += rng.normal(0.0, 0.1, m.nq)
    d.qvel[:] = rng.normal(0.0, 1.0, m.nv)
    mujoco.mj_forward(m, d)
    K, D = p.rows(ix)
    ref = coupling_wrenches(m, d, ix, K, D)
    nc = len(ix.couplings)
    twists = np.array(
        [
            [site_twist(m, d, int(se)), site_twist(m, d, int(sh))]
            for se, sh in zip(ix.exo_sites, ix.human_sites, strict=True)
        ]
    )
    out = np.empty((nc, 6))
    prest, Rrest = np.zeros((nc, 3)), np.tile(np.eye(3).reshape(9), (nc, 1))
    coupling_wrenches_into(d.site_xpos, d.site_xmat, twists, ix.exo_sites, ix.human_sites, K, D, prest, Rrest, out)
    assert np.abs(ref).max() > 1.0
    assert_within(out, ref, kernel_rtol(9000))  # 1e-12: a coupling's ~64 operations, times K ≤ 1e4 N/m of mm-level gaps


def test_the_compiled_state_kernel_equals_the_python_couplings_and_mujoco_velocities() -> None:
    sm = compose_strapped("exo_arm.xml")
    m, ix = sm.model, sm.index
    d = mujoco.MjData(m)
    p = draw_params(np.random.default_rng(6), ix)
    apply_params(m, ix, p, NominalHuman(m, ix), d)
    strap_in(m, d, ix, np.radians([30.0, 20.0, 0.0, 50.0, 0.0, 0.0, 0.0]), HumanSites(m, ix))
    rng = np.random.default_rng(7)
    d.qpos[:] += rng.normal(0.0, 0.1, m.nq)
    d.qvel[:] = rng.normal(0.0, 2.0, m.nv)
    mujoco.mj_step1(m, d)  # what the env's substep has computed when it applies the couplings
    tw = np.empty(6)
    for s in range(m.nsite):
        site_twist_into(d.cvel, d.subtree_com, m.body_rootid, m.site_bodyid, d.site_xpos, s, tw)
        assert_within(
            tw, site_twist(m, d, s), kernel_rtol(900)
        )  # a cross product and a sum (MuJoCo's mj_objectVelocity)
    K, D = p.rows(ix)
    nc = len(ix.couplings)
    out, twists = np.empty((nc, 6)), np.empty((nc, 2, 6))
    prest, Rrest = np.zeros((nc, 3)), np.tile(np.eye(3).reshape(9), (nc, 1))
    state = (d.cvel, d.subtree_com, m.body_rootid, m.site_bodyid, d.site_xpos, d.site_xmat)
    coupling_wrenches_from_state(*state, ix.exo_sites, ix.human_sites, K, D, prest, Rrest, twists, out)
    ref = coupling_wrenches(m, d, ix, K, D)
    assert_within(out, ref, kernel_rtol(9000))  # as above, the twists computed in the kernel too
