"""The hardware of the v2 envs: nominal values with their sources, and ``hardware_options`` (each a value or a
(lo, hi) range drawn per episode from the env's ``np_random``: domain randomisation).

Sources (docs/design.md §11 holds the table and the reasons):

- the loop: a measurement-to-torque delay of one control period (1 ms at the 1 kHz loop of the paper's
  ExoArm-v2; EtherCAT loops run at 1–4 kHz with at least one sample between reading and acting);
- the torque loop's bandwidth: 3.7 Hz (series-elastic elbow exo, Chen, Casas & Lum, IEEE T-RO 2019) to
  62–97 Hz (quasi-direct drives: Yu et al., IEEE/ASME TMECH 2020, 62.4 Hz; PULSE115-60 data sheet, 66.3 Hz;
  LIMPACT, 97 Hz); nominal 60 Hz, the quasi-direct drives' figure;
- dry friction: 2.787 N·m at the elbow of an upper-limb exo fitted to transparent-mode data (rehyb_mujoco's NESM
  model, with 1 N·m·s/rad of damping); the same on joints 1–4, × 0.2 at the wrist (its drives are smaller);
  Stribeck's static peak F_s = 1.3 F_c at v_s = 0.05 rad/s (the ranges of Armstrong-Hélouvry, Dupont & Canudas
  de Wit, Automatica 1994: F_s/F_c 1.1–1.5, v_s 0.01–0.1 rad/s);
- backlash ±0.11° (PULSE115-60 data sheet), in a transmission whose natural frequency with the link is 80 Hz
  (a stated reason: the first joint resonance of geared exo joints lies at tens of Hz; the step of the 1 kHz
  plant must resolve it, 2π f_n dt = 0.5);
- encoders of 17 bits (2π/2¹⁷ = 4.8e-5 rad, 29 µm at a 0.6 m lever: absolute encoders of such drives have 17–20
  bits), the velocity by a backward difference and a first-order low-pass of 100 Hz that the controller owns
  (the issue's measurement: without it the 17-bit difference makes the tuned gains chatter).

Fitted (``exo-gym calibrate``, ``results/calibration_v2/results.json``): ``coulomb_nm`` 2.0 N·m (the source's
2.787 gives more tracking error at the paper's gains than the paper's hardware shows) and ``wrist_factor`` 0.2 (the
grid's least wrist friction at which no tuning episode limit-cycles under the loop's delay at the paper's gains;
less friction would lower the orientation error toward the paper's), the point of a grid on tuning episodes
nearest the paper's 11.3 mm and 1.06° among those without a limit cycle.

``hardware="ideal"`` gives no drives and exact state (the v1 exo exactly); ``"exoarm-v2"`` the values above.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from exo_gym.options import check_range, is_integer, is_real

#: The joints with the large drives (shoulder ×3, elbow); the others are the wrist's, with ``wrist_factor``.
LARGE_DRIVES = 4


@dataclass(frozen=True)
class HardwareConfig:
    """``hardware_options``: each field a value or a (lo, hi) range drawn uniformly per episode (``delay_steps``
    and ``encoder_bits``: integers, drawn inclusive)."""

    delay_steps: Any = 1  # control periods from measurement to torque
    bandwidth_hz: Any = 60.0  # torque loop, first order
    coulomb_nm: Any = 2.0  # F_c of joints 1–4 (× wrist_factor beyond); fitted (source: 2.787), see below
    static_ratio: Any = 1.3  # F_s / F_c
    stribeck_velocity: Any = 0.05  # rad/s
    viscous_nms: Any = 1.0  # N·m·s/rad of joints 1–4 (× wrist_factor beyond)
    wrist_factor: Any = 0.2  # fitted: the grid's least wrist friction without a limit cycle (0.2 also assumed)
    backlash_deg: Any = 0.0  # half-width of the dead band; > 0 adds the two-mass transmission
    transmission_hz: Any = 80.0  # natural frequency of motor and link through the transmission (backlash > 0)
    rotor_fraction: Any = 1.0  # of the model's armature that is the motor side's inertia (backlash > 0)
    encoder_bits: Any = 17
    velocity_filter_hz: Any = 100.0
    encoder_noise_counts: Any = 0.0  # std of white noise on the reading, in counts

    _BOUNDS = {  # (low, high) of each option, and whether it is an integer
        "delay_steps": (0, 100, True),
        "bandwidth_hz": (0.1, 10_000.0, False),
        "coulomb_nm": (0.0, 100.0, False),
        "static_ratio": (1.0, 10.0, False),
        "stribeck_velocity": (1e-4, 10.0, False),
        "viscous_nms": (0.0, 100.0, False),
        "wrist_factor": (0.0, 10.0, False),
        "backlash_deg": (0.0, 10.0, False),
        "transmission_hz": (1.0, 10_000.0, False),
        "rotor_fraction": (0.01, 1.0, False),
        "encoder_bits": (8, 32, True),
        "velocity_filter_hz": (0.1, 100_000.0, False),
        "encoder_noise_counts": (0.0, 1000.0, False),
    }

    def __post_init__(self) -> None:
        for f in fields(self):
            low, high, integer = self._BOUNDS[f.name]
            v = getattr(self, f.name)
            if isinstance(v, list | tuple | np.ndarray):
                check_range(f.name, v, low=low, high=high, what="hardware option")
                if integer and not all(is_integer(x) for x in v):
                    raise ValueError(f"hardware option {f.name} must be integers, got {v!r}")
            else:
                ok = (is_integer(v) if integer else is_real(v)) and math.isfinite(float(v)) and low <= v <= high
                if not ok:
                    kind = "an integer" if integer else "a number"
                    raise ValueError(f"hardware option {f.name} must be {kind} in [{low:g}, {high:g}], got {v!r}")

    @classmethod
    def from_options(cls, options: Mapping[str, Any] | None) -> HardwareConfig:
        opts = dict(options or {})
        names = {f.name for f in fields(cls)}
        if unknown := sorted(set(opts) - names):
            raise ValueError(f"unknown hardware_options {unknown}; allowed: {sorted(names)}")
        return cls(**opts)

    def draw(self, rng: np.random.Generator, n: int) -> HardwareParams:
        """One episode's hardware of an ``n``-joint exo (fixed values take no draw; ranges in field order)."""
        v: dict[str, float] = {}
        for f in fields(self):
            x = getattr(self, f.name)
            if isinstance(x, list | tuple | np.ndarray):
                lo, hi = x
                integer = self._BOUNDS[f.name][2]
                v[f.name] = float(rng.integers(int(lo), int(hi) + 1)) if integer else float(rng.uniform(lo, hi))
            else:
                v[f.name] = float(x)
        return self._params(v, n)

    def nominal(self, n: int) -> HardwareParams:
        """The hardware a control engineer identifies on the bench: each value, or the middle of its range
        (integers rounded down)."""
        v: dict[str, float] = {}
        for f in fields(self):
            x = getattr(self, f.name)
            if isinstance(x, list | tuple | np.ndarray):
                mid = 0.5 * (float(x[0]) + float(x[1]))
                v[f.name] = float(math.floor(mid)) if self._BOUNDS[f.name][2] else mid
            else:
                v[f.name] = float(x)
        return self._params(v, n)

    @staticmethod
    def _params(v: dict[str, float], n: int) -> HardwareParams:
        scale = np.where(np.arange(n) < LARGE_DRIVES, 1.0, v["wrist_factor"])
        return HardwareParams(
            delay_steps=int(v["delay_steps"]),
            bandwidth_hz=v["bandwidth_hz"],
            coulomb=v["coulomb_nm"] * scale,
            static=v["coulomb_nm"] * v["static_ratio"] * scale,
            stribeck_velocity=v["stribeck_velocity"],
            viscous=v["viscous_nms"] * scale,
            backlash=math.radians(v["backlash_deg"]),
            transmission_hz=v["transmission_hz"],
            rotor_fraction=v["rotor_fraction"],
            encoder_bits=int(v["encoder_bits"]),
            velocity_filter_hz=v["velocity_filter_hz"],
            encoder_noise_counts=v["encoder_noise_counts"],
        )


