"""The bundled MJCF models against DESIGN.md section 2."""

import mujoco
import numpy as np
import pytest

from exo_gym.model import EXO_ARM_XML, EXO_JOINT_NAMES, HUMAN_BODIES, RRR_XML, arm_info, load_model

# DESIGN.md table: range (deg), torque limit (N·m), armature (kg·m²); axes z, z, z, z, x, z, y
DESIGN = [
    ((-40, 150), 40, 0.05),
    ((-10, 140), 40, 0.05),
    ((-70, 60), 15, 0.02),
    ((0, 140), 20, 0.02),
    ((-80, 80), 5, 0.002),
    ((-70, 70), 5, 0.001),
    ((-20, 30), 5, 0.001),
]
AXES = np.array([[0, 0, 1]] * 4 + [[1, 0, 0], [0, 0, 1], [0, 1, 0]], dtype=float)


@pytest.fixture(scope="module")
def exo():
    m = load_model(EXO_ARM_XML)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    return m, d


def test_joint_axes_ranges_limits_armature(exo):
    m, _ = exo
    info = arm_info(m)
    assert info.joint_names == EXO_JOINT_NAMES and info.actuator_names == EXO_JOINT_NAMES
    np.testing.assert_array_equal(m.jnt_axis, AXES)
    np.testing.assert_array_equal(m.jnt_type, [mujoco.mjtJoint.mjJNT_HINGE] * 7)
    np.testing.assert_allclose(np.degrees(m.jnt_range), [r for r, _, _ in DESIGN], atol=1e-9)
    assert np.all(m.jnt_limited)
    np.testing.assert_allclose(info.torque_limits, [t for _, t, _ in DESIGN])
    np.testing.assert_allclose(m.actuator_ctrlrange[:, 1], [t for _, t, _ in DESIGN])
    assert np.all(m.actuator_ctrllimited) and np.all(m.actuator_gear[:, 0] == 1)
    np.testing.assert_array_equal(m.actuator_trnid[:, 0], np.arange(7))
    np.testing.assert_allclose(m.dof_armature, [a for _, _, a in DESIGN])
    assert np.all((m.dof_frictionloss >= 0.05) & (m.dof_frictionloss <= 1.0))
    assert np.all((m.dof_damping >= 0.02) & (m.dof_damping <= 0.5))
    assert m.opt.timestep == 0.001
    np.testing.assert_allclose(m.opt.gravity, [0, 0, -9.81])


def test_chain_structure_for_the_controller_reader(exo):
    m, _ = exo
    jb = m.jnt_bodyid
    # one hinge per body, at the body origin, a single serial chain under worldbody
    assert len(set(jb.tolist())) == 7
    np.testing.assert_array_equal(m.jnt_pos, np.zeros((7, 3)))
    np.testing.assert_array_equal(m.body_parentid[jb], np.concatenate([[0], jb[:-1]]))
    for human, link in HUMAN_BODIES.items():
        b = m.body(human)
        assert m.body_parentid[b.id] == m.body(link).id
        assert m.body_jntnum[b.id] == 0
    assert np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 0)


def test_link_lengths_and_masses(exo):
    m, d = exo
    shoulder = d.xpos[m.body("shoulder_flex_link").id]
    elbow = d.xpos[m.body("forearm_link").id]
    wrist = d.xpos[m.body("wrist_flex_link").id]
    handle = d.site_xpos[arm_info(m).site_id]
    assert 0.28 <= np.linalg.norm(elbow - shoulder) <= 0.33
    assert 0.25 <= np.linalg.norm(wrist - elbow) <= 0.28
    assert 0.08 <= np.linalg.norm(handle - wrist) <= 0.10
    exo_mass = m.body_mass[m.jnt_bodyid].sum()
    assert 6.0 <= exo_mass <= 8.0


def test_world_axes_at_zero_configuration(exo):
    """Arm hanging down: flexion and elbow about -y, abduction about -x, long-axis rotations about -z."""
    m, d = exo
    world_axes = np.array([d.xmat[b].reshape(3, 3) @ a for b, a in zip(m.jnt_bodyid, m.jnt_axis, strict=True)])
    expected = [[0, -1, 0], [-1, 0, 0], [0, 0, -1], [0, -1, 0], [0, 0, -1], [1, 0, 0], [0, 1, 0]]
    np.testing.assert_allclose(world_axes, expected, atol=1e-12)


def test_rrr_model():
    m = load_model(RRR_XML)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert m.nq == m.nu == 3 and m.opt.timestep == 0.001
    axes = [d.xmat[b].reshape(3, 3) @ a for b, a in zip(m.jnt_bodyid, m.jnt_axis, strict=True)]
    np.testing.assert_allclose(axes[0], [0, 0, 1])
    assert abs(axes[1][2]) < 1e-12 and abs(axes[2][2]) < 1e-12
    np.testing.assert_array_equal(m.jnt_pos, np.zeros((3, 3)))
    assert np.all(m.dof_damping == 0) and np.all(m.dof_frictionloss == 0)
    assert np.all((m.body_mass[1:] >= 1.0) & (m.body_mass[1:] <= 3.0))
