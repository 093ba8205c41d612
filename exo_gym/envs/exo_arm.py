r"""ExoArm: a 7-DoF upper-limb exoskeleton (or any serial arm of hinge joints from an MJCF), worn by a simulated
person, tracking Cartesian pose trajectories (Hejrati & Mattila 2022's setting; docs/design.md).

| Id                  | Wearer (``wearer``)                               | Exo (``hardware``)                       |
|---------------------|---------------------------------------------------|------------------------------------------|
| ExoArm-v0           | ``"payload"``: arm as payload + handle wrench     | ``"ideal"``                              |
| ExoArm-v1           | ``"strapped"``: arm strapped in at 2 cuffs+handle | ``"ideal"``                              |
| ExoArm-v2           | ``"strapped"``                                    | ``"exoarm-v2"``: drives, encoders        |
| ExoArmResidual-v*   | as ExoArm-v*, with VDC at 1 kHz inside and the action a residual (``exo_arm_residual``)      |

ExoArm-v1 is the id the experiments run by default. Every id is registered with ``max_episode_steps=EPISODE_STEPS``
(1000: 10 s at 100 Hz); the env also truncates itself when the simulated time reaches ``episode_duration``, so other
durations, ``frame_skip`` or ``timestep`` only need ``gym.make(..., max_episode_steps=...)`` when an episode is longer
than 1000 steps. The wearer is any name of ``exo_gym.wearers.WEARERS`` (``"myoarm"``: MyoSuite's muscled arm, also
as ``human_options={"wearer": "myoarm"}``); the env never asks which kind it holds (``env.wearer``).

| Space / key        | What                                                                                      |
|--------------------|-------------------------------------------------------------------------------------------|
| action             | ``Box(-1, 1, (n,))``: torque ``a × torque_limit`` (× ``residual_scale`` on a low-level     |
|                    | controller's torque); clipped to [-1, 1], NaN raises; total clipped to the limits         |
| observation        | ``Box(-inf, inf, (2n + 25,))``, 39 for the 7-DoF exo (``env.obs_layout`` names the slices): |
|                    | q, q̇, target pos, quat [w x y z], twist [v ω], accel, e_p = p_d − p, e_o (paper eq. 38); |
|                    | + 6 per coupling with ``observe_interaction`` (sensor readings in the exo site's frame)   |
| reward             | ``reward_pos + reward_ori + reward_ctrl + reward_interaction`` (``exo_gym.reward``)        |
| info (every step)  | ``reward_<term>``, ``pos_error`` (m), ``ori_error`` (rad), ``is_success``, ``unstable``,  |
|                    | ``human_wrench``, ``torque``, ``low_level_torque``, ``action_torque``, ``time``,          |
|                    | ``saturated``, ``saturated_substeps``, ``energy``, ``human_at_cap``; terminal: ``failure``|
| info (v1 wearers)  | ``interaction_wrench``/``_rms``/``_peak`` per coupling, ``human_torque``; myoarm:         |
|                    | ``muscle_activation``, ``muscle_residual``; v2: ``drive_torque``                          |
| reset info         | ``human`` (the drawn person), ``task``, ``time``; v2: ``hardware``                        |

| Option                   | Default                 | Option                   | Default                         |
|--------------------------|-------------------------|--------------------------|---------------------------------|
| ``xml_file``             | bundled ``exo_arm.xml`` | ``human``                | ``"intent"`` (v0 also           |
| ``frame_skip``           | 10                      |                          | ``"passive"``, ``"none"``)      |
| ``timestep``             | 0.001 s                 | ``human_options``        | the wearer's options            |
| ``episode_duration``     | 10 s                    | ``task_options``         | ``exo_gym.task.TaskConfig``     |
| ``reset_noise_scale``    | 0.01                    | ``low_level_controller`` | None (``exo_gym.low_level``)    |
| ``pos_error_weight``     | 10                      | ``residual_scale``       | None: the action is the torque  |
| ``ori_error_weight``     | 1                       | ``compiled``             | None: ``EXO_GYM_COMPILED`` (on) |
| ``ctrl_cost_weight``     | 0.01                    | ``wearer``               | ``"payload"`` (ids: above)      |
| ``interaction_force_weight`` | 0                   | ``observe_interaction``  | False                           |
| ``success_pos_threshold``| 0.02 m                  | ``interaction_sensor``   | ``HandleWrenchSensor``'s        |
| ``success_ori_threshold``| 0.05 rad                | ``hardware``             | ``"ideal"``, ``"exoarm-v2"``    |
| ``max_joint_velocity``   | 100 rad/s               | ``hardware_options``     | ``drives.HardwareConfig``'s     |

``render_mode``, ``width``, ``height``, ``camera_id``, ``camera_name`` and ``default_camera_config`` are MujocoEnv's.

A diverging step (NaN, a joint faster than ``max_joint_velocity``, a BADQPOS/QVEL/QACC warning, a failing low-level
controller) ends ``terminated=True`` with ``info["failure"]``; ``step`` never raises for numerical reasons. With
``compiled`` a step runs in one numba function on MuJoCo's C API (``exo_gym.compiled``, ``compiled_path``) when the
controller, the wearer and the hardware have a twin there; else ``env.compiled_reason`` says why (``python_path``).
"""

