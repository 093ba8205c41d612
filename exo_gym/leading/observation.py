"""The leading envs' observation and the adapter that feeds it to the controllers of ``controllers.leading``.

The observation holds what the exo measures and nothing of the person's plan (no target, no intent):

| slice              | name         | size | meaning                                                                  |
|--------------------|--------------|------|--------------------------------------------------------------------------|
| 0:n                | qpos         | n    | the exo's joint angles (rad; v2: the encoders' quantised, filtered ones)  |
| n:2n               | qvel         | n    | their velocities (rad/s; v2: the encoders')                              |
| 2n + 6c : +6       | interaction  | 6·nc | per coupling (``upper_arm_cuff``, ``forearm_cuff``, ``handle``): the     |
|                    |              |      | sensor reading of the wrench [f; n] the person applies on the exo, in the|
|                    |              |      | exo-side coupling site's frame (``exo_gym.sensors.HandleWrenchSensor``)  |

2n + 18 = 32 numbers for the bundled 7-DoF exo. The readings are the last physics substep's couplings (a sensor
reads what was applied; one substep, 1 ms, old when the controller runs).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from exo_gym.model import HANDLE_SITE


@dataclass(frozen=True)
class LeadingObservation:
    """The slices of the leading observation of an ``n``-joint exo with ``couplings`` (see the module table)."""

    n: int
    couplings: tuple[str, ...]

    @property
    def qpos(self) -> slice:
        return slice(0, self.n)

    @property
    def qvel(self) -> slice:
        return slice(self.n, 2 * self.n)

    @property
    def interaction(self) -> slice:
        return slice(2 * self.n, self.size)

    @property
    def size(self) -> int:
        return 2 * self.n + 6 * len(self.couplings)

    def structure(self) -> dict[str, int]:
        """Block name → size, in order (``env.observation_structure``)."""
        return {"qpos": self.n, "qvel": self.n, "interaction": 6 * len(self.couplings)}

    def split(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q (n,), q̇ (n,), wrenches (nc, 6)) of an observation."""
        return obs[self.qpos], obs[self.qvel], obs[self.interaction].reshape(len(self.couplings), 6)


class LeadingControllerAdapter:
    """A controller of ``controllers.leading`` (``reset()``, ``compute(q, q̇, wrenches)``) as the env's low-level
    controller (``reset()``, ``torque(observation)``): the observation split by ``LeadingObservation``. With
    ``torque(observation, action_torque)`` the action is the agent's residual (ignored here: the env adds it)."""

    def __init__(self, controller: Any, layout: LeadingObservation) -> None:
        self.controller, self.layout = controller, layout

    def reset(self) -> None:
        self.controller.reset()

    def torque(self, observation: np.ndarray, action_torque: np.ndarray | None = None) -> np.ndarray:
        q, qd, w = self.layout.split(np.asarray(observation, dtype=float))
        return np.asarray(self.controller.compute(q, qd, w), dtype=float)


def coupling_chains(model: mujoco.MjModel, sites: Sequence[str]) -> list[Any]:
    """One ``controllers.chain.Chain`` per coupling site of the exo-alone ``model``, proximal to distal: the handle's
    is ``chain_from_mujoco(model, "handle")``, a cuff's the first k joints of it (``truncated_chain``) ending at the
    cuff site, k the joints up to the cuff's link, the site placed in that link's frame (at the zero pose)."""
    from controllers.leading import truncated_chain
    from controllers.mujoco_reader import chain_from_mujoco

    full = chain_from_mujoco(model, HANDLE_SITE)
    d = mujoco.MjData(model)
    mujoco.mj_kinematics(model, d)
    link_of = {int(b): i for i, b in enumerate(model.jnt_bodyid)}
    chains = []
    for name in sites:
        if name == HANDLE_SITE:
            chains.append(full)
            continue
        s = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
        b = int(model.site_bodyid[s])
        while b not in link_of:  # a jointless child of a link: its parent's
            b = int(model.body_parentid[b])
        R_b, R_s = d.xmat[b].reshape(3, 3), d.site_xmat[s].reshape(3, 3)
        chains.append(truncated_chain(full, link_of[b] + 1, R_b.T @ R_s, R_b.T @ (d.site_xpos[s] - d.xpos[b])))
    return chains


def build_leading_controller(env: Any, name: str, options: dict[str, Any] | None = None) -> Any:
    """``controllers.leading.make_leading_controller(name, …)`` for ``env``'s exo: its coupling chains, nominal φ and
    motor inertias (``exo_gym.control.nominal_parameters``), the hardware's identified friction, the env's physics
    timestep. ``admittance-vdc`` gets the env's VDC-NAL (``exo_gym.control.make_controller("vdc-nal", …)``) unless
    ``options["vdc"]`` is given."""
    from controllers.leading import LEADING_CONTROLLERS, make_leading_controller
    from exo_gym.control import make_controller, nominal_parameters

    if name not in LEADING_CONTROLLERS:
        raise ValueError(f"controller must be one of {LEADING_CONTROLLERS}, got {name!r}")
    opts = dict(options or {})
    model = env.controller_model
    chains = coupling_chains(model, env.coupling_names)
    phi, motor_inertia = nominal_parameters(model, env.arm)
    friction = env.exo_hardware.identified_friction(env.model)
    if name == "admittance-vdc" and "vdc" not in opts:
        opts["vdc"] = make_controller("vdc-nal", model, spec=env.arm, backend="reference")
    return make_leading_controller(name, chains, phi, motor_inertia, friction, dt=float(env.config.dt), **opts)
