"""The reward terms of the leading tasks, declared once: ``reward_<name> = −weight · value(step)``, every term in the
step's ``info`` (``info["reward_<name>"]``), the reward their sum. Each term is on a scale where what a controller
can change dominates: the interaction force is taken ABOVE the episode's misalignment floor (the straps' static
force with the exo in the posture that best fits the person's free-arm posture, ``floor``: the force no exo posture
removes), and the deviation and the effort are taken against the same person's free arm
(``free_arm.simulate_free_arm``), not against a target.

The step's quantities (``LeadingWearer.step_quantities``, ``info["leading"]``): ``force`` and ``floor_force``
(N, RMS over the step's substeps of √Σ_c ‖f_c‖²), ``hand_deviation`` (m, now), ``effort`` and ``free_effort``
(N·m, RMS of ‖τ_person‖ over the step's substeps).

Transparency (``ExoArmTransparency-v*``):
- ``interaction_excess`` = (force − floor_force) / 10 N (signed: the floor is static; an exo that yields may go
  below the floor);
- ``deviation`` = hand_deviation / 10 mm.
Assistance (``ExoArmAssistance-v*``, ``assistance_level`` a ∈ [0, 1], default 0.5):
- ``effort`` = |effort − (1 − a) free_effort| / 1 N·m (the person should do (1 − a) of their free arm's effort:
  more help than asked, as less, costs; a = 1 asks the exo to carry everything);
- ``interaction_bound`` = max(0, force − floor_force − F_max) / 10 N, F_max = ``force_bound`` (default 10 N);
- ``deviation_bound`` = max(0, hand_deviation − d_max) / 10 mm, d_max = ``deviation_bound`` (default 20 mm).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

FORCE_SCALE = 10.0  # N
DEVIATION_SCALE = 0.01  # m
EFFORT_SCALE = 1.0  # N·m


@dataclass(frozen=True)
class TaskSettings:
    """The options the terms read (the env's): the assistance level and the bounds."""

    assistance_level: float = 0.5
    force_bound: float = 10.0  # N above the floor
    deviation_bound: float = 0.02  # m


@dataclass(frozen=True)
class LeadingTerm:
    """One penalty ``reward_<name> = −weight · value(quantities, settings)``; ``weight_kwarg`` is the env's option."""

    name: str
    weight_kwarg: str
    default_weight: float
    value: Callable[[Mapping[str, float], TaskSettings], float]
    doc: str


def _floor(s: Mapping[str, float]) -> float:
    f = s["floor_force"]
    return 0.0 if math.isnan(f) else f


TRANSPARENCY_TERMS: tuple[LeadingTerm, ...] = (
    LeadingTerm(
        "interaction_excess",
        "interaction_weight",
        1.0,
        lambda s, o: (s["force"] - _floor(s)) / FORCE_SCALE,
        "(force − floor_force) / 10 N",
    ),
    LeadingTerm(
        "deviation", "deviation_weight", 1.0, lambda s, o: s["hand_deviation"] / DEVIATION_SCALE, "hand dev. / 10 mm"
    ),
)
ASSISTANCE_TERMS: tuple[LeadingTerm, ...] = (
    LeadingTerm(
        "effort",
        "effort_weight",
        1.0,
        lambda s, o: abs(s["effort"] - (1.0 - o.assistance_level) * s["free_effort"]) / EFFORT_SCALE,
        "|effort − (1 − a) free_effort| / 1 N·m",
    ),
    LeadingTerm(
        "interaction_bound",
        "interaction_weight",
        1.0,
        lambda s, o: max(0.0, s["force"] - _floor(s) - o.force_bound) / FORCE_SCALE,
        "max(0, force − floor − F_max) / 10 N",
    ),
    LeadingTerm(
        "deviation_bound",
        "deviation_weight",
        1.0,
        lambda s, o: max(0.0, s["hand_deviation"] - o.deviation_bound) / DEVIATION_SCALE,
        "max(0, hand dev. − d_max) / 10 mm",
    ),
)
TASK_TERMS: dict[str, tuple[LeadingTerm, ...]] = {"transparency": TRANSPARENCY_TERMS, "assistance": ASSISTANCE_TERMS}


def leading_reward(
    task: str, quantities: Mapping[str, float], weights: Mapping[str, float], settings: TaskSettings
) -> tuple[float, dict[str, float]]:
    """(reward, {``reward_<name>``: −weight · value}) of a step of ``task``."""
    terms: dict[str, float] = {}
    total = 0.0
    for t in TASK_TERMS[task]:
        r = -weights[t.weight_kwarg] * t.value(quantities, settings)
        terms[f"reward_{t.name}"] = r
        total += r
    return total, terms
