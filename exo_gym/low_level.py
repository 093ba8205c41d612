"""The low-level controller slot of ExoArmEnv (the residual env and the VDC policy plug in here)."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class LowLevelController(Protocol):
    """A controller the env runs at every physics substep.

    ``reset()`` is called at the end of ``env.reset()`` (after the task and the human are drawn);
    ``torque(observation)`` gets the env's current observation (39 float64, see ``ObservationLayout``) and
    returns the joint torques in N·m, shape (7,). The env adds the (scaled) action, clips the sum to the
    torque limits and steps MuJoCo once.
    """

    def reset(self) -> None: ...

    def torque(self, observation: np.ndarray) -> np.ndarray: ...
