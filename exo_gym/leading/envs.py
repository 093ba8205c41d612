"""The wearer-leads tasks as envs (``ExoArmLeadingEnv``; ids in ``exo_gym.leading``): the person of
``exo_gym.leading.wearer`` moves on their own and the exo, which sees only its joints and the couplings' force/torque
readings (``exo_gym.leading.observation``), must follow them unfelt (``task="transparency"``) or carry part of their
effort (``task="assistance"``), each scored against the same person's free arm (``exo_gym.leading.rewards``).

| Id                        | task          | exo (``hardware``)                         |
|---------------------------|---------------|--------------------------------------------|
| ExoArmTransparency-v1     | transparency  | ``"ideal"``                                |
| ExoArmTransparency-v2     | transparency  | ``"exoarm-v2"``: drives, encoders          |
| ExoArmAssistance-v1       | assistance    | ``"ideal"``                                |
| ExoArmAssistance-v2       | assistance    | ``"exoarm-v2"``                            |

Spaces: action ``Box(-1, 1, (n,))``, the torque a × torque_limit (with ``controller``: a residual, a × residual_scale ×
torque_limit added to the controller's torque); observation ``Box(-inf, inf, (2n + 6·nc,))`` (32 for the bundled
exo), ``LeadingObservation``. Options (beyond ExoArmEnv's; ``wearer`` is ``"leading"``, ``observe_interaction`` is
the layout itself): ``task``; ``controller`` (a name of ``controllers.leading.LEADING_CONTROLLERS``, run at every
physics substep as the low-level controller) and ``controller_options``; ``residual_scale`` (default 0.1 with a
controller); ``assistance_level`` (0.5), ``force_bound`` (10 N), ``deviation_bound`` (0.02 m); the weights
``interaction_weight``, ``deviation_weight``, ``effort_weight`` (1 each); ``episode_duration`` (10 s).

``info`` every step: ``reward_<term>`` of the task's terms, ``leading`` (the step's quantities, ``LeadingWearer.
step_quantities``), ExoArmEnv's step keys (``torque``, ``low_level_torque``, ``interaction_rms``, ``human_torque``,
…); at the episode's last step ``episode_metrics`` (``episode_metrics()``: every metric also against the free arm).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import utils
from gymnasium.spaces import Box

from exo_gym.envs.exo_arm import ExoArmEnv
from exo_gym.leading.observation import LeadingControllerAdapter, LeadingObservation, build_leading_controller
from exo_gym.leading.rewards import TASK_TERMS, TaskSettings, leading_reward
from exo_gym.leading.wearer import LeadingWearer
from exo_gym.strapped.params import LETTING_GO

LEADING_DURATION = 10.0
"""s: the leading envs' default episode, every ExoArm id's (``exo_gym.EPISODE_STEPS``): five movements of ≤ 1.4 s
with their pauses fit it on average."""
LEADING_EPISODE_STEPS = round(LEADING_DURATION / (10 * 0.001))


class ExoArmLeadingEnv(ExoArmEnv):
    """See the module docstring."""

    _ENV_ID = "ExoArmLeading-v0"

    def __init__(  # noqa: PLR0913  # the task's options, as gym.make passes them
        self,
        task: str = "transparency",
        controller: str | None = None,
        controller_options: dict[str, Any] | None = None,
        residual_scale: float | None = None,
        assistance_level: float = 0.5,
        force_bound: float = 10.0,
        deviation_bound: float = 0.02,
        interaction_weight: float = 1.0,
        deviation_weight: float = 1.0,
        effort_weight: float = 1.0,
        episode_duration: float = LEADING_DURATION,
        compiled: bool | None = False,
        wearer: str = "leading",
        **kwargs: Any,
    ) -> None:
        if task not in TASK_TERMS:
            raise ValueError(f"task must be one of {tuple(TASK_TERMS)}, got {task!r}")
        if wearer != "leading" or "observe_interaction" in kwargs or "wearer" in (kwargs.get("human_options") or {}):
            raise ValueError(
                "the leading envs fix wearer='leading' and observe_interaction (the leading observation), got "
                f"wearer={wearer!r}"
            )
        if not 0.0 <= float(assistance_level) <= 1.0:
            raise ValueError(f"assistance_level must be in [0, 1], got {assistance_level!r}")
        for name, v in (
            ("force_bound", force_bound),
            ("deviation_bound", deviation_bound),
            ("interaction_weight", interaction_weight),
            ("deviation_weight", deviation_weight),
            ("effort_weight", effort_weight),
        ):
            if not (np.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        if controller is not None and "low_level_controller" in kwargs:
            raise ValueError("give either controller=<name> or low_level_controller=<object>, not both")
        # issue 29 item 6: the couplings that can let go (the grasp's grip limit and slip, the straps' stiffening) are
        # on by default here, off on the ExoArm ids (exo_gym.strapped.params.LETTING_GO; a user's value wins)
        kwargs["human_options"] = {**LETTING_GO, **(kwargs.get("human_options") or {})}
        super().__init__(
            wearer="leading", episode_duration=episode_duration, compiled=compiled, observe_interaction=False, **kwargs
        )
        utils.EzPickle.__init__(
            self,
            task,
            controller,
            controller_options,
            residual_scale,
            assistance_level,
            force_bound,
            deviation_bound,
            interaction_weight,
            deviation_weight,
            effort_weight,
            episode_duration,
            compiled,
            wearer,
            **kwargs,
        )
        assert isinstance(self.wearer, LeadingWearer)
        self.leading_wearer: LeadingWearer = self.wearer
        self.task_name = task
        self.settings = TaskSettings(float(assistance_level), float(force_bound), float(deviation_bound))
        self.leading_weights = {
            "interaction_weight": float(interaction_weight),
            "deviation_weight": float(deviation_weight),
            "effort_weight": float(effort_weight),
        }
        self.leading_layout = LeadingObservation(self.n_joints, tuple(self.coupling_names))
        self.observation_space = Box(low=-np.inf, high=np.inf, shape=(self.leading_layout.size,), dtype=np.float64)
        self.observation_structure = self.leading_layout.structure()
        self._last_obs = np.zeros(self.leading_layout.size)
        self.controller_name = controller
        if controller is not None:
            self.controller = build_leading_controller(self, controller, controller_options)
            self.low_level_controller = LeadingControllerAdapter(self.controller, self.leading_layout)
            self._ll_takes_action = True
            rs = 0.1 if residual_scale is None else float(residual_scale)
            if not 0.0 < rs <= 1.0:
                raise ValueError(f"residual_scale must be in (0, 1], got {residual_scale!r}")
            self.residual_scale = rs
            self._action_scale = self.torque_limits * rs
        elif residual_scale is not None:
            raise ValueError("residual_scale needs a controller (the residual is added to its torque)")
        self._clear_metrics()

    # -- observation ---------------------------------------------------------------------------------------------
    def _obs_from(self, pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
        """The leading observation (``LeadingObservation``): no target, no intent."""
        q, qd = self.exo_hardware.joints(self.data)
        readings = [
            sensor.measure(w, self.data.site_xmat[site].reshape(3, 3))
            for sensor, w, site in zip(
                self.interaction_sensors, self.wearer.interaction(self.record), self.coupling_sites, strict=True
            )
        ]
        return np.concatenate([q, qd, *readings])

    # -- reward and metrics --------------------------------------------------------------------------------------
    def _reward(self, obs: np.ndarray, a: np.ndarray) -> tuple[float, dict[str, Any]]:
        c, rec, d = self.config, self.record, self.data
        quantities = self.leading_wearer.step_quantities(d, rec)
        reward, info_terms = leading_reward(self.task_name, quantities, self.leading_weights, self.settings)
        info: dict[str, Any] = dict(info_terms)
        info["leading"] = quantities
        self._step_info(info, a)
        self._metric_steps.append(quantities)
        if rec.nsub >= c.n_episode_substeps:
            info["episode_metrics"] = self.episode_metrics()
        return reward, info

    def _clear_metrics(self) -> None:
        self._metric_steps: list[dict[str, float]] = []

    def episode_metrics(self) -> dict[str, Any]:
        """The episode so far, each metric also against the free arm: RMS hand deviation from the free arm (mm) and
        its maximum, RMS joint deviation (deg), the person's RMS joint torque with the exo and on the free arm
        (N·m) and their ratio (the effort ratio), the couplings' RMS force, the floor's and the excess (N), the hand's
        RMS distance from the person's intended hand path with the exo and on the free arm (mm,
        ``LeadingWearer.intent_deviation``), the movement times with the exo and on the free arm (s,
        ``LeadingWearer.movement_times``) and their mean ratio."""
        steps = self._metric_steps
        w = self.leading_wearer
        if not steps or w.free is None:
            return {}

        def col(k: str) -> np.ndarray:
            return np.array([s[k] for s in steps])

        def rms(x: np.ndarray) -> float:
            return float(np.sqrt(np.mean(x * x)))

        step_dt = self.config.dt * self.frame_skip
        hand = np.array([w.free.hand[0], *w._hand_log])
        mt = w.movement_times(hand, step_dt)
        free_hand = w.free.hand[:: self.frame_skip][: len(hand)]
        mt_free = w.movement_times(free_hand, step_dt)
        effort, free_effort = rms(col("effort")), rms(col("free_effort"))
        force, floor = rms(col("force")), rms(col("floor_force"))
        return {
            "hand_deviation_mm": 1e3 * rms(col("hand_deviation")),
            "hand_deviation_max_mm": 1e3 * float(col("hand_deviation").max()),
            "joint_deviation_deg": float(np.degrees(rms(col("joint_deviation")))),
            "effort_nm": effort,
            "free_effort_nm": free_effort,
            "effort_ratio": effort / free_effort if free_effort > 0.0 else float("nan"),
            "force_n": force,
            "floor_force_n": floor,
            "force_above_floor_n": force - floor,
            "intent_deviation_mm": 1e3 * w.intent_deviation(hand, step_dt),
            "free_intent_deviation_mm": 1e3 * w.intent_deviation(free_hand, step_dt),
            "movement_time_s": mt.tolist(),
            "free_movement_time_s": mt_free.tolist(),
            "movement_time_ratio": float(np.nanmean(mt / mt_free)) if np.any(np.isfinite(mt / mt_free)) else np.nan,
            "steps": len(steps),
        }

    def reset_model(self) -> np.ndarray:
        for sensor in self.interaction_sensors:  # the sensors' biases of the episode, drawn first (as ExoArmEnv's)
            sensor.reset(self.np_random)
        self._clear_metrics()
        obs = super().reset_model()
        return obs