from __future__ import annotations

import copy
from typing import Any

import mujoco
import numpy as np
from gymnasium import utils
from gymnasium.envs.mujoco import MujocoEnv
from gymnasium.error import ResetNeeded
from gymnasium.spaces import Box

from controllers.rotations import orientation_error, quat_from_mat
from controllers.trajectory import Sampler
from exo_gym.drives.hardware import hardware_config
from exo_gym.envs.compiled_path import CompiledPath
from exo_gym.envs.exo_hardware import make_exo_hardware
from exo_gym.envs.interaction import InteractionSensing
from exo_gym.envs.python_path import PythonPath, accepts_action_torque
from exo_gym.low_level import LowLevelController
from exo_gym.model import EXO_ARM_XML, EXO_JOINT_NAMES, ArmSpec, resolve_xml
from exo_gym.observation import ObservationLayout
from exo_gym.options import check_action_type, check_env_options, check_reset_options
from exo_gym.reward import REWARD_TERMS, reward_and_errors
from exo_gym.scene import SceneDecorations
from exo_gym.stepping import StepConfig, SubstepRecord
from exo_gym.task import PoseTrackingTask, TaskConfig
from exo_gym.wearers import Wearer, make_wearer

DEFAULT_CAMERA_CONFIG: dict[str, Any] = {
    "trackbodyid": -1,
    "distance": 2.0,
    "azimuth": -150.0,
    "elevation": -12.0,
    "lookat": np.array([0.2, 0.0, 1.1]),
}
EPISODE_STEPS = round(10.0 / (10 * 0.001))
"""Steps of an episode at the defaults (10 s, ``frame_skip=10``, ``timestep=0.001``): every id's max_episode_steps."""


