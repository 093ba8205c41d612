"""The simulated wearer (docs/design.md §5), an object the env composes (dm_control style), in parts:

- ``payload``: the wearer's upper arm, forearm and hand as jointless bodies of the MJCF, drawn per episode
  from de Leva (1996) (``anthropometry``);
- ``intents``: what the person intends (follow with a lag, lead, an own reach, random), one class each in the
  ``INTENTS`` registry;
- ``disturbance``: tremor and band-limited noise;
- ``wearer``: ``Human``, which composes them with the handle impedance into the intent wrench.

Every draw is from the env's ``np_random`` (a ``numpy.random.Generator`` passed in; no global RNG).
"""

from exo_gym.human.anthropometry import DE_LEVA, SEGMENT_BODIES, SEGMENTS
from exo_gym.human.config import HumanConfig
from exo_gym.human.disturbance import Disturbance
from exo_gym.human.intents import (
    INTENT_KINDS,
    INTENTS,
    FollowIntent,
    Intent,
    LeadIntent,
    RandomIntent,
    ReachIntent,
    TaskLike,
    make_intent,
)
from exo_gym.human.params import HumanParams
from exo_gym.human.payload import Payload, PayloadRanges
from exo_gym.human.wearer import HUMAN_MODES, Human

__all__ = [
    "DE_LEVA",
    "HUMAN_MODES",
    "INTENTS",
    "INTENT_KINDS",
    "SEGMENTS",
    "SEGMENT_BODIES",
    "Disturbance",
    "FollowIntent",
    "Human",
    "HumanConfig",
    "HumanParams",
    "Intent",
    "LeadIntent",
    "Payload",
    "PayloadRanges",
    "RandomIntent",
    "ReachIntent",
    "TaskLike",
    "make_intent",
]
