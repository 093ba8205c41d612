"""One episode's draw of the wearer (all SI units), filled by the payload, the intent, the impedance and the
disturbance parts of ``exo_gym.human.Human``."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from exo_gym.human.anthropometry import SEGMENTS
from exo_gym.options import check_range  # noqa: F401  (the one range check, re-exported for the parts)


@dataclass
class HumanParams:
    """One episode's draw (all SI units)."""

    mode: str
    sex: str = "male"
    body_mass: float = 0.0
    segment_length: np.ndarray = field(default_factory=lambda: np.zeros(3))
    segment_mass: np.ndarray = field(default_factory=lambda: np.zeros(3))
    segment_com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    segment_inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    intent: str = "none"
    time_shift: float = 0.0  # s; > 0 the person lags the desired motion, < 0 leads it
    stiffness: float = 0.0
    damping: float = 0.0
    wrist_stiffness: float = 0.0
    wrist_damping: float = 0.0
    tremor_freq: float = 0.0
    tremor_amp: float = 0.0
    tremor_dir: np.ndarray = field(default_factory=lambda: np.zeros(3))
    tremor_phase: float = 0.0
    noise_rms: float = 0.0
    noise_torque_rms: float = 0.0
    noise_freqs: np.ndarray = field(default_factory=lambda: np.zeros((6, 1)))
    noise_phases: np.ndarray = field(default_factory=lambda: np.zeros((6, 1)))
    noise_amps: np.ndarray = field(default_factory=lambda: np.zeros(6))

    def summary(self) -> dict[str, float | str]:
        """Scalar summary for the reset ``info``."""
        d = asdict(self)
        out: dict[str, float | str] = {k: d[k] for k in ("mode", "sex", "intent")}
        for k in (
            "body_mass",
            "time_shift",
            "stiffness",
            "damping",
            "wrist_stiffness",
            "wrist_damping",
            "tremor_freq",
            "tremor_amp",
            "noise_rms",
            "noise_torque_rms",
        ):
            out[k] = float(d[k])
        for i, s in enumerate(SEGMENTS):
            out[f"{s}_mass"] = float(self.segment_mass[i])
            out[f"{s}_length"] = float(self.segment_length[i])
        return out
