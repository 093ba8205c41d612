"""The exo's hardware between the controllers and the joints, as the env holds it (``env.exo_hardware``): the ideal
exo of v0/v1 (``IdealExo``: the command acts on the joints as it is, the controllers read the exact joints) or the
exo as it is built of v2 (``BuiltExo``: ``exo_gym.drives``' drives and encoders). The env calls both the same way."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from controllers.friction import FrictionModel
from exo_gym.drives import Drives, Encoders
from exo_gym.drives.hardware import HardwareConfig


class IdealExo:
    """The ideal exo (``hardware="ideal"``): no drives, no encoders."""

    compiled_reason = ""
    """Why the compiled loop cannot run this hardware ("" : it can)."""
    config: HardwareConfig | None = None

    def __init__(self, n: int) -> None:
        self.n = n

    def restore(self, model: mujoco.MjModel) -> None:
        """Put the model's own joint fields back before an episode's draws."""
        return None

    def reset(self, rng: np.random.Generator, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Draw the episode's hardware (last, after every other draw) at the start state in ``data``."""
        return None

    def identified_friction(self, model: mujoco.MjModel) -> FrictionModel:
        """The joint friction a control engineer identifies on this exo (the friction-compensated controllers'
        model): the joints' own ``frictionloss`` and ``damping`` in ``model``."""
        n = self.n
        return FrictionModel(np.array(model.dof_frictionloss[:n]), np.array(model.dof_damping[:n]))

    def joints(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """The exo's joint angles and velocities as the controllers read them."""
        n = self.n
        return data.qpos[:n], data.qvel[:n]

    def read(self, data: mujoco.MjData) -> None:
        """One control period's sensor reading (before the controller runs)."""
        return None

    def apply(self, total: np.ndarray, data: mujoco.MjData, model: mujoco.MjModel, limits: np.ndarray) -> np.ndarray:
        """Send the (clipped) command; returns the torque applied on the joints (``qfrc_applied`` zeroed before;
        ``limits`` the env's torque limits of the moment)."""
        data.ctrl[: self.n] = total
        return total

    def compiled_twin(self) -> tuple[Any, Any]:
        """(drives, encoders) the compiled loop steps in place (``CompiledStepper.bind_hardware``); (None, None)."""
        return None, None

    def info(self, info: dict[str, Any]) -> None:
        """Add the hardware's keys to the step's ``info``."""
        return None

    def reset_info(self, info: dict[str, Any]) -> None:
        """Add the episode's hardware draws to reset's ``info``."""
        return None


class BuiltExo(IdealExo):
    """The exo as it is built (v2, ``hardware="exoarm-v2"``): the command goes through the drives, what they apply
    acts on the joints (``info["drive_torque"]``; ``info["torque"]`` is the command), and the controllers read the
    encoders (quantised angles, filtered velocity)."""

    def __init__(self, n: int, config: HardwareConfig, dt: float, torque_limits: np.ndarray, model: mujoco.MjModel):
        super().__init__(n)
        self.config = self._config = config
        self.drives = Drives(n, dt, torque_limits)
        self.drives.capture(model)
        self.encoders = Encoders(n, dt)
        self.params: Any = None

    def restore(self, model: mujoco.MjModel) -> None:
        self.drives.restore(model)

    def reset(self, rng: np.random.Generator, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.params = hp = self._config.draw(rng, self.n)
        self.drives.reset(hp, model, data)
        self.encoders.reset(hp.encoder_bits, hp.velocity_filter_hz, hp.encoder_noise_counts, data.qpos[: self.n], rng)
        if self.drives.backlash:
            mujoco.mj_forward(model, data)

    def identified_friction(self, model: mujoco.MjModel) -> FrictionModel:
        """The drives' nominal friction (``HardwareConfig.nominal``: the middle of a randomised range), Coulomb
        F_c and viscous F_v; the episode's drawn friction and its Stribeck peak stay unknown to the controller."""
        p = self._config.nominal(self.n)
        return FrictionModel(p.coulomb, p.viscous)

    def joints(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        return self.encoders.q, self.encoders.qd

    def read(self, data: mujoco.MjData) -> None:
        self.encoders.read(data.qpos[: self.n])

    def apply(self, total: np.ndarray, data: mujoco.MjData, model: mujoco.MjModel, limits: np.ndarray) -> np.ndarray:
        n = self.n
        applied = self.drives.step(total, data.qpos[:n], data.qvel[:n], model, limits)
        data.ctrl[:n] = 0.0
        data.qfrc_applied[:n] = applied
        return applied

    def compiled_twin(self) -> tuple[Any, Any]:
        return self.drives, self.encoders

    def info(self, info: dict[str, Any]) -> None:
        info["drive_torque"] = self.drives.output.copy()

    def reset_info(self, info: dict[str, Any]) -> None:
        info["hardware"] = self.params.summary()


def make_exo_hardware(
    config: HardwareConfig | None, n: int, dt: float, torque_limits: np.ndarray, model: mujoco.MjModel
) -> IdealExo:
    """The hardware of ``config`` (``exo_gym.drives.hardware.hardware_config`` of the env's ``hardware`` and
    ``hardware_options``; None: the ideal exo)."""
    return IdealExo(n) if config is None else BuiltExo(n, config, dt, torque_limits, model)
