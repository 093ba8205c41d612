"""The arrays that cross between the env and its compiled substep loop (``substep_loop.env_step``), each generated
from one ordered table of (field, width) (``controllers.fast.layout.Layout``: offsets computed, no two fields
overlapping, tests/test_fast_layout.py). The loop module and the env side (``fast_path``) both read these names,
nothing else.

* ``P`` (``ADDRESSES``, int64): addresses of the MuJoCo structs, C functions, MjData views, the episode's tables and
  the kernel's packed arrays, and their shapes;
* ``iset`` (``SETTINGS``, int64) and ``rset`` (``REAL_SETTINGS``, float64): the frozen step configuration
  (``exo_gym.stepping.StepConfig``) and the person's gains of the episode;
* ``cnt`` (``COUNTERS``, int64): counters in and out (substep count, stop code, kernel status, warning counts);
* ``buf`` (``buffer_layout(n, obs_size)``, float64): the substep record the loop writes (clipped action, torques,
  saturation, the person's wrench), the step's results (``RESULTS``) and the observation; one array whose fields'
  offsets are in ``iset`` (``buf_*``), so that the loop unboxes one argument instead of eleven.
"""

from __future__ import annotations

from controllers.fast.layout import Layout

ADDRESSES = Layout(
    "P",
    (
        ("model", 1),  # mjModel*
        ("data", 1),  # mjData*
        ("fn_step1", 1),  # mujoco_capi.FUNCTIONS, in order
        ("fn_step2", 1),
        ("fn_apply_ft", 1),
        ("fn_object_velocity", 1),
        ("qpos", 1),  # MjData views
        ("qvel", 1),
        ("qacc", 1),
        ("ctrl", 1),
        ("qfrc_applied", 1),
        ("site_xpos", 1),
        ("site_xmat", 1),
        ("warning", 1),  # warning.number (int32, strided)
        ("target_pos", 1),  # the task's table of the episode
        ("target_quat", 1),
        ("target_twist", 1),
        ("target_accel", 1),
        ("intent_pos", 1),  # the person's intended motion
        ("intent_quat", 1),
        ("intent_twist", 1),
        ("noise_freq", 1),  # the person's disturbance
        ("noise_phase", 1),
        ("noise_amp", 1),
        ("tremor", 1),
        ("kernel_C", 1),  # the VDC kernel's packed arrays (controllers.fast.layout)
        ("kernel_G", 1),
        ("kernel_S", 1),
        ("kernel_Wk", 1),
        ("kernel_X", 1),
        ("nv", 1),  # shapes
        ("nsite", 1),
        ("nwarning", 1),
        ("rows_target", 1),
        ("rows_intent", 1),
        ("noise_sines", 1),
        ("rows_C", 1),
        ("rows_S", 1),
        ("cvel", 1),  # the strapped wearer: MjData.cvel, subtree_com; MjModel.body_rootid, site_bodyid (int32)
        ("subtree_com", 1),
        ("body_rootid", 1),
        ("site_bodyid", 1),
        ("nq", 1),  # the whole model's qpos / qvel / ctrl sizes (v1: the exo's n and the person's 7)
        ("nu", 1),
        ("nbody", 1),
        ("drive_hw", 1),  # the v2 hardware (exo_gym.drives, stepped in place): Drives.hw (n, 6)
        ("drive_state", 1),  # Drives.state (n, 4) [τ_m, θ_m, θ̇_m, applied torque]
        ("drive_fifo", 1),  # Drives.fifo (d, n), the delayed commands
        ("drive_fifo_rows", 1),  # d
        ("drive_head", 1),  # Drives.head (1,) int64, the ring's oldest row
        ("drive_rotor", 1),  # Drives.J_m (n,)
        ("encoder_reading", 1),  # Encoders.reading (2, n) [q; q̇]
        ("encoder_noise", 1),  # (frame_skip, n) this step's noise in counts
        ("frictionloss", 1),  # MjModel.dof_frictionloss (the exo's n first)
        ("friction_ff", 1),  # FrictionCompensated.table (n, 4) [F_c, F_v, ε, last feed-forward]
    ),
)
P_MODEL = ADDRESSES.offset("model")
P_DATA = ADDRESSES.offset("data")
P_FN_STEP1 = ADDRESSES.offset("fn_step1")
P_FN_STEP2 = ADDRESSES.offset("fn_step2")
P_FN_APPLY_FT = ADDRESSES.offset("fn_apply_ft")
P_FN_OBJECT_VELOCITY = ADDRESSES.offset("fn_object_velocity")
P_QPOS = ADDRESSES.offset("qpos")
P_QVEL = ADDRESSES.offset("qvel")
P_QACC = ADDRESSES.offset("qacc")
P_CTRL = ADDRESSES.offset("ctrl")
P_QFRC = ADDRESSES.offset("qfrc_applied")
P_XPOS = ADDRESSES.offset("site_xpos")
P_XMAT = ADDRESSES.offset("site_xmat")
P_WARN = ADDRESSES.offset("warning")
P_TPOS = ADDRESSES.offset("target_pos")
P_TQUAT = ADDRESSES.offset("target_quat")
P_TTWIST = ADDRESSES.offset("target_twist")
P_TACCEL = ADDRESSES.offset("target_accel")
P_HPOS = ADDRESSES.offset("intent_pos")
P_HQUAT = ADDRESSES.offset("intent_quat")
P_HTWIST = ADDRESSES.offset("intent_twist")
P_DFREQ = ADDRESSES.offset("noise_freq")
P_DPHASE = ADDRESSES.offset("noise_phase")
P_DAMP = ADDRESSES.offset("noise_amp")
P_DTREM = ADDRESSES.offset("tremor")
P_C = ADDRESSES.offset("kernel_C")
P_G = ADDRESSES.offset("kernel_G")
P_S = ADDRESSES.offset("kernel_S")
P_WK = ADDRESSES.offset("kernel_Wk")
P_X = ADDRESSES.offset("kernel_X")
P_NV = ADDRESSES.offset("nv")
P_NSITE = ADDRESSES.offset("nsite")
P_NWARN = ADDRESSES.offset("nwarning")
P_ROWS_T = ADDRESSES.offset("rows_target")
P_ROWS_H = ADDRESSES.offset("rows_intent")
P_M_SINES = ADDRESSES.offset("noise_sines")
P_ROWS_C = ADDRESSES.offset("rows_C")
P_ROWS_S = ADDRESSES.offset("rows_S")
P_CVEL = ADDRESSES.offset("cvel")
P_SUBTREE_COM = ADDRESSES.offset("subtree_com")
P_BODY_ROOTID = ADDRESSES.offset("body_rootid")
P_SITE_BODYID = ADDRESSES.offset("site_bodyid")
P_NQ = ADDRESSES.offset("nq")
P_NU = ADDRESSES.offset("nu")
P_NBODY = ADDRESSES.offset("nbody")
P_DHW = ADDRESSES.offset("drive_hw")
P_DSTATE = ADDRESSES.offset("drive_state")
P_DFIFO = ADDRESSES.offset("drive_fifo")
P_DFIFO_ROWS = ADDRESSES.offset("drive_fifo_rows")
P_DHEAD = ADDRESSES.offset("drive_head")
P_DROTOR = ADDRESSES.offset("drive_rotor")
P_ENC = ADDRESSES.offset("encoder_reading")
P_ENC_NOISE = ADDRESSES.offset("encoder_noise")
P_FRICTION = ADDRESSES.offset("frictionloss")
P_FRICTION_FF = ADDRESSES.offset("friction_ff")
PW = ADDRESSES.width

