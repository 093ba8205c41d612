"""ExoArm-v0: a 7-DoF upper-limb exoskeleton, worn by a simulated person, tracking Cartesian pose trajectories."""

from __future__ import annotations

import copy
import inspect
import math
import os
from typing import Any

import mujoco
import numpy as np
from gymnasium import utils
from gymnasium.envs.mujoco import MujocoEnv
from gymnasium.error import ResetNeeded
from gymnasium.spaces import Box

from controllers.errors import NUMERICAL_ERRORS
from controllers.rotations import orientation_error, quat_from_mat
from exo_gym.drives import Drives, Encoders
from exo_gym.drives.hardware import hardware_config
from exo_gym.human import HUMAN_MODES, Human, HumanConfig
from exo_gym.low_level import LowLevelController
from exo_gym.model import EXO_ARM_XML, EXO_JOINT_NAMES, HANDLE_SITE, ArmSpec, resolve_xml
from exo_gym.observation import ObservationLayout
from exo_gym.options import check_action_type, check_env_options, check_reset_options
from exo_gym.reward import REWARD_TERMS, reward_and_errors
from exo_gym.scene import SceneDecorations
from exo_gym.sensors import HandleWrenchSensor
from exo_gym.stepping import BAD_WARNINGS, StepConfig, SubstepRecord, state_failure, warning_failure
from exo_gym.strapped.compose import compose_strapped, exo_spec_v1
from exo_gym.strapped.wearer import StrappedConfig, StrappedWearer
from exo_gym.task import PoseTrackingTask, TaskConfig

DEFAULT_CAMERA_CONFIG: dict[str, Any] = {
    "trackbodyid": -1,
    "distance": 2.0,
    "azimuth": -150.0,
    "elevation": -12.0,
    "lookat": np.array([0.2, 0.0, 1.1]),
}


WEARERS = ("payload", "strapped")
"""v0: the wearer's arm as payload on the exo links + a force at the handle; v1: strapped in (exo_gym.strapped)."""

CAP_FRACTION = 0.999
"""A person's torque, force or muscle activation counts as at their cap from this fraction of it on
(``info["human_at_cap"]``)."""
MUSCLE_RESIDUAL_CAP = 1e-3
"""N·m: a torque the muscled wearer's muscles cannot make (``muscle_residual``) above this puts them at their cap."""
STRAPPED_WEARERS = ("strapped", "myoarm")
"""v1's ``human_options["wearer"]``: the torque-driven arm (exo_gym.strapped, the default) or MyoSuite's muscled arm
(exo_gym.myoarm; needs the optional package myo-sim, and runs on the Python path)."""
MYOARM_PYTHON_PATH = (
    "the myoarm wearer (muscles, static optimisation each step) runs on the Python path; the compiled loop has no "
    "twin of it"
)


