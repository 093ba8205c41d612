"""The muscled wearer of ExoArm-v1 (``human_options={"wearer": "myoarm"}``; docs/design.md, "The muscled wearer
(myoarm)"): MyoSuite's right arm (``exo_gym.myoarm.compose``) strapped into the exo at the same upper-arm cuff,
forearm cuff and handle as the torque-driven wearer (``exo_gym.strapped``: the same couplings, drawn the same way,
the same misalignment option), moved by its 63 muscles.

Each agent step (every ``plan_every`` physics substeps) the person's motor control gives the joint torques they
want in their seven coordinates (``MYO_COORDINATES``), the same law as the torque-driven wearer's
(``exo_gym.strapped.motor``): an impedance toward the intended motion, the share σ of their arm's weight they hold,
tremor and noise, or nothing (``relaxed``) or only the stretch-velocity resistance (``spastic``). Static
optimisation (``exo_gym.myoarm.static_opt``) turns that torque into muscle activations, written as the muscles'
excitation (``ctrl``); MuJoCo's activation dynamics (time constants 10 ms up, 40 ms down) lie in between.

Strap-in (``_strap_in``): by default (the ExoArm ids' muscled wearer) MoBL keeps its own segment lengths and a
damped least-squares IK of the seven coordinates puts the person's sites as close as it can to the exo's; what is
left is the strap gap (``strap_gap``: 10.8–47.0 mm on seeds 0–19, tests/test_myoarm.py), then every site is
placed on the exo's. The option ``fit_to_exo`` (``human_options={"wearer": "myoarm", "fit_to_exo": True}``) fits
the person to the exo instead: the upper arm and forearm scaled to the exo's links
(``exo_gym.myoarm.compose.segment_scales``), the exo fitted at the person's shoulder in the start posture (their
glenohumeral centre, which MoBL's shoulder girdle moves by centimetres with the elevation, put at the exo's plus
the drawn misalignment by shifting the whole person), the cuffs strapped wherever the exo's cuffs land along the
segments (within 5 cm) and the bar held up to 1 cm deeper or shallower in the hand (``myo_ik``'s ``slide``): a
strap gap of 0.0–1.1 mm on the same seeds. The couplings that can let go
(``exo_gym.strapped.coupling.CouplingLaw``) run by the Python couplings.

The intended motion: the intent's handle trajectory turned into the exo's joint motion by the exo's CLIK (as for
the torque-driven wearer), then into the person's coordinates by the inverse kinematics of their own arm that keeps
every coupling at rest (``myo_ik``): the person intends the motion the exo is asked to make, in their own joints.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from types import ModuleType
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from controllers.dls import IK_DAMPING, dls_step
from exo_gym.myoarm.compose import MyoChain
from exo_gym.myoarm.static_opt import (
    MAX_ITERATIONS,
    PENALTY,
    Activations,
    moment_matrix,
    muscle_gain_bias,
    solve_activations,
)
from exo_gym.strapped.coupling import rotation_log
from exo_gym.strapped.motor import MotorParams
from exo_gym.strapped.params import StrappedParams, coupling_law
from exo_gym.strapped.strap_in import place_human_sites
from exo_gym.strapped.wearer import StrappedConfig, clik_table, hermite
from exo_gym.wearers.base import CAP_FRACTION
from exo_gym.wearers.coupled import CoupledWearer

if TYPE_CHECKING:
    from exo_gym.stepping import SubstepRecord

#: The exo-order motor vectors (``STIFFNESS_BASE``, tremor, noise, spastic gains: shoulder flexion, abduction,
#: rotation, elbow, pronation, wrist flexion, deviation) in the coordinates' order: the plane of elevation takes
#: the abduction entry (it swings the elevated arm across), the elevation the flexion entry (elevating in any
#: plane), the rest match one to one.
EXO_TO_MYO = np.array([1, 0, 2, 3, 4, 5, 6])
#: StrappedConfig options the myoarm wearer does not use: MoBL's body (Holzbaur et al. 2005: a 50th-percentile
#: man, 1.75 m) replaces the drawn de Leva segments and passive joints, its muscles' force replaces the strength.
UNUSED_OPTIONS = (
    "body_mass_range",
    "segment_length_scale",
    "passive_stiffness_range",
    "passive_damping_range",
    "wrist_passive_stiffness_range",
    "wrist_passive_damping_range",
    "strength_scale",
)
#: Inverse kinematics of the person's arm (damping of the least squares: ``controllers.dls.IK_DAMPING``): iterations,
#: the weight (m/rad) of the grip's orientation error against the sites' position errors.
#: Sample time (s) of the intended coordinates' table (cubic Hermite in between): the intended motions are quintic
#: moves of 1–2 s, whose shape 50 ms samples resolve to < 0.1 % (the torque-driven wearer samples at ``IK_DT``).
MYO_IK_DT = 0.05
IK_ITERATIONS = 100
IK_ROT_WEIGHT = 0.1
FIT_OPTION = "fit_to_exo"
"""The ``human_options`` key (bool, default False) of the person fitted to the exo (``MyoArmWearer.fit_to_exo``)."""
FIT_ROUNDS = 6
"""Rounds of the strap-in's IK and shift of the person that put their glenohumeral centre at the exo's
(``fit_to_exo`` only)."""
FIT_TOL = 1e-4
"""m: the shift below which the fit has converged."""
MUSCLE_RESIDUAL_CAP = 1e-3
"""N·m: a torque the muscles cannot make (``muscle_residual``) above this puts them at their cap."""
MYOARM_PYTHON_PATH = (
    "the myoarm wearer (muscles, static optimisation each step) runs on the Python path; the compiled loop has no "
    "twin of it"
)


@functools.cache
def _kernels() -> ModuleType:
    """``exo_gym.myoarm.static_opt_kernel``, imported on first use (it imports numba; ``import exo_gym`` does not)."""
    from exo_gym.myoarm import static_opt_kernel

    return static_opt_kernel


def myoarm_fit_to_exo(options: Mapping[str, Any] | None) -> bool:
    """The option ``fit_to_exo`` (``FIT_OPTION``; default False): True scales MoBL's upper arm and forearm to the
    exo's links (``compose_myoarm``'s ``fit_to_exo``) and straps in with the shoulder fit and the sliding sites
    (``MyoArmWearer._strap_in``); False keeps MoBL's own segment lengths and the plain IK strap-in. A non-bool is a
    ValueError."""
    value = (options or {}).get(FIT_OPTION, False)
    if not isinstance(value, bool | np.bool_):
        raise ValueError(f"human_options {FIT_OPTION!r} must be True or False, got {value!r}")
    return bool(value)


def myoarm_config(options: Mapping[str, Any] | None) -> StrappedConfig:
    """The myoarm wearer's options: those of the torque-driven wearer (``StrappedConfig.from_options``) but the
    body and strength ranges, which MoBL's model fixes (a ValueError names them), plus ``fit_to_exo``
    (``myoarm_fit_to_exo``; checked there, not part of the ``StrappedConfig``)."""
    opts = dict(options or {})
    myoarm_fit_to_exo(opts)
    opts.pop(FIT_OPTION, None)
    unused = sorted(set(opts) & set(UNUSED_OPTIONS))
    if unused:
        raise ValueError(
            f"human_options {unused} do not apply to the myoarm wearer (MyoSuite's arm has its own segments, passive "
            "joints and muscle strength); drop them or use the torque-driven wearer ('wearer': 'strapped')"
        )
    return StrappedConfig.from_options(opts)


def myo_ik(  # noqa: PLR0913  # the IK problem: model/data, the chain, the site pairs, start, bounds, stop rule
    model: mujoco.MjModel,
    data: mujoco.MjData,
    chain: MyoChain,
    exo_sites: np.ndarray,
    human_sites: np.ndarray,
    q0: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    orient_last: bool,
    iterations: int = IK_ITERATIONS,
    tol: float = 1e-6,
    slide: np.ndarray | None = None,
    slide_limit: np.ndarray | None = None,
) -> tuple[np.ndarray, float]:
    """Damped least squares (``controllers.dls.dls_step``) on the person's seven coordinates (the girdle's joints
    by their equalities) putting the person's sites on the exo's (positions; with ``orient_last`` also the last
    pair's orientation, weighted by ``IK_ROT_WEIGHT``), the exo at its current ``data.qpos``, until a step changes
    no coordinate by ``tol`` (rad). ``slide`` (nc, 3): per pair an axis in the person's site's body frame along
    which the site is free up to ``slide_limit`` (nc,) m (a cuff strapped wherever the exo's cuff lands along the
    segment, the bar held deeper in the palm or further in the fingers: only the error across the axis and the
    along-axis part beyond the limit count, and the gap is that part; a zero row: the whole error). Returns
    (coordinates, worst position gap in m); ``data.qpos`` of the person is left at them (kinematics current)."""
    q = np.clip(np.asarray(q0, dtype=float), lower, upper)
    nc = len(exo_sites)
    rows = 3 * nc + (3 if orient_last else 0)
    J = np.zeros((rows, 7))
    err = np.zeros(rows)
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    for _ in range(iterations):
        data.qpos[chain.qpos] = chain.full(q)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        T = chain.map_matrix(q)
        gaps = data.site_xpos[exo_sites] - data.site_xpos[human_sites]
        if slide is not None:
            P, over, Pj = _free_slide(data, model.site_bodyid[human_sites], slide, slide_limit, gaps)
        for c, sh in enumerate(human_sites):
            mujoco.mj_jacSite(model, data, jacp, jacr, int(sh))
            if slide is None:  # the whole error
                err[3 * c : 3 * c + 3] = gaps[c]
                J[3 * c : 3 * c + 3] = jacp[:, chain.dofs] @ T
            else:
                err[3 * c : 3 * c + 3] = P[c] @ gaps[c] + over[c]
                J[3 * c : 3 * c + 3] = Pj[c] @ jacp[:, chain.dofs] @ T
        if orient_last:
            R_e = data.site_xmat[exo_sites[-1]].reshape(3, 3)
            R_h = data.site_xmat[human_sites[-1]].reshape(3, 3)
            err[3 * nc :] = IK_ROT_WEIGHT * rotation_log(R_e @ R_h.T)
            J[3 * nc :] = IK_ROT_WEIGHT * (jacr[:, chain.dofs] @ T)
        dq = dls_step(J, err, IK_DAMPING)
        q = np.clip(q + dq, lower, upper)
        if np.max(np.abs(dq)) < tol:  # settled (the sites need not meet: a misaligned arm leaves a gap)
            break
    data.qpos[chain.qpos] = chain.full(q)
    mujoco.mj_kinematics(model, data)
    gaps = data.site_xpos[exo_sites] - data.site_xpos[human_sites]
    if slide is not None:
        P, over, _ = _free_slide(data, model.site_bodyid[human_sites], slide, slide_limit, gaps)
        gaps = np.einsum("cij,cj->ci", P, gaps) + over
    return q, float(np.max(np.linalg.norm(gaps, axis=1)))


def _free_slide(
    data: mujoco.MjData, bodies: np.ndarray, slide: np.ndarray, limit: np.ndarray | None, gaps: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For ``myo_ik``'s slides: (nc, 3, 3) the projections I − a aᵀ that drop each pair's along-axis error (a the
    world axis: the body's frame times the ``slide`` row; a zero row gives I), (nc, 3) the along-axis error beyond
    ``limit`` (what still counts of it), and (nc, 3, 3) the error's Jacobian's projection (I − a aᵀ within the
    limit, I beyond it)."""
    a = np.einsum("cij,cj->ci", data.xmat[bodies].reshape(-1, 3, 3), slide)
    along = np.einsum("ci,ci->c", a, gaps)
    lim = np.full(len(a), np.inf) if limit is None else np.asarray(limit, dtype=float)
    P = np.eye(3)[None] - a[:, :, None] * a[:, None, :]
    beyond = np.abs(along) > lim
    over = (np.sign(along) * np.maximum(np.abs(along) - lim, 0.0))[:, None] * a
    Pj = np.where(beyond[:, None, None], np.eye(3)[None], P)
    return P, over, Pj


class MyoArmWearer(CoupledWearer):
    """MyoSuite's arm strapped into the exo (see the module docstring; ``wearer="myoarm"``): ``reset`` draws and
    straps them in, ``drive(k, data)`` sets the muscles' excitations at substep k (a new static optimisation every
    ``plan_every`` substeps), ``couple`` applies the couplings. ``activation`` is the muscles' activation (MuJoCo's
    ``act``), ``last`` the last static optimisation (its activations and torque residual).

    ``use_kernels`` (default True): the static optimisation and the couplings by their numba twins
    (``exo_gym.myoarm.static_opt_kernel``: one compiled call per step for the moments, the muscles' gain and bias
    and the active-set solver, one per substep for the couplings' wrenches, ``mj_applyFT`` and the step's
    records); False: the Python references (``static_opt``, ``CoupledWearer.substep``), which the tests hold the
    twins to. Without MuJoCo's C API (``exo_gym.compiled.mujoco_capi.capi_problem``) the couplings run in Python.

    ``fit_to_exo`` (``human_options`` key, default False; ``myoarm_fit_to_exo``): MoBL's upper arm and forearm
    scaled to the exo's links and the strap-in's shoulder fit and sliding sites (see the module docstring); off,
    MoBL's own segment lengths and the plain IK strap-in."""

    name = "myoarm"
    python_only_reason = MYOARM_PYTHON_PATH
    use_kernels = True
    fit_to_exo = False  # the option of that name (``configure``): MoBL fitted to the exo's links at strap-in

    def configure(self, options: Mapping[str, Any]) -> StrappedConfig:
        """``myoarm_config``; sets ``fit_to_exo`` (``myoarm_fit_to_exo``), which ``compose`` and ``_strap_in`` use."""
        self.fit_to_exo = myoarm_fit_to_exo(options)
        return myoarm_config(options)

    def compose(self, path: str) -> mujoco.MjModel:
        """``compose_myoarm`` of the exo at ``path``, MoBL scaled to the exo's links only with ``fit_to_exo``."""
        from exo_gym.myoarm.compose import compose_myoarm

        self.strapped, self.chain = compose_myoarm(path, fit_to_exo=self.fit_to_exo)
        return self.strapped.model

    def attach(self, env: Any) -> None:
        super().attach(env)
        m, idx, chain = self.model, self.index, self.chain
        self._root_pos = m.body_pos[chain.root_body].copy()
        self._elbow_pos = m.body_pos[chain.elbow_body].copy()
        d0 = mujoco.MjData(m)
        mujoco.mj_kinematics(m, d0)
        self._humerus_rot = d0.xmat[idx.human_bodies["upper_arm"]].reshape(3, 3).copy()
        self._moving_root = int(m.body("human_clavicle_r").id)
        self._act = m.actuator_actadr[chain.muscles]
        self.plan_every = int(env.frame_skip)
        self.stiffness = np.zeros(7)
        self.damping = np.zeros(7)
        self.spastic_gain = np.zeros(7)
        self.last = Activations(np.zeros(len(chain.muscles)), np.zeros(7), 0, True)
        self.tau_desired = np.zeros(7)
        self.strap_gap = 0.0
        self._shoulder_offset = np.zeros(3)
        self.fit_shift = np.zeros(3)
        self._kernel_tables(m)

    def _kernel_tables(self, m: mujoco.MjModel) -> None:
        """The compiled twins' index tables (``use_kernels``): the muscles, every dof's position among the
        person's (−1: the exo's), the couplings' sites and bodies (exo site, person's site, their bodies), their
        rest poses (coincident), and ``mj_applyFT``'s address (None: MuJoCo's C API is not usable here)."""
        kernels = _kernels()
        ch, idx = self.chain, self.index
        self._muscles = np.ascontiguousarray(ch.muscles, dtype=np.int64)
        self._dof_pos = np.full(m.nv, -1, dtype=np.int64)
        self._dof_pos[ch.dofs] = np.arange(len(ch.dofs))
        cols = (idx.exo_sites, idx.human_sites, idx.exo_site_bodies, idx.human_site_bodies)
        self._cids = np.ascontiguousarray(np.column_stack(cols), dtype=np.int64)
        nc = len(idx.couplings)
        self._prest = np.zeros((nc, 3))
        self._Rrest = np.tile(np.eye(3).reshape(9), (nc, 1))
        self._apply_ft = None if kernels.capi_problem() else kernels.function_addresses()[2]
        self._jac = np.zeros((3, m.nv))

    @property
    def n_muscles(self) -> int:
        """How many muscles the arm has (63)."""
        return len(self.chain.muscles)

    def muscle_names(self) -> list[str]:
        """The muscles' names (MoBL's, without the composition prefix), in ``activation`` order."""
        return [self.model.actuator(int(a)).name.removeprefix("human_") for a in self.chain.muscles]

    def activation(self, data: mujoco.MjData) -> np.ndarray:
        """(63,) the muscles' current activation (MuJoCo's ``act``), in [0, 1]."""
        return data.act[self._act].copy()

    def coordinate_torque(self, data: mujoco.MjData) -> np.ndarray:
        """(7,) the muscles' torque on the person's coordinates (Tᵀ of their generalized force), N·m."""
        q7 = data.qpos[self.index.human_qpos]
        return self.chain.map_matrix(q7).T @ data.qfrc_actuator[self.chain.dofs]

    # -- reset (the hooks of ``CoupledWearer.draw_person``) -------------------------------------------------------
    def _write_body(self, p: StrappedParams) -> None:
        """MoBL's body as it is; the shoulder and elbow centres moved by the drawn misalignment."""
        m, ch = self.model, self.chain
        m.body_pos[ch.root_body] = self._root_pos + p.shoulder_offset
        self._shoulder_offset = p.shoulder_offset.copy()
        m.body_pos[ch.elbow_body] = self._elbow_pos + self._humerus_rot.T @ (p.elbow_offset - p.shoulder_offset)
        mujoco.mj_setConst(m, self._scratch)

    def _write_motor(self, motor: MotorParams, p: StrappedParams, voluntary: bool) -> None:
        self.stiffness = motor.stiffness[EXO_TO_MYO]
        self.damping = motor.damping[EXO_TO_MYO]
        self.spastic_gain = motor.spastic_gain[EXO_TO_MYO]
        # the couplings that can let go (None: off); MoBL's muscles are a nominal man's, so is the grip
        self.law = coupling_law(p, self.index, 1.0)

    def _joint_order(self, table: np.ndarray) -> np.ndarray:
        return table[:, EXO_TO_MYO]

    def _settle(self, data: mujoco.MjData) -> None:
        """The muscles at the activations of their first static optimisation, at rest: the person already holds
        the posture when strapped in."""
        ch = self.chain
        data.act[:] = 0.0
        data.ctrl[ch.muscles] = 0.0
        self.last = Activations(np.zeros(self.n_muscles), np.zeros(7), 0, True)
        self.drive(0, data)  # the first static optimisation, at rest
        data.act[self._act] = data.ctrl[ch.muscles]
        mujoco.mj_forward(self.model, data)

    def _start_guess(self, data: mujoco.MjData, q_exo: np.ndarray) -> np.ndarray:
        """The coordinates of the exo's posture, roughly: the humerus along the exo's upper arm, the distal joints
        the exo's (pro/supination about the neutral palm-to-body angle)."""
        idx = self.index
        up = data.site_xpos[idx.exo_sites[0]] - data.xanchor[0]  # shoulder centre → upper-arm cuff
        u = up / max(np.linalg.norm(up), 1e-9)
        q = self.chain.neutral.copy()
        q[1] = np.arccos(np.clip(-u[2], -1.0, 1.0))
        q[0] = np.arctan2(u[0], -u[1]) if q[1] > 0.2 else np.pi / 4
        n = len(q_exo)
        for c, e in ((3, 3), (4, 4), (5, 5), (6, 6)):
            if e < n:
                q[c] += q_exo[e]
        return np.clip(q, self.lower, self.upper)

    def _strap_in(self, q_exo: np.ndarray, data: mujoco.MjData) -> np.ndarray:
        m, idx = self.model, self.index
        q_exo = np.asarray(q_exo, dtype=float)
        if q_exo.shape != (idx.n_exo,):
            raise ValueError(f"q_exo must have shape ({idx.n_exo},), got {q_exo.shape}")
        self._sites.restore(m, idx)
        data.qpos[idx.exo_qpos] = q_exo
        data.qvel[:] = 0.0
        mujoco.mj_kinematics(m, data)
        q_h = self._start_guess(data, q_exo)
        if not self.fit_to_exo:  # MoBL as built: the IK alone, every site held where it is on its bone
            q_h, self.strap_gap = myo_ik(
                m, data, self.chain, idx.exo_sites, idx.human_sites, q_h, self.lower, self.upper, orient_last=False
            )
            place_human_sites(m, data, idx)
            mujoco.mj_forward(m, data)
            return q_h
        # fit_to_exo: the exo is fitted in the start posture: the person's glenohumeral centre, which the shoulder
        # girdle moves by centimetres with the elevation (MoBL's rhythm), is put at the exo's shoulder centre plus the
        # drawn offset (``FIT_ROUNDS`` rounds of the IK and a shift of the whole person); the cuffs are strapped
        # wherever the exo's cuffs land along the segments (``MyoChain.slide_axes``); the gap is what remains across
        # them and at the grip
        root, gh = self.chain.root_body, idx.human_bodies["upper_arm"]
        target = data.xanchor[0] + self._shoulder_offset
        for _ in range(FIT_ROUNDS):
            q_h, self.strap_gap = myo_ik(
                m,
                data,
                self.chain,
                idx.exo_sites,
                idx.human_sites,
                q_h,
                self.lower,
                self.upper,
                orient_last=False,
                slide=self.chain.slide_axes,
                slide_limit=self.chain.slide_limits,
            )
            shift = target - data.xpos[gh]
            if np.max(np.abs(shift)) < FIT_TOL:
                break
            m.body_pos[root] += shift
            mujoco.mj_kinematics(m, data)
        mujoco.mj_setConst(m, self._scratch)
        self.fit_shift = m.body_pos[root] - self._root_pos - self._shoulder_offset
        place_human_sites(m, data, idx)
        mujoco.mj_forward(m, data)
        return q_h

    def _intended(
        self,
        traj: Any,
        delay: float,
        q0_exo: np.ndarray,
        q_h0: np.ndarray,
        t: np.ndarray,
        data: mujoco.MjData,
    ) -> tuple[np.ndarray, np.ndarray]:
        idx, s = self.index, self._scratch
        duration = float(t[-1]) if len(t) else 0.0
        rows = np.arange(int(np.ceil((duration + abs(delay)) / MYO_IK_DT)) + 2) * MYO_IK_DT - max(delay, 0.0)
        site = int(idx.exo_sites[list(idx.couplings).index("handle")])
        s.qpos[:] = data.qpos
        q_exo = clik_table(
            self.model, s, idx.exo_qpos, idx.exo_dof, site, traj, rows, q0_exo, self.exo_lower, self.exo_upper
        )
        q_rows = np.empty((len(rows), 7))
        q = q_h0.copy()
        for r, qe in enumerate(q_exo):
            s.qpos[idx.exo_qpos] = qe
            q, _ = myo_ik(
                self.model,
                s,
                self.chain,
                idx.exo_sites,
                idx.human_sites,
                q,
                self.lower,
                self.upper,
                orient_last=True,
                iterations=10,
                tol=1e-4,
            )
            q_rows[r] = q
        return hermite(rows + delay, q_rows, t)

    # -- every substep ---------------------------------------------------------------------------------------
    def desired_torque(self, k: int, data: mujoco.MjData, T: np.ndarray | None = None) -> np.ndarray:
        """The person's wanted torque on their coordinates at substep k (before the muscles): the impedance toward
        the intended motion (the plane of elevation's stiffness × sin² of the elevation: the swing it measures
        shrinks with the elevation to nothing for the hanging arm), tremor and noise, the stretch-velocity
        resistance of a spastic arm, and the share σ of their arm's weight. ``T``: the chain's map at the current
        coordinates (``MyoChain.map_matrix``), if the caller has it."""
        idx, m = self.index, self.model
        q = data.qpos[idx.human_qpos]
        qd = data.qvel[idx.human_dof]
        k = min(k, len(self.q_int) - 1)
        shape = np.ones(7)
        shape[0] = np.sin(q[1]) ** 2
        tau = shape * (self.stiffness * (self.q_int[k] - q) + self.damping * (self.qd_int[k] - qd)) + self.dist[k]
        over = np.abs(qd) - self.motor.spastic_threshold
        tau -= np.where(over > 0.0, self.spastic_gain * over * np.sign(qd), 0.0)
        sigma = self.motor.gravity_support
        if sigma > 0.0:
            jac = self._jac
            mujoco.mj_jacSubtreeCom(m, data, jac, self._moving_root)
            weight = m.body_subtreemass[self._moving_root] * m.opt.gravity
            if T is None:
                T = self.chain.map_matrix(q)
            # the generalized gravity force is Jᵀ(M g); holding it takes its negative
            tau -= sigma * (T.T @ (jac[:, self.chain.dofs].T @ weight))
        return tau

    def drive(self, k: int, data: mujoco.MjData) -> None:
        """Set the muscles' excitations at substep k: every ``plan_every`` substeps a static optimisation of the
        desired torque (``desired_torque``) at the current state (kinematics current), held in between. A
        voluntary intent cancels the muscles' own passive forces too (the person knows their arm, as they hold
        its weight); a relaxed arm has no excitation at all."""
        if k % self.plan_every:
            return
        ch = self.chain
        if self.config.intent == "relaxed":
            data.ctrl[ch.muscles] = 0.0
            return
        T = ch.map_matrix(data.qpos[self.index.human_qpos])
        tau = self.desired_torque(k, data, T)
        if self.use_kernels:
            self.last = self._static_optimisation_compiled(data, T, tau)
        else:
            self.last = self._static_optimisation(data, T, tau)
        self.tau_desired = tau
        data.ctrl[ch.muscles] = self.last.a

    def _static_optimisation(self, data: mujoco.MjData, T: np.ndarray, tau: np.ndarray) -> Activations:
        """The activations of the torque ``tau`` (7,) at the current state, warm-started at the last ones (the
        Python reference: ``moment_matrix``, ``muscle_gain_bias``, ``solve_activations``); T the chain's map."""
        ch, m = self.chain, self.model
        R = T.T @ moment_matrix(m, data, ch.muscles, ch.dofs).T  # (7, m)
        gain, bias = muscle_gain_bias(m, data, ch.muscles)
        b = tau - R @ bias if self.intent_model is not None else tau
        return solve_activations(R * gain, b, start=self.last.a)

    def _static_optimisation_compiled(self, data: mujoco.MjData, T: np.ndarray, tau: np.ndarray) -> Activations:
        """``_static_optimisation`` by its numba twin (``static_opt_kernel.static_optimisation_into``, one call);
        if the active-set method has not converged in ``MAX_ITERATIONS``, the Python reference answers (and
        with it, if it does not converge either, scipy's reference solver)."""
        m = self.model
        a, residual = np.empty(len(self._muscles)), np.empty(7)
        it, ok = _kernels().static_optimisation_into(
            data.actuator_length,
            data.actuator_velocity,
            m.actuator_lengthrange,
            m.actuator_acc0,
            m.actuator_gainprm,
            m.actuator_biasprm,
            data.actuator_moment,
            data.moment_rownnz,
            data.moment_rowadr,
            data.moment_colind,
            self._muscles,
            self._dof_pos,
            T,
            tau,
            self.intent_model is not None,
            PENALTY,
            self.last.a,
            MAX_ITERATIONS,
            a,
            residual,
        )
        if not ok:
            return self._static_optimisation(data, T, tau)
        return Activations(a=a, residual=residual, iterations=int(it), converged=True)

    def substep(self, k: int, data: mujoco.MjData, pos: np.ndarray, quat: np.ndarray, rec: SubstepRecord) -> np.ndarray:
        """``CoupledWearer.substep`` (the muscles' excitations, the couplings into ``qfrc_applied``, the records)
        with the couplings by their numba twin (``static_opt_kernel.apply_couplings_into``: one call) where
        ``use_kernels`` and MuJoCo's C API allow, else the Python reference."""
        if not self.use_kernels or self._apply_ft is None or self.law is not None:  # the kernel's are linear
            return super().substep(k, data, pos, quat, rec)
        self.drive(k, data)
        m, kernels = self.model, _kernels()
        w = np.empty((len(self._cids), 6))
        kernels.apply_couplings_into(
            self._apply_ft,
            kernels.model_address(m),
            kernels.data_address(data),
            data.qfrc_applied,
            data.cvel,
            data.subtree_com,
            m.body_rootid,
            m.site_bodyid,
            data.site_xpos,
            data.site_xmat,
            self._cids,
            self.K,
            self.D,
            self._prest,
            self._Rrest,
            w,
            rec.interaction_sq,
            rec.interaction_peak,
        )
        rec.interaction = w
        rec.interaction_substeps += 1
        return w[self.handle_coupling].copy()

    def joint_torque(self, data: mujoco.MjData) -> np.ndarray:
        return self.coordinate_torque(data)

    def info(self, info: dict[str, Any], data: mujoco.MjData, rec: Any) -> None:
        super().info(info, data, rec)
        info["muscle_activation"] = self.activation(data)
        info["muscle_residual"] = self.last.residual.copy()

    def at_cap(self, data: mujoco.MjData, rec: Any) -> bool:
        """The muscles at full activation or short of the torque they are asked for (``MUSCLE_RESIDUAL_CAP``)."""
        act = self.activation(data)
        short = float(np.max(np.abs(self.last.residual), initial=0.0))
        return bool(np.any(act >= CAP_FRACTION) or short > MUSCLE_RESIDUAL_CAP)

    def _body_summary(self) -> dict[str, Any]:
        return {"muscles": self.n_muscles, "arm_mass_kg": float(self.model.body_subtreemass[self._moving_root])}

    def _strap_summary(self) -> dict[str, Any]:
        """The strap gap (mm); with ``fit_to_exo`` also the shoulder fit's shift of the person (mm, world frame)."""
        if not self.fit_to_exo:
            return {"strap_gap_mm": 1e3 * self.strap_gap}
        return {"strap_gap_mm": 1e3 * self.strap_gap, "fit_shift_mm": (1e3 * self.fit_shift).tolist()}
