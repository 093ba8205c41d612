"""The observation layout of ExoArm-v0: one place that names the slices of the 39-vector.

| slice   | name          | size | meaning                                                          |
|---------|---------------|------|------------------------------------------------------------------|
| 0:7     | qpos          | 7    | joint angles (rad)                                               |
| 7:14    | qvel          | 7    | joint velocities (rad/s)                                         |
| 14:17   | target_pos    | 3    | desired handle position p_d (m, world)                           |
| 17:21   | target_quat   | 4    | desired handle orientation, unit quaternion [w, x, y, z] (world) |
| 21:27   | target_twist  | 6    | desired twist [v; ω] (m/s, rad/s, world)                         |
| 27:33   | target_accel  | 6    | desired acceleration [v̇; ω̇] (world)                             |
| 33:39   | pose_error    | 6    | [e_p = p_d − p; e_o = orientation_error(quat_d, quat)] (eq. 38)  |
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class ObservationLayout(NamedTuple):
    qpos: slice = slice(0, 7)
    qvel: slice = slice(7, 14)
    target_pos: slice = slice(14, 17)
    target_quat: slice = slice(17, 21)
    target_twist: slice = slice(21, 27)
    target_accel: slice = slice(27, 33)
    pose_error: slice = slice(33, 39)

    @property
    def size(self) -> int:
        return 39

    @property
    def pos_error(self) -> slice:
        return slice(33, 36)

    @property
    def ori_error(self) -> slice:
        return slice(36, 39)

    def structure(self) -> dict[str, int]:
        """Name -> size, in order (Gymnasium's ``observation_structure``)."""
        return {name: s.stop - s.start for name, s in self._asdict().items()}

    def split(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        """Views of ``obs`` (shape (39,) or (N, 39)) by name; also 'pos_error' and 'ori_error'."""
        obs = np.asarray(obs)
        if obs.shape[-1] != self.size:
            raise ValueError(f"observation must have last dimension {self.size}, got shape {obs.shape}")
        out = {name: obs[..., s] for name, s in self._asdict().items()}
        out["pos_error"] = obs[..., self.pos_error]
        out["ori_error"] = obs[..., self.ori_error]
        return out


OBS_LAYOUT = ObservationLayout()
OBSERVATION_STRUCTURE: dict[str, int] = OBS_LAYOUT.structure()
