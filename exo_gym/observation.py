"""The observation layout of ExoArm-v0: one place that names the slices of the (2n + 25)-vector of an n-joint arm.

| slice          | name          | size | meaning                                                          |
|----------------|---------------|------|------------------------------------------------------------------|
| 0:n            | qpos          | n    | joint angles (rad)                                               |
| n:2n           | qvel          | n    | joint velocities (rad/s)                                         |
| 2n:2n+3        | target_pos    | 3    | desired handle position p_d (m, world)                           |
| 2n+3:2n+7      | target_quat   | 4    | desired handle orientation, unit quaternion [w, x, y, z] (world) |
| 2n+7:2n+13     | target_twist  | 6    | desired twist [v; ω] (m/s, rad/s, world)                         |
| 2n+13:2n+19    | target_accel  | 6    | desired acceleration [v̇; ω̇] (world)                             |
| 2n+19:2n+25    | pose_error    | 6    | [e_p = p_d − p; e_o = orientation_error(quat_d, quat)] (eq. 38)  |

For the bundled 7-DoF exo (``OBS_LAYOUT``) that is 39 numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

#: (name, size) of every block after the 2n joint numbers, in order.
_TASK_BLOCKS = (("target_pos", 3), ("target_quat", 4), ("target_twist", 6), ("target_accel", 6), ("pose_error", 6))


@dataclass(frozen=True)
class ObservationLayout:
    """Slices of the observation of an ``n``-joint arm (see the module table)."""

    n: int = 7

    def __post_init__(self) -> None:
        if isinstance(self.n, bool) or not isinstance(self.n, int | np.integer) or self.n < 1:
            raise ValueError(f"n (the number of joints) must be an integer >= 1, got {self.n!r}")

    def _block(self, name: str) -> slice:
        start = 2 * self.n
        for block, size in _TASK_BLOCKS:
            if block == name:
                return slice(start, start + size)
            start += size
        raise KeyError(name)

    @cached_property
    def qpos(self) -> slice:
        return slice(0, self.n)

    @cached_property
    def qvel(self) -> slice:
        return slice(self.n, 2 * self.n)

    @cached_property
    def target_pos(self) -> slice:
        return self._block("target_pos")

    @cached_property
    def target_quat(self) -> slice:
        return self._block("target_quat")

    @cached_property
    def target_twist(self) -> slice:
        return self._block("target_twist")

    @cached_property
    def target_accel(self) -> slice:
        return self._block("target_accel")

    @cached_property
    def pose_error(self) -> slice:
        return self._block("pose_error")

    @cached_property
    def size(self) -> int:
        return 2 * self.n + sum(size for _, size in _TASK_BLOCKS)

    @cached_property
    def pos_error(self) -> slice:
        s = self.pose_error
        return slice(s.start, s.start + 3)

    @cached_property
    def ori_error(self) -> slice:
        s = self.pose_error
        return slice(s.start + 3, s.stop)

    def slices(self) -> dict[str, slice]:
        """Name -> slice of every block, in order."""
        return {"qpos": self.qpos, "qvel": self.qvel, **{name: self._block(name) for name, _ in _TASK_BLOCKS}}

    def structure(self) -> dict[str, int]:
        """Name -> size, in order (Gymnasium's ``observation_structure``)."""
        return {name: s.stop - s.start for name, s in self.slices().items()}

    def split(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        """Views of ``obs`` (shape (size,) or (N, size)) by name; also 'pos_error' and 'ori_error'."""
        obs = np.asarray(obs)
        if obs.shape[-1] != self.size:
            raise ValueError(f"observation must have last dimension {self.size}, got shape {obs.shape}")
        out = {name: obs[..., s] for name, s in self.slices().items()}
        out["pos_error"] = obs[..., self.pos_error]
        out["ori_error"] = obs[..., self.ori_error]
        return out


OBS_LAYOUT = ObservationLayout(7)
"""The layout of the bundled 7-DoF exo (39 numbers)."""
OBSERVATION_STRUCTURE: dict[str, int] = OBS_LAYOUT.structure()
