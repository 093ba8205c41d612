"""ExoArmResidual-v0/v1/v2 (``ExoArmResidualEnv``): residual RL on top of VDC-NAL, which runs inside the env at
every 1 kHz physics substep."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import utils
from gymnasium.spaces import Box

from exo_gym.control import (
    FRICTION_COMPENSATED,
    ControllerAdapter,
    check_controller_kwargs,
    check_controller_name,
    make_controller,
)
from exo_gym.envs.exo_arm import ExoArmEnv


class ExoArmResidualEnv(ExoArmEnv):
    r"""
    ## Description
    ExoArm-v* (see ``exo_gym.envs.exo_arm``: v0 the payload wearer, v1 strapped in, v2 on the exo as it is
    built) with a stability-guaranteed adaptive controller as the low-level layer:
    VDC with the natural adaptation law (Hejrati & Mattila 2022) and the paper's gains (ξ = 25 I₆,
    K_Bi = 1.2, k_ai = 0.1, γ = γ_a = 10) runs at every physics substep (1 kHz) and tracks the task's pose
    trajectory on its own; the agent acts at 100 Hz (``frame_skip=10``) and adds a *residual torque*. The
    VDC's parameter estimates persist across substeps and agent steps and are reset with the episode.
    With a zero action the env is exactly the low-level controller alone (tested to round-off).

    The default law is the robust NAL (``controller="vdc-nal-robust"``, ``controllers.adaptation.
    RobustNaturalAdaptationLaw``): the paper's law kept in a geodesic box around the nominal parameters and
    frozen while a torque is clipped, so an exploring agent or a person who resists cannot make the estimates
    run away. ``controller="vdc-nal"`` is the paper's law exactly.

    ## Action Space
    ``Box(-1, 1, (n,), float32)``: the residual torque is ``a × residual_scale × torque_limit`` (default
    ``residual_scale=0.1``, i.e. at most 10 % of each joint's limit), added to the VDC torque; the sum is
    clipped to the torque limits. Out-of-range actions are clipped to [-1, 1]; NaN/inf raise ``ValueError``.
    A small scale keeps an untrained or bad agent from undoing the VDC's tracking, and keeps exploration noise
    (SAC's initial entropy) from shaking the arm: the residual can only shape, not replace, the controller.

    ## Observation Space
    The 39 numbers of ExoArm-v0 (``ObservationLayout``); with ``observe_vdc_torque=True`` followed by the
    VDC torque of the last substep divided by the torque limits (n more: 46 for the 7-DoF exo). The default is False:
    the VDC torque is a deterministic function of the state and of the adaptation state, and the agent does
    not need it to learn a feedforward correction; it is there for experiments.

    ## Rewards, Episode End, Starting State
    As ExoArm-v0. ``info`` adds ``vdc_torque`` (N·m), ``residual_torque`` (N·m) and ``min_eig_L`` (the
    smallest eigenvalue of the VDC's link pseudo-inertia estimates, > 0: physically consistent). A numerical
    failure of the controller ends the episode (``terminated=True``, ``info["unstable"]``, ``info["failure"]``
    naming the estimate, the link and the value); a step that is not terminal always has ``min_eig_L > 0``
    (unless ``allow_inconsistent_estimates=True``, for the projection law, which does not keep L̂ ≻ 0).

    ## Arguments
    All of ExoArm-v0's, plus:

    | Parameter            | Type  | Default     | Description                                                  |
    |----------------------|-------|-------------|--------------------------------------------------------------|
    | `residual_scale`     | float | `0.1`       | residual torque as a fraction of the torque limits, (0, 1]   |
    | `controller`         | str   | `"vdc-nal-robust"` | the low-level controller (any of ``CONTROLLER_NAMES``) |
    | `controller_backend` | str   | `"auto"`    | "auto", "fast" (numba) or "reference" (numpy)                |
    | `controller_kwargs`  | dict  | `None`      | gains for ``exo_gym.control.make_controller``                |
    | `observe_vdc_torque` | bool  | `False`     | append the normalised VDC torque to the observation          |
    | `allow_inconsistent_estimates` | bool | `False` | do not end the episode when λ_min(L̂) ≤ 0 (projection law) |

    ## Version History
    * v0: Initial release. v1: the strapped wearer. v2: v1 on the exo's drives and encoders.
    """

    _ENV_ID = "ExoArmResidual-v0"
    _RUNS_VDC = True  # the model check includes what the VDC controllers need (armature)

    def __init__(
        self,
        residual_scale: float = 0.1,
        frame_skip: int = 10,
        controller: str = "vdc-nal-robust",
        controller_backend: str = "auto",
        controller_kwargs: dict[str, Any] | None = None,
        observe_vdc_torque: bool = False,
        allow_inconsistent_estimates: bool = False,
        **kwargs: Any,
    ) -> None:
        check_controller_name(controller)
        gains = check_controller_kwargs(controller, controller_kwargs)
        if "low_level_controller" in kwargs:
            raise ValueError("ExoArmResidual-v0 builds its own low-level controller; use controller=… instead")
        super().__init__(frame_skip=frame_skip, residual_scale=residual_scale, **kwargs)
        utils.EzPickle.__init__(
            self,
            residual_scale,
            frame_skip,
            controller,
            controller_backend,
            controller_kwargs,
            observe_vdc_torque,
            allow_inconsistent_estimates,
            **kwargs,
        )
        try:
            friction = self.exo_hardware.identified_friction(self.model) if controller in FRICTION_COMPENSATED else None
            self.controller = make_controller(
                controller, self.controller_model, backend=controller_backend, spec=self.arm, friction=friction, **gains
            )
        except TypeError as exc:
            raise ValueError(f"invalid controller_kwargs {sorted(gains)} for {controller}: {exc}") from exc
        self.controller_name = controller
        self.allow_inconsistent_estimates = bool(allow_inconsistent_estimates)
        self.low_level_controller = ControllerAdapter(self.controller, self.allow_inconsistent_estimates)
        self._ll_takes_action = True
        self.observe_vdc_torque = bool(observe_vdc_torque)
        if self.observe_vdc_torque:
            size = self.observation_space.shape[0] + self.n_joints
            self.observation_space = Box(low=-np.inf, high=np.inf, shape=(size,), dtype=np.float64)
            self.observation_structure = {**self.observation_structure, "vdc_torque": self.n_joints}

    def _finish_obs(self, obs: np.ndarray) -> np.ndarray:
        obs = super()._finish_obs(obs)
        if self.observe_vdc_torque:
            return np.concatenate([obs, self.record.low_level_torque / self.torque_limits])
        return obs

    def step(  # type: ignore[override]  # MujocoEnv's narrower annotation: see ExoArmEnv.step
        self, action: np.ndarray
    ) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = super().step(action)
        info["vdc_torque"] = info["low_level_torque"]
        info["residual_torque"] = info["action_torque"]
        lam = self._step_min_eig if self._step_min_eig is not None else float(self.controller.min_eig_L)
        info["min_eig_L"] = lam
        if not terminated and not lam > 0.0 and not self.allow_inconsistent_estimates:
            # the estimates stopped being physically consistent (for the paper's law: at round-off): end here
            self.record.diverged = True
            last = getattr(self.controller, "last", None)  # a VDC controller's diagnostics: λ_min(L̂) per link
            per_link = np.asarray(last.min_eig_L if last is not None else np.nan)
            i = int(np.nanargmin(per_link)) if np.any(np.isfinite(per_link)) else 0
            self.record.failure = (
                f"low-level controller: link {i + 1} ({self.controller.chain.joint_names[i]}) pseudo-inertia "
                f"estimate left the positive-definite cone: λ_min(L̂) = {lam:.3g} (mass estimate "
                f"{self.controller.phi_hat[i, 0]:.3g} kg)"
            )
            terminated, truncated = True, False
            info["unstable"], info["failure"] = True, self.record.failure
        return obs, reward, terminated, truncated, info