SETTINGS = Layout(
    "iset",
    (
        ("site", 1),  # the handle site id
        ("site_body", 1),  # its body id
        ("frame_skip", 1),
        ("controller", 1),  # CTRL_*
        ("allow_inconsistent", 1),  # 1: the VDC adapter accepts estimates that left the consistent cone
        ("adapt_motors", 1),  # 1: the kernel adapts the motor inertias (their validity is checked)
        ("intent", 1),  # 1: the person pushes (human mode "intent")
        ("warning0", 1),  # int32 offsets of the BADQPOS/BADQVEL/BADQACC counts in MjData.warning
        ("warning1", 1),
        ("warning2", 1),
        ("obj_site", 1),  # mjOBJ_SITE
        ("obs_qpos", 1),  # offsets of the base observation's fields (exo_gym.observation.ObservationLayout)
        ("obs_qvel", 1),
        ("obs_target_pos", 1),
        ("obs_target_quat", 1),
        ("obs_target_twist", 1),
        ("obs_target_accel", 1),
        ("obs_pose_error", 1),
        ("wearer", 1),  # WEARER_*
        ("n_couplings", 1),  # the strapped wearer's couplings (rows of the coupling arrays)
        ("handle_coupling", 1),  # the row of the handle's coupling (its wrench is ``human_wrench``)
        ("buf_action", 1),  # offsets of the record buffer's fields (buffer_layout)
        ("buf_low_level_torque", 1),
        ("buf_bad_torque", 1),
        ("buf_torque", 1),
        ("buf_saturated", 1),
        ("buf_human_wrench", 1),
        ("buf_results", 1),
        ("buf_obs", 1),
        ("buf_interaction", 1),
        ("buf_interaction_sq", 1),
        ("buf_interaction_peak", 1),
        ("obs_size", 1),  # the base observation's size (the buffer's obs field)
        ("hardware", 1),  # 1: the v2 drives and encoders (exo_gym.drives) between the controller and the joints
        ("friction_ff", 1),  # 1: the VDC controller's torque has the identified friction's feed-forward added
    ),
)
I_SITE = SETTINGS.offset("site")
I_BODY = SETTINGS.offset("site_body")
I_SKIP = SETTINGS.offset("frame_skip")
I_CTRL = SETTINGS.offset("controller")
I_ALLOW = SETTINGS.offset("allow_inconsistent")
I_ADAPT_MOTORS = SETTINGS.offset("adapt_motors")
I_INTENT = SETTINGS.offset("intent")
I_WARN0 = SETTINGS.offset("warning0")
I_WARN1 = SETTINGS.offset("warning1")
I_WARN2 = SETTINGS.offset("warning2")
I_OBJ_SITE = SETTINGS.offset("obj_site")
I_OBS_QPOS = SETTINGS.offset("obs_qpos")
I_OBS_QVEL = SETTINGS.offset("obs_qvel")
I_OBS_TPOS = SETTINGS.offset("obs_target_pos")
I_OBS_TQUAT = SETTINGS.offset("obs_target_quat")
I_OBS_TTWIST = SETTINGS.offset("obs_target_twist")
I_OBS_TACCEL = SETTINGS.offset("obs_target_accel")
I_OBS_POSE_ERROR = SETTINGS.offset("obs_pose_error")
I_WEARER = SETTINGS.offset("wearer")
I_NCOUPLING = SETTINGS.offset("n_couplings")
I_HANDLE_COUPLING = SETTINGS.offset("handle_coupling")
I_BUF_ACTION = SETTINGS.offset("buf_action")
I_BUF_LOW_LEVEL_TORQUE = SETTINGS.offset("buf_low_level_torque")
I_BUF_BAD_TORQUE = SETTINGS.offset("buf_bad_torque")
I_BUF_TORQUE = SETTINGS.offset("buf_torque")
I_BUF_SATURATED = SETTINGS.offset("buf_saturated")
I_BUF_HUMAN_WRENCH = SETTINGS.offset("buf_human_wrench")
I_BUF_RESULTS = SETTINGS.offset("buf_results")
I_BUF_OBS = SETTINGS.offset("buf_obs")
I_BUF_INTERACTION = SETTINGS.offset("buf_interaction")
I_BUF_INTERACTION_SQ = SETTINGS.offset("buf_interaction_sq")
I_BUF_INTERACTION_PEAK = SETTINGS.offset("buf_interaction_peak")
I_OBS_SIZE = SETTINGS.offset("obs_size")
I_HARDWARE = SETTINGS.offset("hardware")
I_FRICTION_FF = SETTINGS.offset("friction_ff")
IW = SETTINGS.width

