"""The person's arm without the exo (``ArmAlone``): the same MJCF the strapped wearer attaches to the exo
(``exo_gym.strapped.compose.HUMAN_ARM_XML``), its thorax at the same place, and every per-episode part of the person
(segment masses, centres of mass and inertias, joint centres moved by the misalignment, passive joint stiffness and
damping, the hand's grip point as strapped in, the strength limits) copied from the composed model after the
strap-in. It serves three purposes: the person's own forward kinematics and Jacobians (their targets and their
redundancy resolution), their internal model of their own arm's gravity torque g(q), and the free arm's simulation
(``exo_gym.leading.free_arm``)."""

from __future__ import annotations

import mujoco
import numpy as np

from exo_gym.strapped.compose import HUMAN_ARM_XML, HUMAN_JOINT_NAMES, HUMAN_PREFIX, StrappedIndex

_BODIES = ("thorax", "upper_arm", "forearm", "hand")
_SITES = ("upper_arm_cuff", "forearm_cuff", "grip")
HAND_SITE = "grip"
"""The hand point of every metric (the person-side site of the handle coupling)."""


class ArmAlone:
    """The person's arm alone (see the module docstring); ``copy_from`` writes one episode's person into it."""

    def __init__(self, composed: mujoco.MjModel, index: StrappedIndex, human_xml: str = HUMAN_ARM_XML) -> None:
        spec = mujoco.MjSpec.from_file(human_xml)
        self.model = spec.compile()
        m = self.model
        m.opt.timestep = composed.opt.timestep
        m.opt.integrator = composed.opt.integrator
        m.opt.gravity[:] = composed.opt.gravity
        self.data = mujoco.MjData(m)
        self._scratch = mujoco.MjData(m)
        self.index = index
        name = mujoco.mj_name2id
        self._body_pairs = [
            (name(m, mujoco.mjtObj.mjOBJ_BODY, b), name(composed, mujoco.mjtObj.mjOBJ_BODY, HUMAN_PREFIX + b))
            for b in _BODIES
        ]
        self._site_pairs = [
            (name(m, mujoco.mjtObj.mjOBJ_SITE, s), name(composed, mujoco.mjtObj.mjOBJ_SITE, HUMAN_PREFIX + s))
            for s in _SITES
        ]
        joints = [j[len(HUMAN_PREFIX) :] for j in HUMAN_JOINT_NAMES]
        self.joints = np.array([name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in joints])
        self.qpos = m.jnt_qposadr[self.joints].copy()
        self.dof = m.jnt_dofadr[self.joints].copy()
        self.actuators = np.array([name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, j) for j in joints])
        if (self.joints < 0).any() or (self.actuators < 0).any() or min(min(p) for p in self._body_pairs) < 0:
            raise ValueError(f"{human_xml} and the composed model do not have the same arm")
        self.hand_site = name(m, mujoco.mjtObj.mjOBJ_SITE, HAND_SITE)
        self.lower, self.upper = m.jnt_range[self.joints].T.copy()
        self._jac = np.zeros((3, m.nv))
        self._g = np.zeros(m.nv)

    def copy_from(self, composed: mujoco.MjModel) -> None:
        """Write the composed model's person (as ``apply_params``, ``_write_motor`` and the strap-in left them) into
        the arm alone; no gravity compensation (the person holds their own arm, ``exo_gym.leading.person``)."""
        m, idx = self.model, self.index
        for a, c in self._body_pairs:
            m.body_pos[a] = composed.body_pos[c]
            m.body_quat[a] = composed.body_quat[c]
            m.body_mass[a] = composed.body_mass[c]
            m.body_ipos[a] = composed.body_ipos[c]
            m.body_iquat[a] = composed.body_iquat[c]
            m.body_inertia[a] = composed.body_inertia[c]
            m.body_gravcomp[a] = 0.0
        for a, c in self._site_pairs:
            m.site_pos[a] = composed.site_pos[c]
            m.site_quat[a] = composed.site_quat[c]
            m.site_sameframe[a] = composed.site_sameframe[c]
        hj, hd = idx.human_joints, idx.human_dof
        m.jnt_stiffness[self.joints] = composed.jnt_stiffness[hj]
        m.jnt_range[self.joints] = composed.jnt_range[hj]
        m.dof_damping[self.dof] = composed.dof_damping[hd]
        m.dof_armature[self.dof] = composed.dof_armature[hd]
        m.dof_frictionloss[self.dof] = composed.dof_frictionloss[hd]
        m.actuator_ctrlrange[self.actuators] = composed.actuator_ctrlrange[idx.human_actuators]
        m.jnt_actfrcrange[self.joints] = composed.jnt_actfrcrange[hj]
        m.jnt_actfrclimited[self.joints] = composed.jnt_actfrclimited[hj]
        mujoco.mj_setConst(m, self._scratch)

    def _pose(self, q: np.ndarray) -> mujoco.MjData:
        d = self._scratch
        d.qpos[self.qpos] = q
        d.qvel[:] = 0.0
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_comPos(self.model, d)
        return d

    def hand(self, q: np.ndarray) -> np.ndarray:
        """The hand point (world, m) at the joint angles ``q`` (7,)."""
        return self._pose(q).site_xpos[self.hand_site].copy()

    def hand_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(hand point (3,), its positional Jacobian (3, 7)) at ``q``."""
        d = self._pose(q)
        mujoco.mj_jacSite(self.model, d, self._jac, None, self.hand_site)
        return d.site_xpos[self.hand_site].copy(), self._jac[:, self.dof].copy()

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """g(q) (7,): the joint torques that hold the person's own arm still at ``q`` against gravity (N·m), the
        recursive Newton–Euler bias at zero velocity (``mujoco.mj_rne``)."""
        d = self._pose(q)
        mujoco.mj_rne(self.model, d, 0, self._g)
        return self._g[self.dof].copy()
