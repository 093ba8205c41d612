"""Per-episode parameters of the strapped wearer (docs/design.md, "The strapped wearer (v1)", every range and its
source), drawn from a ``np.random.Generator``, and ``apply_params`` that writes them into the composed model.

Drawn, in this order: the segments exactly as the v0 payload draws them (``exo_gym.human.payload.Payload.draw``:
sex, body mass, three segment-length factors; de Leva 1996), the person's passive joint stiffness and damping
(7 + 7), per coupling (``COUPLINGS`` order, all three drawn whether present or not, so the stream does not depend
on the exo) the 6-D stiffness and a damping ratio, and the misalignment of the shoulder and elbow centres
(magnitude, then a direction uniform on the sphere, for each); then, only where the options turn them on, the
grip and its friction (``grip_force_range``, ``grip_friction``) and the straps' stiffening length
(``strap_stiffening_mm``): off (the ExoArm ids' default) nothing more is drawn and the stream is v1's.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import mujoco
import numpy as np

from exo_gym.human.params import check_range
from exo_gym.human.payload import draw_segments
from exo_gym.strapped.compose import COUPLING_SEGMENT, COUPLINGS, StrappedIndex
from exo_gym.strapped.coupling import CouplingLaw, GraspLimit

SEGMENT_ORDER = ("upper_arm", "forearm", "hand")
#: Joints 0-3 (shoulder, elbow) take the ``passive_*`` ranges, 4-6 (pronation, wrist) the ``wrist_passive_*``.
N_PROXIMAL_JOINTS = 4
#: Ranges whose lower end must be > 0.
POSITIVE_RANGES = (
    "cuff_stiffness_along",
    "cuff_stiffness_across",
    "cuff_rot_stiffness_long",
    "cuff_rot_stiffness_tilt",
    "grasp_stiffness",
    "grasp_rot_stiffness_long",
    "grasp_rot_stiffness_tilt",
    "damping_ratio",
)


@dataclass(frozen=True)
class StrappedRanges:
    """Ranges (lo, hi) the strapped wearer is drawn from; the values' sources are in docs/design.md."""

    body_mass_range: tuple[float, float] = (47.0, 100.0)  # kg, as v0
    segment_length_scale: tuple[float, float] = (0.9, 1.1)  # × de Leva's mean, as v0
    passive_stiffness_range: tuple[float, float] = (0.4, 1.8)  # N·m/rad, shoulder and elbow (Wiegner & Watts 1986)
    passive_damping_range: tuple[float, float] = (0.05, 0.2)  # N·m·s/rad, shoulder and elbow
    wrist_passive_stiffness_range: tuple[float, float] = (0.05, 0.3)  # N·m/rad, pronation and wrist
    wrist_passive_damping_range: tuple[float, float] = (0.005, 0.03)  # N·m·s/rad, pronation and wrist
    cuff_stiffness_along: tuple[float, float] = (1500.0, 3000.0)  # N/m along the segment (Schiebl et al. 2025)
    cuff_stiffness_across: tuple[float, float] = (3000.0, 6000.0)  # N/m perpendicular to it
    cuff_rot_stiffness_long: tuple[float, float] = (1.0, 3.0)  # N·m/rad about the long axis
    cuff_rot_stiffness_tilt: tuple[float, float] = (3.0, 10.0)  # N·m/rad about the two other axes
    grasp_stiffness: tuple[float, float] = (5000.0, 10000.0)  # N/m, all three directions
    grasp_rot_stiffness_long: tuple[float, float] = (1.0, 4.0)  # N·m/rad about the hand's long axis
    grasp_rot_stiffness_tilt: tuple[float, float] = (2.0, 6.0)  # N·m/rad about the two other axes
    damping_ratio: tuple[float, float] = (0.5, 1.0)  # per coupling, of each axis with the held segment's mass
    misalignment_mm: tuple[float, float] = (0.0, 20.0)  # |offset| of the shoulder and of the elbow centre
    # the couplings that can let go (docs/design.md §8; off: (0, 0), the ExoArm ids' default; ``LETTING_GO`` on)
    grip_force_range: tuple[float, float] = (0.0, 0.0)  # N, grip on the handle × strength (Jamar-type cylinder grip)
    grip_friction: tuple[float, float] = (0.4, 0.6)  # hand–handle μ (bare hand on aluminium 0.50), with the grip only
    strap_stiffening_mm: tuple[float, float] = (0.0, 0.0)  # δ0 of k(δ) = k0 e^{δ/δ0} (Schiebl 2025: 1/b = 25–100 mm)

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            check_range(f.name, v, what="strapped option")
        if self.body_mass_range[0] <= 0.0 or self.segment_length_scale[0] <= 0.0:
            raise ValueError(
                f"body_mass_range and segment_length_scale must be > 0, got {self.body_mass_range}, "
                f"{self.segment_length_scale}"
            )
        for name in POSITIVE_RANGES:
            if getattr(self, name)[0] <= 0.0:
                raise ValueError(f"strapped option {name} must be > 0 (a coupling needs it), got {getattr(self, name)}")
        if self.misalignment_mm[1] > 100.0:
            raise ValueError(f"misalignment_mm must be at most 100 mm (a strapped arm), got {self.misalignment_mm}")
        for name in ("grip_force_range", "strap_stiffening_mm"):
            lo, hi = getattr(self, name)
            if hi > 0.0 and lo <= 0.0:
                raise ValueError(f"strapped option {name} must be (0, 0) (off) or have lo > 0, got {(lo, hi)}")
        if self.grip_force_range[1] > 0.0 and self.grip_friction[0] <= 0.0:
            raise ValueError(f"strapped option grip_friction must be > 0 with a grip, got {self.grip_friction}")

    @property
    def grasp_limited(self) -> bool:
        """Whether the handle grasp has a grip limit (and slips beyond it)."""
        return self.grip_force_range[1] > 0.0

    @property
    def straps_stiffen(self) -> bool:
        """Whether the cuffs stiffen with their deflection."""
        return self.strap_stiffening_mm[1] > 0.0