REAL_SETTINGS = Layout(
    "rset",
    (
        ("dt", 1),  # MuJoCo timestep (s)
        ("max_joint_velocity", 1),  # rad/s above which a substep counts as diverged
        ("stiffness", 1),  # the person's impedance of the episode (exo_gym.human.HumanParams)
        ("damping", 1),
        ("wrist_stiffness", 1),
        ("wrist_damping", 1),
        ("max_force", 1),  # exo_gym.human.HumanConfig
        ("max_torque", 1),
        ("spastic_threshold", 1),  # the strapped wearer's stretch-velocity threshold (rad/s)
        ("drive_a", 1),  # the torque loop's step 1 − exp(−ω_c dt) (exo_gym.drives.Drives)
        ("backlash", 1),  # the dead band's half-width, rad (0: a rigid transmission)
        ("encoder_resolution", 1),  # rad per count (exo_gym.drives.Encoders)
        ("encoder_alpha", 1),  # the velocity filter's step 1 − exp(−2π f_v dt)
    ),
)
R_DT = REAL_SETTINGS.offset("dt")
R_MAXV = REAL_SETTINGS.offset("max_joint_velocity")
R_KH = REAL_SETTINGS.offset("stiffness")
R_BH = REAL_SETTINGS.offset("damping")
R_KW = REAL_SETTINGS.offset("wrist_stiffness")
R_BW = REAL_SETTINGS.offset("wrist_damping")
R_FMAX = REAL_SETTINGS.offset("max_force")
R_TMAX = REAL_SETTINGS.offset("max_torque")
R_SPASTIC = REAL_SETTINGS.offset("spastic_threshold")
R_DRIVE_A = REAL_SETTINGS.offset("drive_a")
R_BACKLASH = REAL_SETTINGS.offset("backlash")
R_ENC_RES = REAL_SETTINGS.offset("encoder_resolution")
R_ENC_ALPHA = REAL_SETTINGS.offset("encoder_alpha")
RW = REAL_SETTINGS.width

