"""The exo as it is built (ExoArm-v2, issue 28): a drive per joint between the controller's torque command and the
joint (loop delay, torque-loop bandwidth, torque limit, Stribeck friction, optionally backlash in a transmission
of finite stiffness), and the joint encoders the controller reads (quantisation, a velocity filter it owns).

``drive.py`` holds the drive's equations, ``encoder.py`` the sensors, ``hardware.py`` the nominal values with
their sources and the per-episode draws of ``hardware_options`` (docs/design.md §11)."""

from exo_gym.drives.drive import Drives, stribeck_friction
from exo_gym.drives.encoder import Encoders
from exo_gym.drives.hardware import HARDWARE_PRESETS, HardwareConfig, HardwareParams

__all__ = ["HARDWARE_PRESETS", "Drives", "Encoders", "HardwareConfig", "HardwareParams", "stribeck_friction"]