@dataclass
class StrappedParams:
    """One episode's strapped wearer (SI units). Coupling rows follow ``COUPLINGS`` (upper-arm cuff, forearm cuff,
    handle); stiffness and damping in each coupling's exo-site frame, order (tx, ty, tz, rx, ry, rz)."""

    sex: str = "male"
    body_mass: float = 0.0
    segment_length: np.ndarray = field(default_factory=lambda: np.zeros(3))
    segment_mass: np.ndarray = field(default_factory=lambda: np.zeros(3))
    segment_com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    segment_inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))  # (sagittal, transverse, long)
    joint_stiffness: np.ndarray = field(default_factory=lambda: np.zeros(7))
    joint_damping: np.ndarray = field(default_factory=lambda: np.zeros(7))
    coupling_stiffness: np.ndarray = field(default_factory=lambda: np.zeros((3, 6)))
    coupling_damping: np.ndarray = field(default_factory=lambda: np.zeros((3, 6)))
    damping_ratio: np.ndarray = field(default_factory=lambda: np.zeros(3))
    shoulder_offset: np.ndarray = field(default_factory=lambda: np.zeros(3))  # m, world frame
    elbow_offset: np.ndarray = field(default_factory=lambda: np.zeros(3))  # m, world frame at the zero pose
    grip_force: float = 0.0  # N, the drawn grip at nominal strength (0: the grasp holds any load)
    grip_friction: float = 0.0  # hand–handle μ
    strap_delta0: float = 0.0  # m, the straps' stiffening length δ0 (0: linear straps)

    def rows(self, index: StrappedIndex) -> tuple[np.ndarray, np.ndarray]:
        """(K, D), each (nc, 6): the rows of the couplings ``index`` has, in its order."""
        rows = [list(COUPLINGS).index(c) for c in index.couplings]
        return self.coupling_stiffness[rows].copy(), self.coupling_damping[rows].copy()


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.standard_normal(3)
    return v / np.linalg.norm(v)