@dataclass
class HardwareParams:
    """One episode's hardware (SI units, per joint where an array)."""

    delay_steps: int
    bandwidth_hz: float
    coulomb: np.ndarray
    static: np.ndarray
    stribeck_velocity: float
    viscous: np.ndarray
    backlash: float  # rad, half-width
    transmission_hz: float
    rotor_fraction: float
    encoder_bits: int
    velocity_filter_hz: float
    encoder_noise_counts: float

    def summary(self) -> dict[str, Any]:
        return {
            "delay_steps": self.delay_steps,
            "bandwidth_hz": self.bandwidth_hz,
            "coulomb_nm": self.coulomb.tolist(),
            "backlash_deg": math.degrees(self.backlash),
            "encoder_bits": self.encoder_bits,
            "velocity_filter_hz": self.velocity_filter_hz,
        }


HARDWARE_PRESETS: dict[str, dict[str, Any] | None] = {
    "ideal": None,  # no drives, exact state: the v1 exo exactly
    "exoarm-v2": {},  # the nominal values above
}
"""``hardware=`` of the envs: a preset name; ``hardware_options`` then overrides the preset's values."""


def hardware_config(hardware: Any, options: Mapping[str, Any] | None) -> HardwareConfig | None:
    """The env's hardware: None for "ideal" (options then refused), else the preset with ``options`` over it."""
    if not isinstance(hardware, str) or hardware not in HARDWARE_PRESETS:
        raise ValueError(f"hardware must be one of {sorted(HARDWARE_PRESETS)}, got {hardware!r}")
    preset = HARDWARE_PRESETS[hardware]
    if preset is None:
        if options:
            raise ValueError(f'hardware="ideal" takes no hardware_options, got {dict(options)}; use "exoarm-v2"')
        return None
    if options is not None and not isinstance(options, Mapping):
        raise ValueError(f"hardware_options must be a dict, got {options!r}")
    return HardwareConfig.from_options({**preset, **dict(options or {})})