def _accepts_action_torque(controller: Any) -> bool:
    """Whether ``controller.torque`` takes the action torque as a second argument."""
    try:
        params = inspect.signature(controller.torque).parameters.values()
    except (TypeError, ValueError):
        return False
    positional = [p for p in params if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    return len(positional) >= 2 or any(p.kind == p.VAR_POSITIONAL for p in params)


class ExoArmEnv(SceneDecorations, MujocoEnv, utils.EzPickle):
    r"""
    ## Description
    An ABLE-like 7-DoF right-arm upper-limb exoskeleton (shoulder 3 DoF, elbow 1, wrist 3; joint axes z, z, z,
    z, x, z, y in each joint's own frame, as in Hejrati & Mattila 2022) is worn by a simulated person whose
    hand holds the handle at the end-effector. The exoskeleton must make the handle track a Cartesian pose
    trajectory (position and orientation, quintic moves between reachable waypoints in front of the shoulder)
    while the person's arm loads the links (payload drawn per episode from de Leva's tables) and the person
    pushes on the handle with an unknown intent wrench (impedance toward the motion they intend, with
    reaction lag or lead or an independent reach, plus 8–12 Hz tremor and 1–5 Hz noise). See
    ``exo_gym.human`` and ``exo_gym.task``. Physics runs at 1 kHz (``timestep``), the agent at
    1 / (``frame_skip`` × ``timestep``) (100 Hz by default).

    ## Action Space
    ``Box(-1, 1, (n,), float32)`` for an n-joint arm (n = 7 for the bundled exo, table below): normalised
    joint torques. The torque applied is ``a × torque_limit`` (with
    ``residual_scale`` set: ``a × residual_scale × torque_limit`` added to the low-level controller's torque),
    the total clipped to the torque limits. **Actions outside [-1, 1] are clipped** to [-1, 1] (the clipped
    action also enters the control cost); NaN or ±inf entries raise ``ValueError`` naming their indices.

    | Num | Action (normalised torque)        | Min | Max | Name (actuator and joint in the XML) | Limit (N·m) |
    |-----|-----------------------------------|-----|-----|--------------------------------------|-------------|
    | 0   | shoulder flexion/extension        | -1  | 1   | shoulder_flexion                     | 40          |
    | 1   | shoulder abduction/adduction      | -1  | 1   | shoulder_abduction                   | 40          |
    | 2   | humeral rotation                  | -1  | 1   | humeral_rotation                     | 15          |
    | 3   | elbow flexion                     | -1  | 1   | elbow_flexion                        | 20          |
    | 4   | forearm pronation/supination      | -1  | 1   | forearm_pronation                    | 5           |
    | 5   | wrist flexion/extension           | -1  | 1   | wrist_flexion                        | 5           |
    | 6   | wrist radial/ulnar deviation      | -1  | 1   | wrist_deviation                      | 5           |

    ## Observation Space
    ``Box(-inf, inf, (2n + 25,), float64)``, 39 for the bundled exo (table below);
    ``env.unwrapped.obs_layout`` (an ``exo_gym.ObservationLayout``) names the slices and ``split(obs)`` works on
    single and batched observations. All Cartesian quantities are of the ``handle`` site in the world frame.

    | Num   | Observation                                                      | Unit              |
    |-------|------------------------------------------------------------------|-------------------|
    | 0–6   | qpos: joint angles (joints in the order of the action table)     | rad               |
    | 7–13  | qvel: joint velocities                                           | rad/s             |
    | 14–16 | target_pos: desired handle position p_d                          | m                 |
    | 17–20 | target_quat: desired orientation, unit quaternion [w, x, y, z]   | –                 |
    | 21–26 | target_twist: desired [v; ω]                                     | m/s, rad/s        |
    | 27–32 | target_accel: desired [v̇; ω̇]                                    | m/s², rad/s²      |
    | 33–35 | pose_error e_p = p_d − p                                         | m                 |
    | 36–38 | pose_error e_o = η ε_d − η_d ε − ε_d × ε (paper eq. 38)          | – (‖e_o‖=sin θ/2) |

    ## Rewards
    ``reward = reward_pos + reward_ori + reward_ctrl + reward_interaction``:
    - *reward_pos* = −``pos_error_weight`` ‖e_p‖ (default weight 10, per metre),
    - *reward_ori* = −``ori_error_weight`` ‖e_o‖ (default weight 1),
    - *reward_ctrl* = −``ctrl_cost_weight`` ‖a‖² of the clipped normalised action (default 0.01),
    - *reward_interaction* = −``interaction_force_weight`` × the step's mean-square exo–person force in (10 N)²
      (default 0: off): v1 the mean over the substeps of Σ_c ‖f_c‖² over the couplings, v0 ‖f‖² of the person's
      force at the handle in the last substep (``exo_gym.reward.interaction_force_sq``).
    Each term is in ``info`` as ``reward_<term>``, computed on the state after the step.

    ## Info
    ``reward_pos``, ``reward_ori``, ``reward_ctrl``, ``reward_interaction``, ``pos_error`` (‖e_p‖, m),
    ``ori_error`` (rotation angle between desired and actual orientation, rad), ``is_success`` (both errors
    below the success thresholds), ``unstable``, ``human_wrench`` ([f; n] in the world frame about the handle
    point, N and N·m, of the last substep), ``torque`` (total joint torque applied in the last substep, N·m),
    ``low_level_torque``, ``action_torque``, ``time`` (s), ``saturated`` ((n,) bool: the joints whose total
    torque was clipped to its limit in the last substep), ``saturated_substeps`` (how many substeps of this step
    had a joint at its limit), and on a terminal step ``failure`` (the cause). ``reset`` returns
    ``info["human"]`` (a summary of the drawn person) and ``info["task"]``; the full draws are
    ``env.unwrapped.human.params`` and ``env.unwrapped.task.trajectory``.

    ## Starting State
    A joint configuration drawn uniformly in a comfortable sub-range of the limits (``exo_gym.task``) plus
    U(−``reset_noise_scale``, ``reset_noise_scale``) on qpos and qvel. The trajectory's first waypoint is the
    initial handle pose, so the initial pose error is zero.

    ## Episode End
    ### Termination
    When the simulation diverges (NaN/inf in qpos, qvel or qacc, a joint speed above ``max_joint_velocity``,
    or a MuJoCo BADQPOS/BADQVEL/BADQACC warning) or the low-level controller fails numerically (an exception
    such as FloatingPointError/OverflowError/LinAlgError, a non-finite torque, or its ``failure()`` reports a
    broken estimate): the step stops, ``terminated=True``, ``info["unstable"]=True``, ``info["failure"]``
    names the cause, and the last good (finite) observation is returned; call ``reset()``. ``step`` never
    raises for numerical reasons; only bad input (a wrong action shape, NaN actions) raises ``ValueError``.
    ### Truncation
    The env truncates itself (``truncated=True``) when the simulated time reaches ``episode_duration``
    (10 s: 1000 steps at the default 100 Hz, 10 000 at ``frame_skip=1``). That is the one source of the episode
    length: the ids are registered without ``max_episode_steps``, so changing ``frame_skip`` or ``timestep``
    needs nothing else.

    ## Other arms
    ``xml_file`` may be any fixed-base serial chain of hinge joints with one torque motor per joint (with a
    ctrlrange or forcerange), joint ranges and a ``handle`` site on the last link; ``ArmSpec.from_model`` checks
    all of it at once and lists every problem in one ``ValueError`` (``scripts/verify_model.py`` too). The
    wearer's arm loads the bodies ``human_upper_arm``/``human_forearm``/``human_hand`` if the model has them
    (or those named in ``human_options={"payload_bodies": {...}}``); with none, there is no payload and the
    handle wrench is still applied.

    ## Low-level controller
    ``low_level_controller`` (``exo_gym.low_level.LowLevelController``): an object with ``reset()`` and
    ``torque(observation) -> (n,) N·m``. At every physics substep the env builds the current observation,
    calls ``torque``, adds the action torque, clips the sum to the limits, writes ``data.ctrl`` and steps
    MuJoCo once; the human wrench is also recomputed every substep. ``reset()`` is called at the end of
    ``env.reset()``. With ``residual_scale`` the action is a residual: ``ExoArmEnv(low_level_controller=vdc,
    residual_scale=0.1)``.

    ## Compiled substep loop
    With ``compiled=True`` (the default; ``None`` reads the environment variable ``EXO_GYM_COMPILED``, ``0``
    meaning False) a whole ``step`` — every substep's low-level controller, torque clip, person's wrench,
    ``mj_step2``/``mj_step1`` and divergence checks, then the observation and the reward terms — runs in one
    numba function calling MuJoCo's C API (``exo_gym.compiled``), for no low-level controller and for the VDC
    controllers and baselines on the numba kernel. ``compiled=False`` is the Python reference path; both give the
    same numbers to round-off, and the same substep and message when an episode fails
    (``tests/test_compiled_loop.py``). Other low-level controllers (the numpy backend, custom objects) run on
    the Python path, and so does v1's muscled wearer (``human_options={"wearer": "myoarm"}``, exo_gym.myoarm: its
    static optimisation and MuJoCo's muscle model have no compiled twin); ``env.compiled_reason`` says why. If
    MuJoCo's C API cannot be reached (another mujoco version, bindings without raw pointers), the env warns once
    and runs the Python path.

    ## Arguments
    | Parameter               | Type       | Default                 | Description                                    |
    |-------------------------|------------|-------------------------|------------------------------------------------|
    | `xml_file`              | str        | bundled `exo_arm.xml`   | MJCF path (bare names: exo_gym/assets)         |
    | `frame_skip`            | int        | `10`                    | physics substeps per `step()` (≥ 1)            |
    | `timestep`              | float      | `0.001`                 | MuJoCo timestep (s, > 0)                       |
    | `default_camera_config` | dict       | `DEFAULT_CAMERA_CONFIG` | free-camera settings for rendering             |
    | `reset_noise_scale`     | float      | `0.01`                  | initial qpos/qvel noise half-width (≥ 0)       |
    | `pos_error_weight`      | float      | `10`                    | weight of _reward_pos_ (≥ 0)                   |
    | `ori_error_weight`      | float      | `1`                     | weight of _reward_ori_ (≥ 0)                   |
    | `ctrl_cost_weight`      | float      | `0.01`                  | weight of _reward_ctrl_ (≥ 0)                  |
    | `episode_duration`      | float      | `10`                    | simulated seconds per episode (> 0)            |
    | `human`                 | str        | `"intent"`              | `"intent"`, `"passive"` (payload) or `"none"`  |
    | `human_options`         | dict       | `None`                  | overrides of `exo_gym.human.HumanConfig`       |
    | `task_options`          | dict       | `None`                  | overrides of `exo_gym.task.TaskConfig`         |
    | `success_pos_threshold` | float      | `0.02`                  | m, for `is_success`                            |
    | `success_ori_threshold` | float      | `0.05`                  | rad, for `is_success`                          |
    | `max_joint_velocity`    | float      | `100`                   | rad/s above which a step counts as unstable    |
    | `low_level_controller`  | object     | `None`                  | see *Low-level controller*                     |
    | `residual_scale`        | float/None | `None`                  | None: action = torque; (0, 1]: residual scale  |
    | `compiled`              | bool/None  | `None`                  | see *Compiled substep loop*                    |
    | `interaction_force_weight` | float   | `0`                     | weight of _reward_interaction_ (≥ 0)           |
    | `render_mode`, `width`, `height`, `camera_id`, `camera_name` | | | as in Gymnasium's MujocoEnv   |

    ## Version History
    * v0: Initial release.
    """

    metadata = {"render_modes": ["human", "rgb_array", "depth_array", "rgbd_tuple"]}
    _ENV_ID = "ExoArm-v0"  # for the model check's messages
    _RUNS_VDC = False  # whether the env runs the VDC controllers (the model check then includes their needs)

    def __init__(
        self,
        xml_file: str = EXO_ARM_XML,
        frame_skip: int = 10,
        timestep: float = 0.001,
        default_camera_config: dict[str, Any] | None = None,
        reset_noise_scale: float = 0.01,
        pos_error_weight: float = 10.0,
        ori_error_weight: float = 1.0,
        ctrl_cost_weight: float = 0.01,
        episode_duration: float = 10.0,
        human: str = "intent",
        human_options: dict[str, Any] | None = None,
        task_options: dict[str, Any] | None = None,
        success_pos_threshold: float = 0.02,
        success_ori_threshold: float = 0.05,
        max_joint_velocity: float = 100.0,
        low_level_controller: LowLevelController | None = None,
        residual_scale: float | None = None,
        compiled: bool | None = None,
        wearer: str = "payload",
        observe_interaction: bool = False,
        interaction_sensor: dict[str, Any] | None = None,
        interaction_force_weight: float = 0.0,
        hardware: str = "ideal",
        hardware_options: dict[str, Any] | None = None,
        **kwargs: Any,
    ) -> None:
        if default_camera_config is None:
            default_camera_config = DEFAULT_CAMERA_CONFIG
        utils.EzPickle.__init__(
            self,
            xml_file,
            frame_skip,
            timestep,
            default_camera_config,
            reset_noise_scale,
            pos_error_weight,
            ori_error_weight,
            ctrl_cost_weight,
            episode_duration,
            human,
            human_options,
            task_options,
            success_pos_threshold,
            success_ori_threshold,
            max_joint_velocity,
            low_level_controller,
            residual_scale,
            compiled,
            wearer,
            observe_interaction,
            interaction_sensor,
            interaction_force_weight,
            hardware,
            hardware_options,
            **kwargs,
        )
        self.hardware = hardware_config(hardware, hardware_options)
        """The drives' and encoders' options (``exo_gym.drives``); None: the ideal exo (v0, v1)."""
        if wearer not in WEARERS:
            raise ValueError(f"wearer must be one of {WEARERS}, got {wearer!r}")
        self.wearer = wearer
        if wearer == "strapped" and human != "intent":
            raise ValueError(
                f"human must be 'intent' with the strapped wearer (ExoArm-v1), got {human!r}; a passive wearer: "
                "human_options={'intent': 'relaxed'}"
            )
        check_env_options(
            frame_skip=frame_skip,
            timestep=timestep,
            episode_duration=episode_duration,
            others={
                "success_pos_threshold": (success_pos_threshold, True),
                "success_ori_threshold": (success_ori_threshold, True),
                "max_joint_velocity": (max_joint_velocity, True),
                "reset_noise_scale": (reset_noise_scale, False),
                "pos_error_weight": (pos_error_weight, False),
                "ori_error_weight": (ori_error_weight, False),
                "ctrl_cost_weight": (ctrl_cost_weight, False),
                "interaction_force_weight": (interaction_force_weight, False),
            },
            human=human,
            human_modes=HUMAN_MODES if wearer == "payload" else ("intent",),
            residual_scale=residual_scale,
            low_level_controller=low_level_controller,
            compiled=compiled,
            render_mode=kwargs.get("render_mode"),
        )
        self._ll_takes_action = low_level_controller is not None and _accepts_action_torque(low_level_controller)
        if compiled is None:
            compiled = os.environ.get("EXO_GYM_COMPILED", "1").strip().lower() not in ("0", "false", "no", "off")
        self._compiled_requested = bool(compiled)
        self._stepper: Any = None
        self._stepper_for: Any = ()
        self.compiled_reason = "not reset yet" if compiled else "compiled=False"
        self._step_min_eig: float | None = None
        self.wearer_model = None
        """v1: ``"strapped"`` (the torque-driven arm) or ``"myoarm"`` (``human_options["wearer"]``); v0: None."""
        if wearer == "strapped":
            human_options = dict(human_options or {})
            self.wearer_model = human_options.pop("wearer", "strapped")
            if self.wearer_model not in STRAPPED_WEARERS:
                raise ValueError(
                    f"human option wearer must be one of {STRAPPED_WEARERS} in the v1 envs, got {self.wearer_model!r}"
                )
        try:
            if self.wearer_model == "myoarm":
                from exo_gym.myoarm.wearer import myoarm_config

                human_config: Any = myoarm_config(human_options)
            elif wearer == "strapped":
                human_config = StrappedConfig.from_options(human_options)
            else:
                human_config = HumanConfig(**(human_options or {}))
            TaskConfig(episode_duration=float(episode_duration), **(task_options or {}))  # checked before loading
        except TypeError as e:  # an unknown key, or a value of the wrong type inside the config checks
            raise ValueError(
                f"invalid or unknown human_options/task_options ({e}); see exo_gym.human.HumanConfig and "
                "exo_gym.task.TaskConfig for the keys and their types"
            ) from e

        self._reset_noise_scale = float(reset_noise_scale)
        given_weights = {
            "pos_error_weight": pos_error_weight,
            "ori_error_weight": ori_error_weight,
            "ctrl_cost_weight": ctrl_cost_weight,
            "interaction_force_weight": interaction_force_weight,
        }
        weights = {t.name: float(given_weights[t.weight_kwarg]) for t in REWARD_TERMS}
        self._episode_duration = float(episode_duration)
        self.low_level_controller = low_level_controller
        self.residual_scale = None if residual_scale is None else float(residual_scale)

        path = resolve_xml(xml_file)
        # the strapped wearer: the exo composed with the person's arm (exo_gym.strapped), adopted by
        # _initialize_simulation; the controllers and the task see the exo alone (controller_model)
        self._myo_chain = None
        if self.wearer_model == "myoarm":
            from exo_gym.myoarm.compose import compose_myoarm

            self._strapped, self._myo_chain = compose_myoarm(path)
        else:
            self._strapped = compose_strapped(path) if wearer == "strapped" else None
        MujocoEnv.__init__(
            self,
            path,
            int(frame_skip),
            observation_space=None,  # sized from the arm below
            default_camera_config=default_camera_config,
            **kwargs,
        )
        self.model.opt.timestep = float(timestep)
        # every requirement of the model at once, in one error (docs/design.md §4)
        if self._strapped is not None:  # the exo alone, checked as v0's model is
            self.controller_model = exo_spec_v1(path)[0].compile()
            self.controller_model.opt.timestep = float(timestep)
            self.arm = ArmSpec.from_model(
                self.controller_model, source=path, controllers=self._RUNS_VDC, user=self._ENV_ID.replace("-v0", "-v1")
            )
        else:
            self.arm = ArmSpec.from_model(
                self.model,
                payload_bodies=human_config.payload_bodies,
                source=path,
                controllers=self._RUNS_VDC,
                user=self._ENV_ID,
            )
            self.controller_model = self.model
        """The exo alone (v0: the env's model; v1: the exo without the person): the controllers' and the task's."""
        n = self.arm.n
        task_kwargs = dict(task_options or {})
        if self.arm.joint_names != EXO_JOINT_NAMES[:n]:  # "in front of the shoulder": the exo arms (7- and 5-DoF)
            task_kwargs.setdefault("min_forward_x", None)
        task_config = TaskConfig(episode_duration=float(episode_duration), **task_kwargs)
        self.obs_layout = ObservationLayout(n)
        self.observation_space = Box(low=-np.inf, high=np.inf, shape=(self.obs_layout.size,), dtype=np.float64)
        self.metadata = {
            "render_modes": ["human", "rgb_array", "depth_array", "rgbd_tuple"],
            "render_fps": int(np.round(1.0 / self.dt)),
        }
        self.observation_structure = self.obs_layout.structure()
        if not isinstance(observe_interaction, bool | np.bool_):
            raise ValueError(f"observe_interaction must be True or False, got {observe_interaction!r}")
        self.observe_interaction = bool(observe_interaction)
        names = self._strapped.index.couplings if self._strapped is not None else (HANDLE_SITE,)
        self.coupling_names: tuple[str, ...] = tuple(names)
        """The couplings of the wearer: v1 the upper-arm cuff, the forearm cuff and the handle; v0 the handle."""
        try:
            self.interaction_sensors = [HandleWrenchSensor(**(interaction_sensor or {})) for _ in names]
        except TypeError as e:
            raise ValueError(f"interaction_sensor takes HandleWrenchSensor's options: {e}") from e
        if self.observe_interaction:
            size = self.obs_layout.size + 6 * len(names)
            self.observation_space = Box(low=-np.inf, high=np.inf, shape=(size,), dtype=np.float64)
            self.observation_structure = {**self.observation_structure, "interaction": 6 * len(names)}
        self.torque_limits = self.arm.torque_limits
        self._action_scale = self.torque_limits * (1.0 if self.residual_scale is None else self.residual_scale)
        self._site = self.arm.site_id
        self.config = StepConfig(
            n=n,
            site=self.arm.site_id,
            site_body=self.arm.site_body_id,
            frame_skip=int(frame_skip),
            dt=float(timestep),
            max_joint_velocity=float(max_joint_velocity),
            n_episode_substeps=int(round(self._episode_duration / float(timestep))),
            reward_weights=weights,
            success_pos_threshold=float(success_pos_threshold),
            success_ori_threshold=float(success_ori_threshold),
        )
        """The frozen step configuration both paths read (``exo_gym.stepping``)."""
        self.drives = None if self.hardware is None else Drives(n, float(timestep), self.torque_limits)
        if self.drives is not None:
            self.drives.capture(self.model)
        self.encoders = None if self.hardware is None else Encoders(n, float(timestep))
        """v2: the drives between the command and the joints, the encoders the controllers read (None: ideal)."""

        sampler = None  # the numpy tabulation: compiled=False never imports numba
        if self._compiled_requested:
            from controllers.fast.trajectory import sample_many_fast as sampler  # the same bits, compiled
        task_site = self.controller_model.site(HANDLE_SITE).id if self._strapped is not None else self._site
        self.coupling_sites = (
            tuple(int(x) for x in self._strapped.index.exo_sites) if self._strapped is not None else (self._site,)
        )
        self.task = PoseTrackingTask(self.controller_model, task_site, task_config, spec=self.arm, sampler=sampler)
        if self._myo_chain is not None:
            from exo_gym.myoarm.wearer import MyoArmWearer

            self.human: Any = MyoArmWearer(self._strapped, self._myo_chain, human_config)
            self.human.plan_every = int(frame_skip)
            self._handle_coupling = list(self._strapped.index.couplings).index(HANDLE_SITE)
        elif self._strapped is not None:
            self.human = StrappedWearer(self._strapped, human_config)
            self._handle_coupling = list(self._strapped.index.couplings).index(HANDLE_SITE)
        else:
            self.human = Human(self.model, human, human_config, spec=self.arm, sampler=sampler)

        self._vel6 = np.zeros(6)
        self._zero_n = np.zeros(n)
        self._last_obs = np.zeros(self.obs_layout.size)
        self._clear_episode_state()

    def __deepcopy__(self, memo: dict) -> ExoArmEnv:
        """A true copy of the env in the middle of its episode: the MuJoCo state, the task and the person drawn, the
        controller's adaptation state and the random generator are copied, so the copy and the original step on
        identically. The copy gets its own renderer (no window open) and compiled stepper (rebuilt on its memory
        at its first step). ``pickle`` (EzPickle) instead rebuilds a fresh env from the constructor arguments."""
        cls = type(self)
        new = cls.__new__(cls)
        memo[id(self)] = new
        for key, value in vars(self).items():
            if key != "mujoco_renderer":
                setattr(new, key, copy.deepcopy(value, memo))
        renderer = getattr(self, "mujoco_renderer", None)
        if renderer is not None:
            r = copy.copy(renderer)
            r.model, r.data, r._viewers, r.viewer = new.model, new.data, {}, None
            r.default_cam_config = copy.deepcopy(renderer.default_cam_config)
            new.mujoco_renderer = r
        return new

    def _clear_episode_state(self) -> None:
        """Substep counter, divergence flag and the last substep's torques and wrench, as at an episode start."""
        nc = len(self._strapped.index.couplings) if getattr(self, "_strapped", None) is not None else 0
        self.record = SubstepRecord(self.config.n, n_couplings=nc)
        """What the last substeps did, written by both paths (``exo_gym.stepping.SubstepRecord``)."""

    # ------------------------------------------------------------------------------------------------
    @property
    def n_joints(self) -> int:
        """The exo's joints n (actions, torques, the observation's joint blocks); v1's model has the person's too."""
        strapped = getattr(self, "_strapped", None)
        return self.model.nu if strapped is None else strapped.index.n_exo

    def _set_action_space(self) -> Box:
        self.action_space = Box(low=-1.0, high=1.0, shape=(self.n_joints,), dtype=np.float32)
        return self.action_space

    @property
    def time(self) -> float:
        """Simulated time since reset (s), substep count × timestep."""
        return self.record.nsub * self.model.opt.timestep

    @property
    def human_wrench(self) -> np.ndarray:
        """The person's wrench [f; n] applied at the handle in the last substep (world frame, about the handle point,
        N and N·m; zero after a reset and when the person does not push); a copy, as ``info["human_wrench"]``."""
        return np.array(self.record.human_wrench, dtype=float)

    def handle_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Current handle position and unit quaternion [w, x, y, z] (world)."""
        return self.data.site_xpos[self._site].copy(), quat_from_mat(self.data.site_xmat[self._site].reshape(3, 3))

    def handle_twist(self) -> np.ndarray:
        """Current handle twist [v; ω] (world frame, at the handle point)."""
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self._site, self._vel6, 0)
        return np.concatenate([self._vel6[3:], self._vel6[:3]])

    def _joints(self) -> tuple[np.ndarray, np.ndarray]:
        """The exo's joint angles and velocities as the controllers read them: exact (ideal), or the encoders'
        last reading (v2: quantised angles, filtered velocity)."""
        n = self.config.n
        if self.encoders is not None:
            return self.encoders.q, self.encoders.qd
        return self.data.qpos[:n], self.data.qvel[:n]

    def _obs_from(self, pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
        tgt = self.task.target(self.time)
        q, qd = self._joints()
        return np.concatenate(
            [
                q,
                qd,
                tgt.pos,
                tgt.quat,
                tgt.twist,
                tgt.accel,
                tgt.pos - pos,
                orientation_error(tgt.quat, quat),
            ]
        )

    def _get_base_obs(self) -> np.ndarray:
        return self._obs_from(*self.handle_pose())

    def _get_obs(self) -> np.ndarray:
        return self._finish_obs(self._get_base_obs())

    def _warning_counts(self) -> tuple[int, int, int]:
        w = self.data.warning
        return w[BAD_WARNINGS[0]].number, w[BAD_WARNINGS[1]].number, w[BAD_WARNINGS[2]].number

    def _low_level_torque(self, pos: np.ndarray, quat: np.ndarray, action_torque: np.ndarray) -> np.ndarray | None:
        """The low-level controller's torque for the current state, or None after recording why it failed."""
        ctl = self.low_level_controller
        obs = self._obs_from(pos, quat)
        try:
            ll = ctl.torque(obs, action_torque) if self._ll_takes_action else ctl.torque(obs)
            ll = np.asarray(ll, dtype=np.float64)
        except NUMERICAL_ERRORS as exc:  # the controller itself diverged
            self.record.failure = f"low-level controller: {type(exc).__name__}: {exc}"
            return None
        if ll.shape != (self.n_joints,):
            raise ValueError(f"low_level_controller.torque must return shape ({self.n_joints},), got {ll.shape}")
        failure = getattr(ctl, "failure", None)
        broken = failure() if callable(failure) else None
        if broken:
            self.record.failure = f"low-level controller: {broken}"
            return None
        bad = np.flatnonzero(~np.isfinite(ll))
        if bad.size:
            self.record.failure = (
                f"low-level controller returned a non-finite torque at joints {(bad + 1).tolist()}: {ll[bad].tolist()}"
            )
            return None
        return ll

    def _substep(self, action_torque: np.ndarray) -> bool:
        """One physics step. Kinematics of the current state are up to date on entry and on exit."""
        m, d, rec = self.model, self.data, self.record
        if not math.isfinite(float(d.qpos.sum()) + float(d.qvel.sum())):
            rec.failure = rec.failure or state_failure(d, self.config.max_joint_velocity)
            return False
        pos, quat = self.handle_pose()
        n = self.config.n
        if self.encoders is not None:  # one reading per control period, before the controller runs
            self.encoders.read(d.qpos[:n])
        if self.low_level_controller is not None:
            ll = self._low_level_torque(pos, quat, action_torque)
            if ll is None:
                return False
        else:
            ll = self._zero_n
        wanted = ll + action_torque
        total = np.clip(wanted, -self.torque_limits, self.torque_limits)
        rec.saturated = total != wanted
        rec.saturated_substeps += bool(rec.saturated.any())
        d.qfrc_applied[:] = 0.0
        if self.drives is not None:  # v2: the command goes through the drives; what they apply acts on the joints
            applied = self.drives.step(total, d.qpos[:n], d.qvel[:n], m)
            d.ctrl[:n] = 0.0
            d.qfrc_applied[:n] = applied
        else:
            applied = total
            d.ctrl[:n] = total
        rec.energy += abs(float(applied @ d.qvel[:n])) * self.config.dt
        if self._strapped is not None:
            wrench = self._apply_strapped(rec)
        else:
            wrench = self.human.wrench(self.time, pos, quat, self.handle_twist())
            if self.human.mode == "intent":
                mujoco.mj_applyFT(m, d, wrench[:3], wrench[3:], pos, self.config.site_body, d.qfrc_applied)
        rec.low_level_torque, rec.torque, rec.human_wrench = ll, total, wrench
        warnings_before = self._warning_counts()
        mujoco.mj_step2(m, d)
        rec.nsub += 1
        if failure := state_failure(d, self.config.max_joint_velocity):
            rec.failure = failure
            return False
        mujoco.mj_step1(m, d)
        after = self._warning_counts()
        if after != warnings_before:
            rec.failure = warning_failure(warnings_before, after)
            return False
        if failure := state_failure(d, self.config.max_joint_velocity):
            rec.failure = failure
            return False
        return True

    def _apply_strapped(self, rec: SubstepRecord) -> np.ndarray:
        """The strapped wearer's part of a substep: their motor torques into their actuators, the couplings into
        ``qfrc_applied``; records the couplings' wrenches (and their squares, for the step's RMS); returns the
        handle coupling's wrench (``human_wrench``)."""
        d, w = self.data, self.human
        idx = w.index
        if self._myo_chain is not None:
            w.drive(rec.nsub, d)  # the muscles' excitations (a static optimisation every agent step)
        else:
            d.ctrl[idx.human_actuators] = w.active_torque(rec.nsub, d.qpos[idx.human_qpos], d.qvel[idx.human_dof])
        wrenches = w.couple(d)
        rec.interaction = wrenches
        rec.interaction_sq = rec.interaction_sq + wrenches * wrenches
        rec.interaction_peak = np.maximum(rec.interaction_peak, np.sqrt(np.sum(wrenches[:, :3] ** 2, axis=1)))
        rec.interaction_substeps += 1
        return wrenches[self._handle_coupling].copy()

    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """Gymnasium's model loading, or the composed model of the strapped wearer."""
        if getattr(self, "_strapped", None) is None:
            return super()._initialize_simulation()
        model = self._strapped.model
        model.vis.global_.offwidth = self.width
        model.vis.global_.offheight = self.height
        return model, mujoco.MjData(model)

    @property
    def compiled(self) -> bool:
        """Whether ``step`` runs the compiled substep loop (see *Compiled substep loop*)."""
        return self._stepper is not None

    def _setup_compiled(self) -> None:
        """(Re)build the compiled stepper when the low-level controller changed, and bind this episode's tables."""
        if not self._compiled_requested:
            return
        if self.drives is not None:
            self.compiled_reason = "the v2 drives and encoders run on the Python path (no compiled twin yet)"
            return
        if self._myo_chain is not None:
            self.compiled_reason = MYOARM_PYTHON_PATH
            return
        key = (self.low_level_controller, getattr(self.low_level_controller, "controller", None), self.data)
        if self._stepper_for != key:
            self._stepper_for, self._stepper = key, None
            from exo_gym.compiled.self_test import compiled_path_problem

            problem = compiled_path_problem()
            if problem is not None:
                from exo_gym.compiled.fast_path import notice_once

                notice_once(problem)
                self.compiled_reason = problem
                return
            from exo_gym.compiled.fast_path import CompiledStepper, controller_kind

            kind, kernel, why = controller_kind(self.low_level_controller)
            if kind < 0:
                self.compiled_reason = why
                return
            nc = len(self._strapped.index.couplings) if self._strapped is not None else 0
            self._stepper = CompiledStepper(
                self.model, self.data, self.config, self.obs_layout, self.low_level_controller, kind, kernel, nc
            )
            self.compiled_reason = ""
        if self._stepper is not None:
            self._stepper.bind(self.task.table, self.human)

    def _finish_obs(self, obs: np.ndarray) -> np.ndarray:
        """The observation of the env from the (2n + 25) base observation (subclasses append to it): with
        ``observe_interaction`` the force/torque readings of every coupling (``interaction_sensors``: the wrench the
        person applies on the exo at the coupling, in the exo site's frame, with the sensor's bias and noise)."""
        if not self.observe_interaction:
            return obs
        readings = [
            sensor.measure(w, self.data.site_xmat[site].reshape(3, 3))
            for sensor, w, site in zip(self.interaction_sensors, self._interaction(), self.coupling_sites, strict=True)
        ]
        return np.concatenate([obs, *readings])

    def _interaction(self) -> np.ndarray:
        """(couplings, 6): the wrench of every coupling on the exo in the last substep (v0: the handle wrench)."""
        if self._strapped is not None:
            return self.record.interaction
        return self.record.human_wrench[None, :]

    @property
    def interaction_wrench(self) -> dict[str, np.ndarray]:
        """Coupling name → the wrench [f; n] the person applied on the exo there in the last substep (world frame,
        moment about the exo's coupling site; copies, as ``info["interaction_wrench"]``)."""
        return {c: w.copy() for c, w in zip(self.coupling_names, self._interaction(), strict=True)}

    def _check_action(self, action: np.ndarray) -> np.ndarray:
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (self.n_joints,):
            raise ValueError(f"action must have shape ({self.n_joints},), got {a.shape}")
        return a

    def _finish_step(self, obs: np.ndarray, a: np.ndarray, stable: bool) -> tuple:
        """The step's return value from its base observation (or None) and clipped action, on both paths."""
        rec = self.record
        if stable:
            obs = self._finish_obs(obs)
            self._last_obs = obs
        else:
            rec.diverged = True
            obs = self._last_obs.copy()
        reward, info = self._reward(obs, a)
        info["unstable"] = not stable
        if not stable:
            info["failure"] = rec.failure or "the episode already ended unstable; call reset()"
        truncated = stable and rec.nsub >= self.config.n_episode_substeps
        if self.render_mode == "human":
            self.render()
        return obs, reward, not stable, truncated, info

    def _compiled_step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]] | None:
        a = self._check_action(action)
        if not a.flags.c_contiguous:
            a = np.ascontiguousarray(a)
        self._step_min_eig = None
        got = self._stepper.step(a, self.torque_limits, self._action_scale, self.data, self.record)
        if got is None:
            return None
        obs, a = got
        if obs is not None:
            self._step_min_eig = self._stepper.min_eig
        return self._finish_step(obs, a, obs is not None)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        out = self._step(action)
        self._episode_over = bool(out[2] or out[3])
        return out

    def _check_order(self) -> None:
        """Gymnasium's step contract (``OrderEnforcing``, ``PassiveEnvChecker``): ``reset()`` before the first
        ``step()``, and again after an episode ended (terminated or truncated): ``gymnasium.error.ResetNeeded``."""
        over = getattr(self, "_episode_over", None)
        if over is None:
            raise ResetNeeded("cannot call step() before reset(): call env.reset(seed=...) first")
        if over:
            why = self.record.failure if self.record.diverged else f"truncated at t = {self.time:g} s"
            raise ResetNeeded(f"step() after the episode ended ({why}); call env.reset() to start another")

    def _step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self._check_order()
        check_action_type(action)
        if self._stepper is None and self._compiled_requested and self.compiled_reason == "":
            self._stepper_for = ()  # a deep copy of the env: its own stepper, on its own memory
            self._setup_compiled()
        if self._stepper is not None and not self.record.diverged:
            out = self._compiled_step(action)
            if out is not None:
                return out
        self._step_min_eig = None
        a = self._check_action(action)
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise ValueError(f"action has non-finite entries at indices {bad.tolist()}: {a[bad].tolist()}")
        a = np.clip(a, -1.0, 1.0)
        stable = not self.record.diverged
        self.record.start_step()
        if stable:
            action_torque = a * self._action_scale
            for _ in range(self.frame_skip):
                stable = self._substep(action_torque)
                if not stable:
                    break
        return self._finish_step(self._get_base_obs() if stable else None, a, stable)

    def _reward(self, obs: np.ndarray, a: np.ndarray) -> tuple[float, dict[str, Any]]:
        """The reward (``exo_gym.reward``: every term declared once) and the step's ``info``."""
        c, rec = self.config, self.record
        reward, info = reward_and_errors(
            obs, a, rec, self.obs_layout, c.reward_weights, (c.success_pos_threshold, c.success_ori_threshold)
        )
        info.update(
            {
                "human_wrench": rec.human_wrench.copy(),
                "torque": rec.torque.copy(),
                "low_level_torque": rec.low_level_torque.copy(),
                "action_torque": a * self._action_scale,
                "time": self.time,
                "saturated": rec.saturated.copy(),
                "saturated_substeps": rec.saturated_substeps,
                "energy": rec.energy,
                "human_at_cap": self._human_at_cap(),
            }
        )
        if self.drives is not None:  # v2: what the drives applied on the joints (info["torque"] is the command)
            info["drive_torque"] = self.drives.output.copy()
        if self._strapped is not None:
            names = self._strapped.index.couplings
            rms = np.sqrt(rec.interaction_sq / max(rec.interaction_substeps, 1))
            info["interaction_wrench"] = {c: rec.interaction[i].copy() for i, c in enumerate(names)}
            info["interaction_rms"] = {c: rms[i] for i, c in enumerate(names)}
            info["interaction_peak"] = {c: float(rec.interaction_peak[i]) for i, c in enumerate(names)}
            if self._myo_chain is not None:
                info["human_torque"] = self.human.coordinate_torque(self.data)
                info["muscle_activation"] = self.human.activation(self.data)
                info["muscle_residual"] = self.human.last.residual.copy()
            else:
                info["human_torque"] = self.data.qfrc_actuator[self._strapped.index.human_dof].copy()
        return reward, info

    def _human_at_cap(self) -> bool:
        """Whether the person acts at their cap in the step's last substep: a strapped wearer's joint torque at their
        strength (``MotorParams.strength``, the actuators' range), the payload wearer's handle force or moment at
        ``HumanConfig.max_force`` / ``max_torque``, the muscled wearer's muscles at full activation or short of the
        torque they are asked for (``MUSCLE_RESIDUAL_CAP``) (the metrics' ``human_at_cap``, a fraction of steps)."""
        if self._myo_chain is not None:
            act = self.human.activation(self.data)
            short = float(np.max(np.abs(self.human.last.residual), initial=0.0))
            return bool(np.any(act >= CAP_FRACTION) or short > MUSCLE_RESIDUAL_CAP)
        if self._strapped is not None:
            tau = self.data.qfrc_actuator[self._strapped.index.human_dof]
            return bool(np.any(np.abs(tau) >= CAP_FRACTION * self.human.motor.strength))
        if getattr(self.human, "mode", None) != "intent":
            return False
        w, cfg = self.record.human_wrench, self.human.config
        return bool(
            np.linalg.norm(w[:3]) >= CAP_FRACTION * cfg.max_force
            or np.linalg.norm(w[3:]) >= CAP_FRACTION * cfg.max_torque
        )

    def reset_model(self) -> np.ndarray:
        rng = self.np_random
        self._clear_episode_state()
        if self.drives is not None:  # every episode starts from the model's own joints (the drives' are set last)
            self.drives.restore(self.model)
        if self.observe_interaction:  # the sensors' biases of the episode (drawn first; none without the option)
            for sensor in self.interaction_sensors:
                sensor.reset(rng)
        s = self._reset_noise_scale
        if self._strapped is not None:
            return self._reset_strapped(rng, s)
        lo, hi = self.model.jnt_range.T
        qpos = np.clip(self.task.sample_qpos(rng) + rng.uniform(-s, s, size=self.model.nq), lo, hi)
        qvel = rng.uniform(-s, s, size=self.model.nv)
        self.task.reset(rng, qpos)
        self.human.reset(rng, self.task, qpos, n_substeps=self.config.n_episode_substeps + 2)
        self.data.qfrc_applied[:] = 0.0
        self.set_state(qpos, qvel)  # mj_forward: kinematics current
        self._reset_hardware(rng)
        obs = self._get_obs()
        self._last_obs = obs
        return obs

    def _reset_strapped(self, rng: np.random.Generator, s: float) -> np.ndarray:
        """The v1 reset: the exo's start as in v0 (its n joints), the task, then the person strapped in there."""
        n = self.config.n
        lo, hi = self.controller_model.jnt_range.T
        q_exo = np.clip(self.task.sample_qpos(rng) + rng.uniform(-s, s, size=n), lo, hi)
        qd_exo = rng.uniform(-s, s, size=n)
        self.task.reset(rng, q_exo)
        self.human.reset(rng, self.task, q_exo, self.data, self.config.n_episode_substeps + 2)
        qpos, qvel = self.data.qpos.copy(), np.zeros(self.model.nv)  # the person at rest in their start pose
        qvel[:n] = qd_exo
        self.data.qfrc_applied[:] = 0.0
        self.set_state(qpos, qvel)
        self._reset_hardware(rng)
        obs = self._get_obs()
        self._last_obs = obs
        return obs

    def _reset_hardware(self, rng: np.random.Generator) -> None:
        """v2: this episode's drives and encoders (drawn last, so the rest of the episode's draws are v1's)."""
        if self.hardware is None:
            return
        self.hardware_params = self.hardware.draw(rng, self.config.n)
        hp = self.hardware_params
        self.drives.reset(hp, self.model, self.data)
        self.encoders.reset(
            hp.encoder_bits, hp.velocity_filter_hz, hp.encoder_noise_counts, self.data.qpos[: self.config.n], rng
        )
        if self.drives.backlash:
            mujoco.mj_forward(self.model, self.data)

    def _get_reset_info(self) -> dict[str, Any]:
        human = self.human.summary() if self._strapped is not None else self.human.params.summary()
        info = {"human": human, "task": self.task.summary(), "time": 0.0}
        if self.hardware is not None:
            info["hardware"] = self.hardware_params.summary()
        return info

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        check_reset_options(options)
        obs, info = super().reset(seed=seed, options=options)
        self._episode_over = False
        if self.low_level_controller is not None:
            self.low_level_controller.reset()
        self._setup_compiled()
        return obs, info
