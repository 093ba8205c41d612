"""``HumanConfig``: the ranges the wearer is drawn from, given to the env as ``human_options`` (docs/design.md §5).

The options are flat (one dict, as before the human was split into parts); ``payload_ranges()``,
``intent_model()`` and ``disturbance()`` hand each part its own. ``lag_range`` / ``lead_range`` are the follow
and lead intents' options, kept as top-level keys; None means the intent's own default. Options of any
intent model go in ``intent_options``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from exo_gym.human.disturbance import Disturbance
from exo_gym.human.intents import INTENTS, Intent, RandomIntent, make_intent
from exo_gym.human.params import check_range
from exo_gym.human.payload import PayloadRanges

#: Top-level options that belong to an intent model (passed on to the intents that have them).
_LEGACY_INTENT_OPTIONS = ("lag_range", "lead_range")


@dataclass(frozen=True)
class HumanConfig:
    """Ranges the human is drawn from. Pass overrides as ``human_options``."""

    # Default "follow" (calibrated, issue 4): the wearer follows the exo's motion with a 150–250 ms reaction
    # lag, the paper's scenario; with VDC-NAL and the paper's gains the RMS handle force is ~7 N (docs/design.md
    # §5: 5–20 N while tracking). "reach" (an independent reach toward another target) stays available, but it
    # is a conflict, not tracking: it drives the force to the 50 N clip (RMS ~45 N) and is not in the default.
    # "random" draws uniformly over follow, lead and reach.
    intent: str = "follow"  # a name in exo_gym.human.INTENTS
    intent_options: Mapping[str, Any] = field(default_factory=dict)  # options of the intent model
    payload_bodies: Mapping[str, str] | None = None  # segment -> MJCF body; None: the human_* bodies present
    body_mass_range: tuple[float, float] = (47.0, 100.0)
    segment_length_scale: tuple[float, float] = (0.9, 1.1)
    stiffness_range: tuple[float, float] = (100.0, 1000.0)  # N/m
    damping_range: tuple[float, float] = (5.0, 40.0)  # N·s/m
    wrist_stiffness_range: tuple[float, float] = (0.5, 3.0)  # N·m/rad
    wrist_damping_range: tuple[float, float] = (0.02, 0.1)  # N·m·s/rad
    lag_range: tuple[float, float] | None = None  # s, "follow" (default FollowIntent.lag_range, 0.15–0.25)
    lead_range: tuple[float, float] | None = None  # s, "lead" (default LeadIntent.lead_range, 0–0.3)
    tremor_freq_range: tuple[float, float] = (8.0, 12.0)  # Hz
    tremor_amp_range: tuple[float, float] = (0.1, 0.5)  # N
    noise_band: tuple[float, float] = (1.0, 5.0)  # Hz
    noise_rms_range: tuple[float, float] = (0.5, 3.0)  # N (vector RMS)
    noise_torque_rms_range: tuple[float, float] = (0.02, 0.1)  # N·m (vector RMS)
    n_noise_sines: int = 8
    max_force: float = 50.0  # N, bound on ‖f‖
    max_torque: float = 3.0  # N·m, bound on ‖n‖

    def __post_init__(self) -> None:
        if self.intent not in INTENTS:
            raise ValueError(f"human intent must be one of {sorted(INTENTS)}, got {self.intent!r}")
        if not isinstance(self.intent_options, Mapping):
            raise ValueError(f"human option intent_options must be a dict, got {self.intent_options!r}")
        for name in ("stiffness_range", "damping_range", "wrist_stiffness_range", "wrist_damping_range"):
            check_range(name, getattr(self, name))
        if not (self.max_force > 0.0 and self.max_torque > 0.0):
            raise ValueError(f"max_force and max_torque must be > 0, got {self.max_force}, {self.max_torque}")
        self.payload_ranges()
        self.disturbance()
        self.intent_model()

    def payload_ranges(self) -> PayloadRanges:
        return PayloadRanges(self.body_mass_range, self.segment_length_scale)

    def disturbance(self) -> Disturbance:
        return Disturbance(
            tremor_freq_range=self.tremor_freq_range,
            tremor_amp_range=self.tremor_amp_range,
            noise_band=self.noise_band,
            noise_rms_range=self.noise_rms_range,
            noise_torque_rms_range=self.noise_torque_rms_range,
            n_noise_sines=self.n_noise_sines,
        )

    def intent_model(self) -> Intent:
        """The registered intent ``intent`` with the top-level intent options it has, then ``intent_options``."""
        cls = INTENTS[self.intent]
        legacy = {k: getattr(self, k) for k in _LEGACY_INTENT_OPTIONS if getattr(self, k) is not None}
        if cls is not RandomIntent:
            own = {f.name for f in fields(cls)}
            legacy = {k: v for k, v in legacy.items() if k in own}
        return make_intent(self.intent, {**legacy, **dict(self.intent_options)})
