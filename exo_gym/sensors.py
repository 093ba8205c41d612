"""Simulated sensors of the exoskeleton: a 6-axis force/torque sensor at the handle.

The sensor sits between the handle and the person's hand and measures the wrench the person applies ON the
handle (the env's ``info["human_wrench"]``, world frame, moment about the handle point), expressed in the
handle frame {T_n}: ``ᵀⁿF_meas = [Rᵀ f; Rᵀ n] + bias + noise``, with R the world rotation of {T_n}. ``bias`` is
a fixed offset a user sets plus, optionally, a per-episode offset drawn at ``reset`` (``bias_force_std``,
``bias_torque_std``); the noise is white, Gaussian, per reading (``noise_force``, ``noise_torque``, standard
deviations per axis). Every draw comes from the generator given to ``reset`` (the env's ``np_random``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass
class HandleWrenchSensor:
    """A 6-axis F/T sensor at the handle (N and N·m; see the module docstring)."""

    noise_force: float = 0.0  # N, std per axis and reading
    noise_torque: float = 0.0  # N·m
    bias: Sequence[float] | None = None  # (6,) fixed [f; n] offset in {T_n}
    bias_force_std: float = 0.0  # N, std of the per-episode offset drawn at reset
    bias_torque_std: float = 0.0  # N·m

    def __post_init__(self) -> None:
        for name in ("noise_force", "noise_torque", "bias_force_std", "bias_torque_std"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and np.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        b = np.zeros(6) if self.bias is None else np.asarray(self.bias, dtype=float)
        if b.shape != (6,) or not np.all(np.isfinite(b)):
            raise ValueError(f"bias must be None or 6 finite numbers [f (N); n (N·m)], got {self.bias!r}")
        self._fixed_bias = b
        self._sigma = np.repeat([self.noise_force, self.noise_torque], 3)
        self._bias_sigma = np.repeat([self.bias_force_std, self.bias_torque_std], 3)
        self.episode_bias = b.copy()
        self._rng: np.random.Generator | None = None

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode: keep ``rng`` for the noise, draw the episode's bias (fixed part plus the random one)."""
        self._rng = rng
        self.episode_bias = self._fixed_bias.copy()
        if np.any(self._bias_sigma > 0.0):
            self.episode_bias += rng.normal(0.0, 1.0, 6) * self._bias_sigma

    def measure(self, wrench_world: np.ndarray, R_handle: np.ndarray) -> np.ndarray:
        """The reading (6,) in {T_n} for the true wrench [f; n] (world, about the handle point) the person applies
        on the handle, R_handle the world rotation of {T_n}."""
        w = np.asarray(wrench_world, dtype=float)
        R = np.asarray(R_handle, dtype=float)
        if w.shape != (6,) or R.shape != (3, 3):
            raise ValueError(f"wrench_world must have shape (6,) and R_handle (3, 3), got {w.shape} and {R.shape}")
        out = np.concatenate([R.T @ w[:3], R.T @ w[3:]]) + self.episode_bias
        if np.any(self._sigma > 0.0):
            if self._rng is None:
                raise ValueError("HandleWrenchSensor.reset(rng) must be called before a noisy measure()")
            out += self._rng.normal(0.0, 1.0, 6) * self._sigma
        return out