COUNTERS = Layout(
    "cnt",
    (
        ("nsub", 1),  # substeps since reset (in and out)
        ("saturated_substeps", 1),  # substeps of this step with a joint at its torque limit
        ("stop", 1),  # STOP_*
        ("status", 1),  # the kernel's status of a failed substep
        ("status_bits", 1),  # the kernel's warning bits of the step (ORed)
        ("has_q_r", 1),  # the baselines' CLIK reference exists (in and out)
        ("warn_before", 3),  # MuJoCo warning counts before and after a failed substep
        ("warn_after", 3),
        ("interaction_substeps", 1),  # substeps summed in the buffer's interaction_sq
    ),
)
CN_NSUB = COUNTERS.offset("nsub")
CN_SATSUB = COUNTERS.offset("saturated_substeps")
CN_STOP = COUNTERS.offset("stop")
CN_STATUS = COUNTERS.offset("status")
CN_STBITS = COUNTERS.offset("status_bits")
CN_HASQR = COUNTERS.offset("has_q_r")
CN_WB0 = COUNTERS.offset("warn_before")
CN_WA0 = COUNTERS.offset("warn_after")
CN_INTSUB = COUNTERS.offset("interaction_substeps")
CNW = COUNTERS.width

RESULTS = Layout(
    "res",
    (
        ("min_eig", 1),  # λ_min(L̂) of the VDC kernel's estimates after the step
        ("energy", 1),  # J: Σ over the step's substeps of |τᵀq̇| dt (the exo's mechanical energy, SubstepRecord)
    ),
)
RS_MINEIG = RESULTS.offset("min_eig")
RS_ENERGY = RESULTS.offset("energy")
RSW = RESULTS.width

# the person: v0's payload and handle wrench, or v1's strapped arm
WEARER_PAYLOAD, WEARER_STRAPPED = 0, 1
# low-level controller kinds
CTRL_NONE, CTRL_VDC, CTRL_PD, CTRL_CT = 0, 1, 2, 3
# stop codes (what ended the step early; 0: all substeps done)
STOP_OK, STOP_PRE_STATE, STOP_CONTROLLER, STOP_TORQUE, STOP_STATE2, STOP_WARNING, STOP_STATE1, STOP_BAD_ACTION = (
    0,
    1,
    2,
    3,
    4,
    5,
    6,
    7,
)


def buffer_layout(n: int, obs_size: int, n_couplings: int = 0) -> Layout:
    """The loop's output buffer for an n-joint arm: the substep record, the results and the base observation (and
    the strapped wearer's: every coupling's wrench of the last substep and its square summed over the step)."""
    return Layout(
        "buf",
        (
            ("action", n),  # the clipped action
            ("low_level_torque", n),  # the low-level controller's torque of the last substep
            ("bad_torque", n),  # a non-finite low-level torque that ended the step
            ("torque", n),  # the total (clipped) torque of the last substep
            ("saturated", n),  # 1.0: the joint's total torque was clipped in the last substep
            ("human_wrench", 6),  # the person's wrench of the last substep
            ("results", RSW),
            ("obs", obs_size),
            ("interaction", 6 * max(n_couplings, 1)),
            ("interaction_sq", 6 * max(n_couplings, 1)),
            ("interaction_peak", max(n_couplings, 1)),
        ),
    )
