"""Friction compensation: the classical answer to joint friction a control engineer runs under a model-based
controller (issue 28; plain numpy, no gymnasium or exo_gym, so that it runs on hardware).

The feed-forward of an identified friction model at the controller's *required* joint velocity q̇_r (CLIK's
reference, smooth and known within the step) rather than at the measured one (noisy, and in phase with the
motion it should lead):

    τ_f(q̇_r) = F_c tanh(q̇_r / ε) + F_v q̇_r

(Bona & Indri, "Friction compensation in robotics: an overview", IEEE CDC 2005, the model-based feed-forward
family; the tanh keeps the torque continuous through a reversal, with ε = 0.1 rad/s by default: two counts of a
17-bit encoder per 1 ms sample, the smallest speed the drive's own velocity estimate resolves). The
identified values are the drives' nominal friction (``exo_gym.drives``), which a control engineer measures on the
bench; the episode's drawn friction may differ from them (randomisation), as the real one does.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class FrictionModel:
    """An identified joint friction model: Coulomb ``coulomb`` (n,) N·m, viscous ``viscous`` (n,) N·m·s/rad, the
    smoothing velocity ``epsilon`` rad/s of the sign."""

    coulomb: np.ndarray
    viscous: np.ndarray
    epsilon: float = 0.1

    def __post_init__(self) -> None:
        c, v = np.asarray(self.coulomb, dtype=float), np.asarray(self.viscous, dtype=float)
        if c.ndim != 1 or c.shape != v.shape or not (np.all(np.isfinite(c)) and np.all(np.isfinite(v))):
            raise ValueError(f"coulomb and viscous must be finite (n,) arrays of one n, got {c.shape}, {v.shape}")
        if np.any(c < 0.0) or np.any(v < 0.0) or not (np.isfinite(self.epsilon) and self.epsilon > 0.0):
            raise ValueError("coulomb, viscous must be >= 0 and epsilon > 0")
        object.__setattr__(self, "coulomb", c)
        object.__setattr__(self, "viscous", v)

    def torque(self, qd: np.ndarray) -> np.ndarray:
        """τ_f(q̇) = F_c tanh(q̇/ε) + F_v q̇."""
        qd = np.asarray(qd, dtype=float)
        return self.coulomb * np.tanh(qd / self.epsilon) + self.viscous * qd


def required_velocity(controller: Any) -> np.ndarray | None:
    """The required joint velocity q̇_r of a VDC controller's last step (either backend), or None before one."""
    last = getattr(controller, "last", None)
    if last is None:
        return None
    clik = getattr(last, "clik", None)  # the reference backend keeps CLIK's result
    if clik is not None:
        return np.asarray(clik.qd_r)
    return np.asarray(last.qd_r)  # the compiled backend's diagnostics


class FrictionCompensated:
    """A task-space controller with the friction feed-forward added: ``compute`` returns the controller's torque
    plus τ_f(q̇_r) of its required velocity this step; the feed-forward counts in the controller's clip (it is
    passed on as part of ``torque_offset``, from the previous step's q̇_r). Everything else (estimates, reset,
    the gains count) is the controller's.

    ``table`` (n, 4) holds [F_c, F_v, ε, the last feed-forward] per joint, updated in place: the env's compiled
    loop (``exo_gym.compiled``) reads and steps the same array, so both paths share the state."""

    def __init__(self, controller: Any, friction: FrictionModel) -> None:
        n = controller.chain.n
        if friction.coulomb.shape != (n,):
            raise ValueError(f"the friction model has {friction.coulomb.shape[0]} joints, the controller {n}")
        self.controller, self.friction = controller, friction
        self.table = np.zeros((n, 4))
        self.table[:, 0], self.table[:, 1], self.table[:, 2] = friction.coulomb, friction.viscous, friction.epsilon

    def __getattr__(self, name: str) -> Any:
        return getattr(self.__dict__["controller"], name)

    @property
    def feed_forward(self) -> np.ndarray:
        """The feed-forward of the last step (n,) N·m (a view of ``table``)."""
        return self.table[:, 3]

    def reset(self) -> None:
        self.controller.reset()
        self.table[:, 3] = 0.0

    def compute(
        self, q: np.ndarray, qd: np.ndarray, target: Any, torque_offset: np.ndarray | None = None
    ) -> np.ndarray:
        ff = self.table[:, 3]
        offset = ff.copy() if torque_offset is None else np.asarray(torque_offset, dtype=float) + ff
        tau = self.controller.compute(q, qd, target, torque_offset=offset)
        qd_r = required_velocity(self.controller)
        ff[:] = self.friction.torque(qd_r) if qd_r is not None else 0.0
        return tau + ff