def draw_params(rng: np.random.Generator, index: StrappedIndex, ranges: StrappedRanges | None = None) -> StrappedParams:
    """Draw one episode's strapped wearer from ``rng`` (the env's ``np_random``); ``index`` gives each coupling's
    long axis (``StrappedIndex.long_axis``; a coupling the exo lacks takes z)."""
    r = ranges or StrappedRanges()
    p = StrappedParams()
    draw_segments(rng, r, p)  # the v0 payload's draws in the v0 order
    # passive joints
    k = N_PROXIMAL_JOINTS
    p.joint_stiffness = np.concatenate(
        [rng.uniform(*r.passive_stiffness_range, size=k), rng.uniform(*r.wrist_passive_stiffness_range, size=7 - k)]
    )
    p.joint_damping = np.concatenate(
        [rng.uniform(*r.passive_damping_range, size=k), rng.uniform(*r.wrist_passive_damping_range, size=7 - k)]
    )
    # couplings
    long_axis = dict(zip(index.couplings, index.long_axis.tolist(), strict=True))
    for c, name in enumerate(COUPLINGS):
        if name == "handle":
            trans = rng.uniform(*r.grasp_stiffness, size=3)
            rot_long = rng.uniform(*r.grasp_rot_stiffness_long)
            rot_tilt = rng.uniform(*r.grasp_rot_stiffness_tilt, size=2)
        else:
            along = rng.uniform(*r.cuff_stiffness_along)
            trans = np.array([along, *rng.uniform(*r.cuff_stiffness_across, size=2)])
            rot_long = rng.uniform(*r.cuff_rot_stiffness_long)
            rot_tilt = rng.uniform(*r.cuff_rot_stiffness_tilt, size=2)
        zeta = float(rng.uniform(*r.damping_ratio))
        a = long_axis.get(name, 2)
        others = [i for i in range(3) if i != a]
        K = np.empty(6)
        K[a], K[others] = trans[0], trans[1:]
        K[3 + a], K[[3 + i for i in others]] = rot_long, rot_tilt
        # damping ratio ζ of each axis with the held segment: translation with its mass, rotation with its
        # principal moment about the CoM (longitudinal about the long axis, the mean of the other two across)
        s = SEGMENT_ORDER.index(COUPLING_SEGMENT[name])
        m = p.segment_mass[s]
        inertia = np.full(3, 0.5 * (p.segment_inertia[s, 0] + p.segment_inertia[s, 1]))
        inertia[a] = p.segment_inertia[s, 2]
        D = np.empty(6)
        D[:3] = 2.0 * zeta * np.sqrt(K[:3] * m)
        D[3:] = 2.0 * zeta * np.sqrt(K[3:] * inertia)
        p.coupling_stiffness[c], p.coupling_damping[c], p.damping_ratio[c] = K, D, zeta
    # misalignment of the shoulder and the elbow centre
    lo, hi = r.misalignment_mm
    p.shoulder_offset = 1e-3 * rng.uniform(lo, hi) * _unit(rng)
    p.elbow_offset = 1e-3 * rng.uniform(lo, hi) * _unit(rng)
    # the couplings that can let go: drawn last and only when on, so the stream of the ExoArm ids is unchanged
    if r.grasp_limited:
        p.grip_force = float(rng.uniform(*r.grip_force_range))
        p.grip_friction = float(rng.uniform(*r.grip_friction))
    if r.straps_stiffen:
        p.strap_delta0 = 1e-3 * float(rng.uniform(*r.strap_stiffening_mm))
    return p


