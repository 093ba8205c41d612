"""The muscled wearer's model: an exo MJCF (v1: its payload bodies deleted, cuff sites added) plus MyoSuite's right
arm (``myo-sim``'s ``myoarm_r``: the MoBL upper-extremity model of Holzbaur et al. 2005, 63 muscles on a passive
torso scaffold), composed with ``mujoco.MjSpec`` (docs/design.md, "The muscled wearer (myoarm)").

``compose_myoarm(exo_xml, fit_to_exo=False)`` builds the arm's spec with myo-sim's own builder, makes it cheap to
simulate and attaches it beside the exo:

- the fingers and thumb are rigid (their 20 joints deleted: the hand holds the handle as one body; the finger
  muscles still cross the wrist, their moment arms at the wrist are kept);
- every contact of the person is off (``contype = conaffinity = 0``, the explicit pairs and excludes deleted): the
  couplings are the only interaction, as for the torque-driven strapped wearer;
- the shoulder girdle's ten joints (clavicle, scapula and their "phantom" counter-rotations) stay, driven by
  MyoSuite's 11 joint equality constraints from the elevation and plane-of-elevation angles (the scapulohumeral
  rhythm, de Groot & Brand 2001 as in MoBL); their joint limits are dropped (the equalities hold them, and limit
  rows of joints sitting at the end of their range in the zero pose would only add constraint rows);
- the person is turned to face +x (MoBL: −y after myo-sim's scaffold) and placed so that the glenohumeral centre
  (the ``humerus_r`` origin) is the exo's first joint anchor in the zero pose;
- only with ``fit_to_exo`` (the wearer's option of that name; off by default, the ExoArm ids' MoBL keeps its own
  segment lengths): the upper arm and the forearm scaled lengthwise to the exo's links (``segment_scales``,
  within ×0.9–1.1: for exo_arm.xml × 1.032 and × 1.066, MoBL's 0.291 m upper arm to the exo's 0.300 m and its
  elbow-to-grip reach to the exo's elbow-to-handle 0.355 m): the bones' frames' contents scaled, the muscles'
  length ranges with their paths (``_rescale_length_ranges``), so that the person fits the exo at strap-in without
  a gap (with the wearer's strap-in that slides the sites, ``MyoChain.slide_axes``);
- three sites where the exo holds the arm: ``human_upper_arm_cuff`` on the humerus and ``human_forearm_cuff`` on
  the radius (on each segment's axis, at the exo cuffs' distances from the shoulder and the elbow), ``human_grip``
  in the palm; strap-in re-places them onto the exo's sites (``exo_gym.strapped.strap_in.place_human_sites``).

The exo's bodies, joints and actuators come first (indices 0..n-1), as for the torque-driven wearer. The index is a
``StrappedIndex`` whose ``human_joints``/``human_qpos``/``human_dof`` are the person's seven independent
coordinates (``MYO_COORDINATES``) and ``human_actuators`` the 63 muscles; ``MyoChain`` holds what the wearer needs
besides (the girdle's dependent joints, the coordinate map).
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass, replace

import mujoco
import numpy as np

from exo_gym.model import ArmSpec, resolve_xml
from exo_gym.strapped.compose import COUPLING_SEGMENT, StrappedIndex, StrappedModel, _shoulder_anchor, exo_spec_v1

#: Prefix of every element of the person in the composed model.
MYO_PREFIX = "human_"
#: The person's independent coordinates (MoBL names, composed), in the exo's motion order as far as they match:
#: plane of elevation, elevation, axial rotation, elbow flexion, pro/supination, wrist flexion, wrist deviation.
MYO_COORDINATES: tuple[str, ...] = (
    "human_elv_angle_r",
    "human_shoulder_elv_r",
    "human_shoulder_rot_r",
    "human_elbow_flexion_r",
    "human_pro_sup_r",
    "human_flexion_r",
    "human_deviation_r",
)
#: The joints of the fingers and thumb (myo-sim names), deleted: a rigid hand around the handle.
FINGER_JOINT_PREFIXES = ("cmc_", "mp_flexion", "ip_flexion", "mcp", "pm", "md")
#: The person's segments (composed body names): the humerus, the radius (it pro/supinates, as the exo's forearm
#: cuff link does) and the hand (the capitate carries the rigid metacarpals and fingers).
MYO_SEGMENT_BODIES: dict[str, str] = {
    "upper_arm": "human_humerus_r",
    "forearm": "human_radius_r",
    "hand": "human_capitate_r",
}
#: The person's coupling sites: name -> body. Positions are computed from the bones (``_site_positions``).
MYO_SITES: dict[str, str] = {
    "upper_arm_cuff": "human_upper_arm_cuff",
    "forearm_cuff": "human_forearm_cuff",
    "handle": "human_grip",
}
#: The bodies of the coupling sites.
SITE_BODIES = {"upper_arm_cuff": "humerus_r", "forearm_cuff": "radius_r", "handle": "capitate_r"}
#: Distances of the cuffs along the segments (m): the bundled exos' cuffs, 0.19 m below the shoulder centre and
#: 0.21 m past the elbow (exo_gym.strapped.compose.BUNDLED_CUFFS); the grip 0.08 m past the wrist centre, the
#: middle of an adult palm (metacarpal length ≈ 0.065 m plus the carpals).
CUFF_DISTANCE = {"upper_arm_cuff": 0.19, "forearm_cuff": 0.21, "handle": 0.08}
MYO_ROOT_BODY = "human_Full Body"
#: The person's segments scaled to the exo's links (``_scale_segments``): the bodies whose frames' contents (child
#: bodies, sites, geoms, joints, CoM; the bone meshes) are scaled by each factor, and the bones that span them.
SCALED_BODIES = {"upper_arm": ("humerus_r",), "forearm": ("ulna_r", "radius_r")}
SEGMENT_ENDS = {"upper_arm": ("humerus_r", "ulna_r"), "forearm": ("ulna_r", "lunate_r")}
SLIDE_LIMIT = {"upper_arm_cuff": 0.05, "forearm_cuff": 0.05, "handle": 0.01}
"""m: how far from its nominal place (``CUFF_DISTANCE``) the strap-in may put each person's site along its axis: a
cuff anywhere within 5 cm along its segment (where the exo's cuff lands when it is donned), the handle bar up to
1 cm deeper in the palm or further into the fingers (the nominal 0.08 m past the wrist centre is at MoBL's
metacarpal heads, 0.08 m past the lunate)."""
SEGMENT_SCALE_RANGE = (0.9, 1.1)
"""The person's segment-length factors stay within the torque-driven wearer's range (``segment_length_scale``, ×
de Leva 1996's mean): MoBL (Holzbaur et al. 2005, a 50th-percentile man) scaled to the exo's links is a person of
that size, and an exo whose links ask for more is fitted as far as this range goes."""


def myo_sim_problem() -> str | None:
    """Why the myoarm wearer cannot be built here (myo-sim missing), or None."""
    try:
        import myo_sim  # noqa: F401
    except ImportError:
        return (
            "the myoarm wearer needs the optional package myo-sim (MyoSuite's models): pip install -e '.[myo]' "
            "(or pip install myo-sim==0.2.3)"
        )
    return None


@functools.lru_cache(maxsize=1)
def _myoarm_spec_built() -> mujoco.MjSpec:
    problem = myo_sim_problem()
    if problem:
        raise ImportError(problem)
    import myo_sim

    with warnings.catch_warnings():  # myo-sim attaches its own parts with an empty prefix (a harmless warning)
        warnings.simplefilter("ignore", UserWarning)
        return myo_sim.load_spec("myoarm_r")


def myoarm_spec() -> mujoco.MjSpec:
    """MyoSuite's right arm on its passive torso scaffold (``myo_sim.load_spec("myoarm_r")``), uncompiled: a copy
    of the one built per process (myo-sim's build takes seconds, a copy milliseconds)."""
    return _myoarm_spec_built().copy()


@dataclass(frozen=True)
class MyoChain:
    """The person's joints beyond the seven coordinates: every human dof (``dofs``, qpos ``qpos``), which of them are
    the coordinates (``coord_cols``: position of coordinate c in ``dofs``), and the equality-driven ones
    (``dependent``: rows (dof position, coordinate index, polynomial coefficients c0..c4, qpos0 of the dependent,
    qpos0 of the driver))."""

    dofs: np.ndarray  # (nh,) dof addresses of every person's joint (all hinges: qpos address = dof address order)
    qpos: np.ndarray  # (nh,)
    coord_cols: np.ndarray  # (7,) positions in dofs of the coordinates
    dep_rows: np.ndarray  # (nd,) positions in dofs of the dependent joints
    dep_coord: np.ndarray  # (nd,) the coordinate (0..6) each depends on
    dep_poly: np.ndarray  # (nd, 5) polynomial coefficients (MuJoCo's joint equality)
    dep_ref: np.ndarray  # (nd, 2) qpos0 of the dependent and of its driver
    muscles: np.ndarray  # (63,) actuator ids
    root_body: int  # the scaffold's root body (misalignment moves it)
    elbow_body: int  # the ulna (the elbow misalignment moves it)
    neutral: np.ndarray  # (7,) the coordinates of the exo's zero pose (arm hanging, palm facing the body)
    scale: dict[str, float] | None = None  # the segment-length factors (``segment_scales``; 1.0: MoBL's own)
    # (nc, 3) the sites' free axes in their bodies' frames (``_slide_axes``), (nc,) m how far along them
    # (``SLIDE_LIMIT``): only with ``fit_to_exo``, else None (the strap-in holds every site where it is on the bone)
    slide_axes: np.ndarray | None = None
    slide_limits: np.ndarray | None = None

    def full(self, q7: np.ndarray) -> np.ndarray:
        """(nh,) every human joint angle from the coordinates (the dependent ones by their equality)."""
        q = np.zeros(len(self.dofs))
        q[self.coord_cols] = q7
        x = np.asarray(q7)[self.dep_coord] - self.dep_ref[:, 1]
        c = self.dep_poly
        q[self.dep_rows] = self.dep_ref[:, 0] + c[:, 0] + x * (c[:, 1] + x * (c[:, 2] + x * (c[:, 3] + x * c[:, 4])))
        return q

    def map_matrix(self, q7: np.ndarray) -> np.ndarray:
        """T (nh, 7) = ∂q_full/∂q7 at ``q7``: human joint velocities = T q̇7, coordinate forces = Tᵀ τ_full."""
        T = np.zeros((len(self.dofs), 7))
        T[self.coord_cols, np.arange(7)] = 1.0
        x = np.asarray(q7)[self.dep_coord] - self.dep_ref[:, 1]
        c = self.dep_poly
        T[self.dep_rows, self.dep_coord] = c[:, 1] + x * (2 * c[:, 2] + x * (3 * c[:, 3] + x * 4 * c[:, 4]))
        return T


def compose_myoarm(exo_xml: str, fit_to_exo: bool = False) -> tuple[StrappedModel, MyoChain]:
    """Compose ``exo_xml`` (a bare name: exo_gym/assets) with MyoSuite's right arm (see the module docstring).
    ``fit_to_exo``: the upper arm and forearm scaled to the exo's links (``segment_scales``) and the chain's slide
    axes set (``MyoChain.slide_axes``); False (the default): MoBL's own segment lengths (every ``scale`` 1.0) and no
    slides, the composition of the ExoArm ids' muscled wearer.

    Returns the composed model (a ``StrappedModel``: ``index`` as for the torque-driven wearer, with the person's
    seven coordinates as ``human_joints`` and the muscles as ``human_actuators``) and the ``MyoChain``. Raises
    ImportError without myo-sim, ValueError if the exo lacks a cuff site (the myoarm wearer needs all three)."""
    spec, present, bundled = exo_spec_v1(exo_xml)
    source = resolve_xml(exo_xml)
    exo_model = spec.compile()
    arm = ArmSpec.from_model(exo_model, source=source)
    missing = [c for c in MYO_SITES if c not in present]
    if missing:
        raise ValueError(
            f"{source} has no site {missing}: the myoarm wearer is strapped at the upper-arm cuff, the forearm cuff "
            "and the handle (add sites with these names on the exo's upper-arm and forearm links)"
        )
    anchor = _shoulder_anchor(exo_model)

    human = myoarm_spec()
    scale = segment_scales(exo_model) if fit_to_exo else dict.fromkeys(SCALED_BODIES, 1.0)
    _scale_segments(human, scale)
    # the fingers rigid, no contacts, the girdle's limits off (held by the equalities)
    for j in list(human.joints):
        if j.name.startswith(FINGER_JOINT_PREFIXES):
            human.delete(j)
    for p in list(human.pairs):
        human.delete(p)
    for e in list(human.excludes):
        human.delete(e)
    for g in human.geoms:
        g.contype, g.conaffinity = 0, 0
    dependent = {e.name1 for e in human.equalities}
    for j in human.joints:
        if j.name in dependent:
            j.limited = mujoco.mjtLimited.mjLIMITED_FALSE
    for name, body in SITE_BODIES.items():
        human.body(body).add_site(name=MYO_SITES[name][len(MYO_PREFIX) :], size=[0.01, 0, 0], rgba=[0.2, 0.4, 1, 1])

    frame = spec.worldbody.add_frame()
    frame.quat = [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)]  # +90° about z: MoBL's −y (forward) to +x
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        spec.attach(human, frame=frame, prefix=MYO_PREFIX)
    model = spec.compile()
    _rescale_length_ranges(model, spec, scale)
    _place(model, spec, frame, anchor)
    index, chain = _index(model, arm, present)
    axes, limits = None, None
    if fit_to_exo:
        axes, limits = _slide_axes(model, index), np.array([SLIDE_LIMIT[c] for c in index.couplings])
    chain = replace(chain, scale=scale, slide_axes=axes, slide_limits=limits)
    return StrappedModel(model=model, spec=spec, index=index, exo_spec=arm, source=source, bundled=bundled), chain


@functools.lru_cache(maxsize=1)
def _mobl_geometry() -> tuple[dict[str, float], np.ndarray]:
    """MoBL's segment lengths as myo-sim builds it (m: glenohumeral centre to the elbow axis's ``ulna_r`` origin,
    that to the wrist's ``lunate_r`` origin) and its muscles' lengths at qpos0 (the unscaled arm's, for
    ``_rescale_length_ranges``)."""
    m = myoarm_spec().compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    lengths = {
        seg: float(np.linalg.norm(d.xpos[m.body(b).id] - d.xpos[m.body(a).id])) for seg, (a, b) in SEGMENT_ENDS.items()
    }
    muscles = [a for a in range(m.nu) if int(m.actuator_dyntype[a]) == int(mujoco.mjtDyn.mjDYN_MUSCLE)]
    return lengths, d.actuator_length[muscles].copy()


def segment_scales(exo_model: mujoco.MjModel) -> dict[str, float]:
    """The factors that give MoBL's upper arm and forearm the exo's link lengths (its shoulder anchor to the elbow
    joint's, that to the wrist's: the anchors of its joints 0, 3 and 5 in the zero pose), clipped to
    ``SEGMENT_SCALE_RANGE``; 1 for an exo without those joints. ExoArm (exo_arm.xml): 0.300 and 0.265 m against
    MoBL's 0.291 and 0.258 m."""
    mobl, _ = _mobl_geometry()
    if exo_model.njnt < 6:
        return {seg: 1.0 for seg in SCALED_BODIES}
    d = mujoco.MjData(exo_model)
    mujoco.mj_kinematics(exo_model, d)
    a = d.xanchor
    handle = d.site_xpos[mujoco.mj_name2id(exo_model, mujoco.mjtObj.mjOBJ_SITE, "handle")]
    exo = {
        "upper_arm": float(np.linalg.norm(a[3] - a[0])),
        "forearm": float(np.linalg.norm(handle - a[3])) - CUFF_DISTANCE["handle"],
    }
    lo, hi = SEGMENT_SCALE_RANGE
    return {seg: float(np.clip(exo[seg] / mobl[seg], lo, hi)) for seg in SCALED_BODIES}


def _scale_segments(human: mujoco.MjSpec, scale: dict[str, float]) -> None:
    """Scale the person's upper arm and forearm lengthwise by ``scale`` (their bones uniformly: in each body of
    ``SCALED_BODIES`` every child body's, site's, geom's and joint's position, the CoM, and the bone mesh; the
    masses and the wrapping surfaces' sizes as MoBL has them). The muscles' paths scale with their attachment sites
    and wrapping geoms (their operating lengths by ``_rescale_length_ranges``)."""
    for seg, bodies in SCALED_BODIES.items():
        f = scale[seg]
        if f == 1.0:
            continue
        for name in bodies:
            b = human.body(name)
            for child in b.bodies:
                child.pos = list(f * np.asarray(child.pos))
            for el in (*b.sites, *b.joints):
                el.pos = list(f * np.asarray(el.pos))
            for g in b.geoms:
                g.pos = list(f * np.asarray(g.pos))
                if int(g.type) == int(mujoco.mjtGeom.mjGEOM_MESH) and g.meshname:
                    mesh = human.mesh(g.meshname)
                    mesh.scale = list(f * np.asarray(mesh.scale))
            b.ipos = list(f * np.asarray(b.ipos))


def _rescale_length_ranges(model: mujoco.MjModel, spec: mujoco.MjSpec, scale: dict[str, float]) -> None:
    """Each muscle's length range (myo-sim gives them explicitly) × the ratio of its path length at qpos0 in the
    scaled arm to the unscaled one: a muscle of a longer bone works over a proportionally longer range, at the same
    normalised lengths (MuJoCo's L0 = (range of lengths) / (range of normalised lengths)). Nothing if unscaled."""
    if all(f == 1.0 for f in scale.values()):
        return
    _, unscaled = _mobl_geometry()
    d = mujoco.MjData(model)
    mujoco.mj_forward(model, d)
    muscles = [a for a in range(model.nu) if int(model.actuator_dyntype[a]) == int(mujoco.mjtDyn.mjDYN_MUSCLE)]
    ratio = d.actuator_length[muscles] / unscaled
    model.actuator_lengthrange[muscles] *= ratio[:, None]
    for a, r in zip(muscles, ratio, strict=True):
        act = spec.actuator(model.actuator(a).name)
        act.lengthrange = list(r * np.asarray(act.lengthrange))


def _slide_axes(model: mujoco.MjModel, index: StrappedIndex) -> np.ndarray:
    """(nc, 3): each coupling's segment axis in its person's site's body frame (the glenohumeral centre to the
    elbow's ``ulna_r`` origin for the upper-arm cuff, that to the wrist's ``lunate_r`` for the forearm cuff and the
    grip: the hand continues the forearm in the zero pose), along which the strap-in may move the site
    (``SLIDE_LIMIT``, ``exo_gym.myoarm.wearer.myo_ik``)."""
    d = mujoco.MjData(model)
    mujoco.mj_kinematics(model, d)
    out = np.zeros((len(index.couplings), 3))
    for c, name in enumerate(index.couplings):
        seg = COUPLING_SEGMENT[name]
        a, b = (model.body(MYO_PREFIX + n).id for n in SEGMENT_ENDS["upper_arm" if seg == "upper_arm" else "forearm"])
        u = d.xpos[b] - d.xpos[a]
        body = int(model.site_bodyid[index.human_sites[c]])
        out[c] = d.xmat[body].reshape(3, 3).T @ (u / np.linalg.norm(u))
    return out


def _place(model: mujoco.MjModel, spec: mujoco.MjSpec, frame: mujoco.MjsFrame, anchor: np.ndarray) -> None:
    """Place the person (compiled at the scaffold's origin) so that the glenohumeral centre is the exo's shoulder
    anchor, and the coupling sites on the segments' axes at the exo's distances (zero pose; written into the model
    and the spec alike, so ``spec.to_xml()`` has them)."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    body = {n: model.body(MYO_PREFIX + n).id for n in ("humerus_r", "ulna_r", "lunate_r")}
    shift = anchor - data.xpos[body["humerus_r"]]
    root = model.body(MYO_ROOT_BODY).id
    model.body_pos[root] += shift  # the root's parent is the world frame (the attach frame is compiled away)
    frame.pos = list(shift)  # the attach frame was at the origin
    mujoco.mj_kinematics(model, data)
    gh, elbow, wrist = (data.xpos[body[n]].copy() for n in ("humerus_r", "ulna_r", "lunate_r"))
    u_axis = (elbow - gh) / np.linalg.norm(elbow - gh)
    f_axis = (wrist - elbow) / np.linalg.norm(wrist - elbow)
    world = {
        "upper_arm_cuff": gh + CUFF_DISTANCE["upper_arm_cuff"] * u_axis,
        "forearm_cuff": elbow + CUFF_DISTANCE["forearm_cuff"] * f_axis,
        "handle": wrist + CUFF_DISTANCE["handle"] * f_axis,
    }
    for name, p in world.items():
        site = model.site(MYO_SITES[name]).id
        b = int(model.site_bodyid[site])
        local = data.xmat[b].reshape(3, 3).T @ (p - data.xpos[b])
        model.site_pos[site] = local
        model.site_sameframe[site] = 0  # compiled at the body origin: MuJoCo would ignore site_pos otherwise
        spec.site(MYO_SITES[name]).pos = list(local)


def _id(model: mujoco.MjModel, obj: mujoco.mjtObj, name: str) -> int:
    i = mujoco.mj_name2id(model, obj, name)
    if i < 0:
        raise ValueError(f"the composed myoarm model has no {obj.name[6:].lower()} named {name!r}")
    return int(i)


def _chain(model: mujoco.MjModel, coords: list[int]) -> tuple[np.ndarray, ...]:
    human = [j for j in range(model.njnt) if model.joint(j).name.startswith(MYO_PREFIX)]
    if any(int(model.jnt_type[j]) != int(mujoco.mjtJoint.mjJNT_HINGE) for j in human):
        raise ValueError("the myoarm has a joint that is not a hinge (expected hinges only)")
    dofs = model.jnt_dofadr[human]
    qpos = model.jnt_qposadr[human]
    pos_of = {j: i for i, j in enumerate(human)}
    coord_of = {j: c for c, j in enumerate(coords)}
    rows, dep_coord, poly, ref = [], [], [], []
    for e in range(model.neq):
        if int(model.eq_type[e]) != int(mujoco.mjtEq.mjEQ_JOINT):
            raise ValueError(f"the myoarm has an equality constraint {model.eq(e).name!r} that is not a joint coupling")
        j1, j2 = int(model.eq_obj1id[e]), int(model.eq_obj2id[e])
        if j2 not in coord_of:
            raise ValueError(f"equality {model.eq(e).name!r} is driven by a joint that is not a coordinate")
        rows.append(pos_of[j1])
        dep_coord.append(coord_of[j2])
        poly.append(model.eq_data[e, :5].copy())
        ref.append([model.qpos0[model.jnt_qposadr[j1]], model.qpos0[model.jnt_qposadr[j2]]])
    return (
        dofs,
        qpos,
        np.array([pos_of[j] for j in coords]),
        np.array(rows),
        np.array(dep_coord),
        np.array(poly),
        (np.array(ref)),
    )


def _index(model: mujoco.MjModel, arm: ArmSpec, present: list[str]) -> tuple[StrappedIndex, MyoChain]:
    n = arm.n
    exo_joints = [_id(model, mujoco.mjtObj.mjOBJ_JOINT, name) for name in arm.joint_names]
    exo_act = np.array([_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name) for name in arm.actuator_names])
    if exo_joints != list(range(n)) or not np.array_equal(exo_act, np.arange(n)):
        raise ValueError("composition put exo joints or actuators after the person's (they must be 0..n-1)")
    coords = [_id(model, mujoco.mjtObj.mjOBJ_JOINT, c) for c in MYO_COORDINATES]
    muscles = np.array(
        [a for a in range(model.nu) if int(model.actuator_dyntype[a]) == int(mujoco.mjtDyn.mjDYN_MUSCLE)]
    )
    exo_sites = np.array([_id(model, mujoco.mjtObj.mjOBJ_SITE, c) for c in present])
    human_sites = np.array([_id(model, mujoco.mjtObj.mjOBJ_SITE, MYO_SITES[c]) for c in present])
    bodies = {s: _id(model, mujoco.mjtObj.mjOBJ_BODY, b) for s, b in MYO_SEGMENT_BODIES.items()}
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    long_axis = []
    for c, s in zip(present, exo_sites, strict=True):
        seg = {"upper_arm": ("humerus_r", "ulna_r"), "forearm": ("ulna_r", "lunate_r"), "hand": ("lunate_r", None)}
        a, b = seg[COUPLING_SEGMENT[c]]
        pa = data.xpos[_id(model, mujoco.mjtObj.mjOBJ_BODY, MYO_PREFIX + a)]
        pb = (
            data.site_xpos[human_sites[list(present).index(c)]]
            if b is None
            else data.xpos[_id(model, mujoco.mjtObj.mjOBJ_BODY, MYO_PREFIX + b)]
        )
        axis = (pb - pa) / np.linalg.norm(pb - pa)
        long_axis.append(int(np.argmax(np.abs(data.site_xmat[s].reshape(3, 3).T @ axis))))
    dofs, qpos, cols, rows, dep_coord, poly, ref = _chain(model, coords)
    chain = MyoChain(
        dofs=dofs,
        qpos=qpos,
        coord_cols=cols,
        dep_rows=rows,
        dep_coord=dep_coord,
        dep_poly=poly,
        dep_ref=ref,
        muscles=muscles,
        root_body=_id(model, mujoco.mjtObj.mjOBJ_BODY, MYO_ROOT_BODY),
        elbow_body=_id(model, mujoco.mjtObj.mjOBJ_BODY, "human_ulna_r"),
        neutral=np.zeros(7),
    )
    chain = MyoChain(**{**chain.__dict__, "neutral": _neutral_pose(model, chain)})
    index = StrappedIndex(
        n_exo=n,
        exo_qpos=model.jnt_qposadr[exo_joints].copy(),
        exo_dof=model.jnt_dofadr[exo_joints].copy(),
        exo_actuators=exo_act,
        exo_link_bodies=tuple(model.jnt_bodyid[exo_joints].tolist()),
        human_joints=np.array(coords),
        human_qpos=model.jnt_qposadr[coords].copy(),
        human_dof=model.jnt_dofadr[coords].copy(),
        human_actuators=muscles,
        human_bodies=bodies,
        human_thorax=_id(model, mujoco.mjtObj.mjOBJ_BODY, "human_thorax")
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "human_thorax") >= 0
        else _id(model, mujoco.mjtObj.mjOBJ_BODY, "human_torso"),
        couplings=tuple(present),
        exo_sites=exo_sites,
        human_sites=human_sites,
        exo_site_bodies=model.site_bodyid[exo_sites].copy(),
        human_site_bodies=model.site_bodyid[human_sites].copy(),
        long_axis=np.array(long_axis, dtype=int),
        exo_joint_by_human=np.full(7, -1, dtype=int),
    )
    return index, chain


def _neutral_pose(model: mujoco.MjModel, chain: MyoChain) -> np.ndarray:
    """The coordinates of the exo's zero pose: all 0 but the pro/supination that turns the palm to the body (+y),
    i.e. the hand's radial side (second metacarpal) forward of its ulnar side (fifth)."""
    data = mujoco.MjData(model)
    best, best_q = -np.inf, 0.0
    lo, hi = model.jnt_range[model.joint(MYO_COORDINATES[4]).id]
    for q in np.linspace(lo, hi, 37):
        q7 = np.zeros(7)
        q7[4] = q
        data.qpos[chain.qpos] = chain.full(q7)
        mujoco.mj_kinematics(model, data)
        across = data.xpos[model.body("human_secondmc_r").id] - data.xpos[model.body("human_fifthmc_r").id]
        score = across[0] / np.linalg.norm(across)
        if score > best:
            best, best_q = score, q
    out = np.zeros(7)
    out[4] = best_q
    return out