class ExoArmEnv(SceneDecorations, InteractionSensing, PythonPath, CompiledPath, MujocoEnv, utils.EzPickle):
    """The exo worn by ``env.wearer`` (``exo_gym.wearers.Wearer``) tracking ``env.task``'s pose trajectory; see the
    module docstring for the versions, spaces, info keys and options. ``env.human`` is the drawn person."""

    metadata = {"render_modes": ["human", "rgb_array", "depth_array", "rgbd_tuple"]}
    _ENV_ID = "ExoArm-v0"  # for the model check's messages
    _RUNS_VDC = False  # whether the env runs the VDC controllers (the model check then includes their needs)

    def __init__(  # noqa: PLR0913  # the env's gym.make keyword options, as Gymnasium's MuJoCo envs take them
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
        args = [v for k, v in locals().items() if k not in ("self", "kwargs", "__class__")]
        utils.EzPickle.__init__(self, *args, **kwargs)
        default_camera_config = default_camera_config or DEFAULT_CAMERA_CONFIG
        hardware_cfg = hardware_config(hardware, hardware_options)
        options = dict(human_options or {})
        try:  # human_options["wearer"] names the wearer too (v1's {"wearer": "myoarm"})
            self.wearer: Wearer = make_wearer(options.pop("wearer", wearer), human, options)
        except TypeError as e:  # an unknown key, or a value of the wrong type inside the config checks
            raise ValueError(
                f"invalid or unknown human_options ({e}); see the wearer's config (exo_gym.human.HumanConfig, "
                "exo_gym.strapped.wearer.StrappedConfig) for the keys and their types"
            ) from e
        weights_given = {
            "pos_error_weight": pos_error_weight,
            "ori_error_weight": ori_error_weight,
            "ctrl_cost_weight": ctrl_cost_weight,
            "interaction_force_weight": interaction_force_weight,
        }
        check_env_options(
            frame_skip=frame_skip,
            timestep=timestep,
            episode_duration=episode_duration,
            others={
                "success_pos_threshold": (success_pos_threshold, True),
                "success_ori_threshold": (success_ori_threshold, True),
                "max_joint_velocity": (max_joint_velocity, True),
                "reset_noise_scale": (reset_noise_scale, False),
                **{k: (v, False) for k, v in weights_given.items()},
            },
            human=human,
            human_modes=self.wearer.human_modes,
            residual_scale=residual_scale,
            low_level_controller=low_level_controller,
            compiled=compiled,
            render_mode=kwargs.get("render_mode"),
        )
        self._ll_takes_action = low_level_controller is not None and accepts_action_torque(low_level_controller)
        self._init_compiled(compiled)
        try:
            TaskConfig(episode_duration=float(episode_duration), **(task_options or {}))  # checked before loading
        except TypeError as e:
            raise ValueError(f"invalid or unknown task_options ({e}); see exo_gym.task.TaskConfig") from e
        self._reset_noise_scale = float(reset_noise_scale)
        weights = {t.name: float(weights_given[t.weight_kwarg]) for t in REWARD_TERMS}
        self._episode_duration = float(episode_duration)
        self.low_level_controller = low_level_controller
        self.residual_scale = None if residual_scale is None else float(residual_scale)

        path = resolve_xml(xml_file)  # the wearer composes the env's model (_initialize_simulation)
        MujocoEnv.__init__(
            self, path, int(frame_skip), observation_space=None, default_camera_config=default_camera_config, **kwargs
        )
        self.model.opt.timestep = float(timestep)
        self.controller_model = self.wearer.exo_model(self.model, path, float(timestep))
        """The exo alone (v0: the env's model; v1: the exo without the person): the controllers' and the task's."""
        user = self._ENV_ID.replace("-v0", f"-{self.wearer.version}")
        self.arm = ArmSpec.from_model(  # every requirement of the model at once, in one error (docs/design.md §4)
            self.controller_model, source=path, controllers=self._RUNS_VDC, user=user, **self.wearer.arm_options()
        )
        n = self.arm.n
        task_kwargs = dict(task_options or {})
        if self.arm.joint_names != EXO_JOINT_NAMES[:n]:  # "in front of the shoulder": the exo arms (7- and 5-DoF)
            task_kwargs.setdefault("min_forward_x", None)
        task_config = TaskConfig(episode_duration=float(episode_duration), **task_kwargs)
        self.obs_layout = ObservationLayout(n)
        self.metadata = {**self.metadata, "render_fps": int(np.round(1.0 / self.dt))}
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
        self.exo_hardware = make_exo_hardware(hardware_cfg, n, float(timestep), self.torque_limits, self.model)
        """The drives and encoders between the command and the joints (``exo_gym.envs.exo_hardware``)."""
        sampler: Sampler | None = None  # the numpy tabulation: compiled=False never imports numba
        if self._compiled_requested:
            from controllers.fast.trajectory import sample_many_fast as sampler  # the same bits, compiled
        self.task = PoseTrackingTask(self.controller_model, self._site, task_config, spec=self.arm, sampler=sampler)
        self.wearer.attach(self)
        self._setup_interaction(observe_interaction, interaction_sensor)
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

    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """The wearer's model (Gymnasium's offscreen framebuffer rule: grown to the render size, never shrunk)."""
        model = self.wearer.compose(self.fullpath)
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        return model, mujoco.MjData(model)

    def _clear_episode_state(self) -> None:
        """Substep counter, divergence flag and the last substep's torques and wrench, as at an episode start."""
        self.record = SubstepRecord(self.config.n, n_couplings=len(self.wearer.measured_couplings))
        """What the last substeps did, written by both paths (``exo_gym.stepping.SubstepRecord``)."""

    # ------------------------------------------------------------------------------------------------
    @property
    def human(self) -> Any:
        """The drawn person (``Wearer.person``: v0 an ``exo_gym.human.Human``, v1 the strapped wearer itself)."""
        return self.wearer.person

    @property
    def n_joints(self) -> int:
        """The exo's joints n (actions, torques, the observation's joint blocks); v1's model has the person's too."""
        return self.wearer.n_exo(self.model)

    def _set_action_space(self) -> Box:
        self.action_space = Box(low=-1.0, high=1.0, shape=(self.n_joints,), dtype=np.float32)
        return self.action_space

    @property
    def time(self) -> float:
        """Simulated time since reset (s), substep count × timestep."""
        return self.record.nsub * self.config.dt  # config.dt is float(timestep), as model.opt.timestep

    def handle_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Current handle position and unit quaternion [w, x, y, z] (world)."""
        return self.data.site_xpos[self._site].copy(), quat_from_mat(self.data.site_xmat[self._site].reshape(3, 3))

    def handle_twist(self) -> np.ndarray:
        """Current handle twist [v; ω] (world frame, at the handle point)."""
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self._site, self._vel6, 0)
        return np.concatenate([self._vel6[3:], self._vel6[:3]])

    def _obs_from(self, pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
        tgt = self.task.target(self.time)
        q, qd = self.exo_hardware.joints(self.data)  # exact, or the encoders' last reading (v2)
        e_o = orientation_error(tgt.quat, quat)
        return np.concatenate([q, qd, tgt.pos, tgt.quat, tgt.twist, tgt.accel, tgt.pos - pos, e_o])

    def _get_base_obs(self) -> np.ndarray:
        return self._obs_from(*self.handle_pose())

    def _get_obs(self) -> np.ndarray:
        return self._finish_obs(self._get_base_obs())

    def _check_action(self, action: np.ndarray) -> np.ndarray:
        a, n = np.asarray(action, dtype=np.float64), self.config.n  # n: the exo's joints (n_joints)
        if a.shape != (n,):
            raise ValueError(f"action must have shape ({n},), got {a.shape}")
        return a

    def _finish_step(
        self, obs: np.ndarray | None, a: np.ndarray, stable: bool
    ) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """The step's return value from its base observation (None when unstable) and clipped action, on both
        paths."""
        rec = self.record
        if stable:
            assert obs is not None  # a stable step has its observation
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

    # MujocoEnv annotates its step narrower (np.float64 reward, dict[str, np.float64] info) than gymnasium.Env's
    # contract (SupportsFloat, dict[str, Any]), which this step keeps: a float reward, info of mixed values.
    def step(  # type: ignore[override]
        self, action: np.ndarray
    ) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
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
        reward, errors = reward_and_errors(
            obs, a, rec, self.obs_layout, c.reward_weights, (c.success_pos_threshold, c.success_ori_threshold)
        )
        return reward, self._step_info(errors, a)  # the reward's terms and errors, then the step's own keys

    def _step_info(self, info: dict[str, Any], a: np.ndarray) -> dict[str, Any]:
        """``info`` with the step's own keys, the hardware's and the wearer's added (every task's ``_reward``)."""
        c, rec, d = self.config, self.record, self.data
        info["human_wrench"], info["torque"] = rec.human_wrench.copy(), rec.torque.copy()
        info["low_level_torque"], info["action_torque"] = rec.low_level_torque.copy(), a * self._action_scale
        info["time"], info["saturated"] = rec.nsub * c.dt, rec.saturated.copy()
        info["saturated_substeps"], info["energy"] = rec.saturated_substeps, rec.energy
        info["human_at_cap"] = self.wearer.at_cap(d, rec)
        self.exo_hardware.info(info)
        self.wearer.info(info, d, rec)
        return info

    def reset_model(self) -> np.ndarray:
        rng = self.np_random
        self._clear_episode_state()
        self.exo_hardware.restore(self.model)  # every episode starts from the model's own joints
        if self.observe_interaction:  # the sensors' biases of the episode (drawn first; none without the option)
            for sensor in self.interaction_sensors:
                sensor.reset(rng)
        n_substeps = self.config.n_episode_substeps + 2
        qpos, qvel = self.wearer.reset(rng, self.task, self.data, self._reset_noise_scale, n_substeps)
        self.data.qfrc_applied[:] = 0.0
        self.set_state(qpos, qvel)  # mj_forward: kinematics current
        self.exo_hardware.reset(rng, self.model, self.data)  # v2: drawn last, so the other draws are v1's
        obs = self._get_obs()
        self._last_obs = obs
        return obs

    def _get_reset_info(self) -> dict[str, Any]:
        info = {"human": self.wearer.summary(), "task": self.task.summary(), "time": 0.0}
        self.exo_hardware.reset_info(info)
        return info

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        check_reset_options(options)
        obs, info = super().reset(seed=seed, options=options)
        self._episode_over = False
        if self.low_level_controller is not None:
            self.low_level_controller.reset()
        self._setup_compiled()
        return obs, info