LETTING_GO: dict[str, tuple[float, float]] = {
    "grip_force_range": (158.0, 236.0),
    "strap_stiffening_mm": (25.0, 100.0),
}
"""The ``human_options`` that turn on the couplings that can let go (the leading envs' default): the maximum grip
on 38–76 mm cylinders, 158–236 N (multi-axis grip dynamometer, 16 subjects: PMC3855544, Ergonomics), scaled by
the person's strength, and the straps' stiffening length δ0 = 1/b with Schiebl et al.'s (2025) exponential rates
b = 0.01–0.04 mm⁻¹ (their subject-group regressions, translation)."""


def nonlinear_couplings_reason(r: StrappedRanges) -> str | None:
    """Why the compiled loop cannot run these ranges (its coupling twin, ``exo_gym.compiled.coupling``, is the
    linear spring-damper), or None."""
    on = [n for n, v in (("grip_force_range", r.grasp_limited), ("strap_stiffening_mm", r.straps_stiffen)) if v]
    if not on:
        return None
    return (
        f"the couplings that can let go ({', '.join(on)}: the grasp's slip, the straps' stiffening) have no twin in "
        "the compiled loop (exo_gym.compiled.coupling is the linear spring-damper); the strapped wearer runs on the "
        "Python path"
    )


def coupling_law(p: StrappedParams, index: StrappedIndex, strength: float = 1.0) -> CouplingLaw | None:
    """The episode's ``CouplingLaw`` (None if both parts are off): the grip ``p.grip_force`` × ``strength`` (the
    person's strength relative to the nominal man's, ``MotorParams.strength`` / ``STRENGTH_MALE``) with μ =
    ``p.grip_friction``, and the straps' δ0 = ``p.strap_delta0``."""
    grasp = GraspLimit(p.grip_force * strength, p.grip_friction) if p.grip_force > 0.0 else None
    if grasp is None and p.strap_delta0 <= 0.0:
        return None
    return CouplingLaw(tuple(index.couplings), p.strap_delta0, grasp)


class NominalHuman:
    """The composed model's human body placements as compiled (what misalignment offsets are added to)."""

    def __init__(self, model: mujoco.MjModel, index: StrappedIndex) -> None:
        b = index.human_bodies
        self.upper_arm_pos = model.body_pos[b["upper_arm"]].copy()
        self.forearm_pos = model.body_pos[b["forearm"]].copy()
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)  # qpos0 = 0: the zero pose
        self.thorax_rot = data.xmat[index.human_thorax].reshape(3, 3).copy()
        self.upper_arm_rot = data.xmat[b["upper_arm"]].reshape(3, 3).copy()


def apply_params(
    model: mujoco.MjModel, index: StrappedIndex, params: StrappedParams, nominal: NominalHuman, data: mujoco.MjData
) -> None:
    """Write ``params`` into ``model`` in place, then ``mj_setConst`` (``data``: scratch for it): the segments'
    mass, CoM (on the long axis) and principal inertia; the person's joint stiffness and damping; the shoulder
    centre moved by ``shoulder_offset`` and the elbow centre by ``elbow_offset`` (both world vectors at the zero
    pose, relative to the exo's joint centres). Nothing else is written (the coupling stiffness and damping are
    not model fields: pass ``params.rows(index)`` to ``apply_couplings``)."""
    for s, seg in enumerate(SEGMENT_ORDER):
        b = index.human_bodies[seg]
        model.body_mass[b] = params.segment_mass[s]
        model.body_ipos[b] = (0.0, 0.0, params.segment_com[s])
        model.body_iquat[b] = (1.0, 0.0, 0.0, 0.0)
        model.body_inertia[b] = params.segment_inertia[s]
    model.jnt_stiffness[index.human_joints] = params.joint_stiffness
    model.dof_damping[index.human_dof] = params.joint_damping
    bodies = index.human_bodies
    model.body_pos[bodies["upper_arm"]] = nominal.upper_arm_pos + nominal.thorax_rot.T @ params.shoulder_offset
    model.body_pos[bodies["forearm"]] = nominal.forearm_pos + nominal.upper_arm_rot.T @ (
        params.elbow_offset - params.shoulder_offset
    )
    mujoco.mj_setConst(model, data)
